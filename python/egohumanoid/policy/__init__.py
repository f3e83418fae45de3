"""egohumanoid.policy"""

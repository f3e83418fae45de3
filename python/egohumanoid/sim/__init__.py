"""egohumanoid.sim"""

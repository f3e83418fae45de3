"""egohumanoid.deploy"""

"""egohumanoid.native"""

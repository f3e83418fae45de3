"""egohumanoid.data"""

"""egohumanoid.model"""

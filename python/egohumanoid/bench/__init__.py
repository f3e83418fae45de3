"""egohumanoid.bench"""

"""egohumanoid.align"""

"""Rotations and poses (numpy, batched): the bottom layer, used by data/, align/ and above.
It imports nothing from the project."""

"""Rotations and poses (numpy, batched): the bottom layer, used by formats/, align/ and above.
It imports nothing from the project."""

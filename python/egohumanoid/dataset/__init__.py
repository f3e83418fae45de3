"""Building datasets from episodes: above formats/ (file readers and writers) and align/ (actions, view),
which it combines (``egohumanoid export lerobot``)."""

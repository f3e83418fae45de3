"""egohumanoid.formats: readers and writers of files: human HDF5, robot LCM logs, ego video, the
synthetic generators of official-format files (with ground truth), and the LeRobot v2.1 / v3.0 writers."""

"""egohumanoid.data: readers (human HDF5, robot LCM logs, ego video), synthetic episodes with
ground truth, and the LeRobot v2.1 exporter."""

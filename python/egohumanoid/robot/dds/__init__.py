"""The MuJoCo fake G1 behind Unitree's DDS interface (``egohumanoid run --robot dds``): its DDS face
(face.py), its process (node.py: ``python -m egohumanoid.robot.dds.node``), Unitree's G1 DDS types
with their CRC (unitree_types.py) and the DDS part of a run's report (report.py). face.py, node.py
and unitree_types.py need cyclonedds."""

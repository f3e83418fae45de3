"""The robot a run drives (``egohumanoid run --robot KIND``): one module per kind, named in
``registry.ROBOTS``.

- ``sim`` (fake_lcm.py): the MuJoCo fake G1 on LCM (``python -m egohumanoid.sim.node``);
- ``dds`` (fake_dds.py): the same fake behind Unitree's DDS interface (dds/: its DDS face, node,
  types and report), reached through ego_dds_bridge, as a real G1 would be.

A kind describes its processes (base.Robot); deploy/launcher.py starts and stops them with the
others of the run. Above sim/, below tasks/ and deploy/; importing a kind imports neither MuJoCo nor
Cyclone DDS.
"""

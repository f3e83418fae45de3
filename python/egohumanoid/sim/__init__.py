"""The MuJoCo fake G1 (see fake_robot.py) and its LCM node (node.py).

MuJoCo renders headless through EGL unless MUJOCO_GL says otherwise; it must be set before
mujoco is first imported, hence here.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

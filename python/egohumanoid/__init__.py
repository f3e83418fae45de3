"""EgoHumanoid: humanoid loco-manipulation from egocentric human demonstrations.

Subpackages: ``align`` (view and action alignment), ``data`` (readers, LeRobot export),
``sim`` (MuJoCo fake G1), ``deploy`` (policy client, run launcher), ``policy``, ``native``
(the C++ core through its C ABI), ``model`` (the project's G1 description), ``bench``.
"""

import os as _os

__version__ = "0.1.0"

# Headless rendering by default (software EGL works on machines without a display); MuJoCo reads
# this when it is first imported, so it must be set before any module imports mujoco.
_os.environ.setdefault("MUJOCO_GL", "egl")
_os.environ.setdefault("PYOPENGL_PLATFORM", _os.environ["MUJOCO_GL"])

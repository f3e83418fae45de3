"""The project's G1 29-DoF + Dex3 model: spec (config/robot/g1.yaml) -> MJCF, URDF and C++ tables.

- :func:`load_robot_spec` -- the only reader of the spec: frozen dataclasses (joint order and
  groups, limits, gains, default pose, Dex3 postures, frames, camera); ``schema.py`` the types,
  ``parse.py`` the reader, ``kinematics.py`` the body-tree FK the generator needs, ``camera.py``
  the camera conventions (intrinsics, MuJoCo <-> OpenCV axes) used everywhere.
- :data:`ROBOT_MJCF`, :data:`SCENE_MJCF`, :data:`ROBOT_URDF`, :data:`CPP_TABLES` -- the committed
  generated files (`egohumanoid model generate [--check]`).
"""

from egohumanoid.model.generate import DEFAULT_CPP_HEADER
from egohumanoid.model.parse import DEFAULT_SPEC_PATH, load_robot_spec
from egohumanoid.model.schema import RobotSpec
from egohumanoid.paths import MODELS_DIR

#: The robot alone (floating base, actuators, keyframe `stand`).
ROBOT_MJCF = MODELS_DIR / "g1" / "g1_29dof_dex3.xml"
#: The robot on a floor with a light (includes ROBOT_MJCF).
SCENE_MJCF = MODELS_DIR / "g1" / "scene.xml"
#: The URDF for KDL/urdfdom (root link `pelvis`, fixed links left_ee_link, right_ee_link, head_camera_link).
ROBOT_URDF = MODELS_DIR / "g1" / "g1_29dof_dex3.urdf"
#: The C++ joint tables (names, groups, Dex3 postures) for the controller.
CPP_TABLES = DEFAULT_CPP_HEADER

__all__ = ["CPP_TABLES", "DEFAULT_SPEC_PATH", "ROBOT_MJCF", "ROBOT_URDF", "SCENE_MJCF", "RobotSpec", "load_robot_spec"]

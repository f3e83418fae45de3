"""The project's G1 29-DoF + Dex3 model: spec (config/robot/g1.yaml) -> MJCF and URDF (models/g1/).

- :func:`load_robot_spec` -- the spec as frozen dataclasses (joint order, limits, gains, default
  pose, frames) with numpy forward kinematics in the pelvis frame.
- :data:`ROBOT_MJCF`, :data:`SCENE_MJCF`, :data:`ROBOT_URDF` -- the committed generated files.
"""

from egohumanoid.model.spec import RobotSpec, load_robot_spec
from egohumanoid.paths import MODELS_DIR

#: The robot alone (floating base, actuators, keyframe `stand`).
ROBOT_MJCF = MODELS_DIR / "g1" / "g1_29dof_dex3.xml"
#: The robot on a floor with a light (includes ROBOT_MJCF).
SCENE_MJCF = MODELS_DIR / "g1" / "scene.xml"
#: The URDF for KDL/urdfdom (root link `pelvis`, fixed links left_ee_link, right_ee_link, head_camera_link).
ROBOT_URDF = MODELS_DIR / "g1" / "g1_29dof_dex3.urdf"

__all__ = ["ROBOT_MJCF", "ROBOT_URDF", "SCENE_MJCF", "RobotSpec", "load_robot_spec"]

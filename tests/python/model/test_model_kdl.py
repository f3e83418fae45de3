"""KDL forward kinematics (C++ through the C ABI) equals MuJoCo's on the project's G1 model.

Issue 2, section 4: 1,000 random body configurations, end effectors and head camera, within 1e-6.
Skipped, saying why, when the C++ library is not built.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from egohumanoid.model import SCENE_MJCF, load_robot_spec
from egohumanoid.native._lib import NativeLibraryMissing

N_CONFIGS = 1000


@pytest.fixture(scope="module")
def kdl_model():
    try:
        from egohumanoid.native.kinematics import RobotModel

        model = RobotModel()
    except (NativeLibraryMissing, OSError, AttributeError) as e:
        pytest.skip(f"C++ kinematics not available (build it with `make build`): {e}")
    yield model
    model.close()


def _in_pelvis(d, pelvis, x, R):
    Rp = d.xmat[pelvis].reshape(3, 3)
    T = np.eye(4)
    T[:3, :3] = Rp.T @ R
    T[:3, 3] = Rp.T @ (x - d.xpos[pelvis])
    return T


def test_kdl_fk_equals_mujoco(kdl_model):
    spec = load_robot_spec()
    m = mujoco.MjModel.from_xml_path(str(SCENE_MJCF))
    d = mujoco.MjData(m)
    names = spec.body_joint_names
    adr = np.array([m.jnt_qposadr[m.joint(j).id] for j in names])
    lo = np.array([spec.limits(j)[0] for j in names])
    hi = np.array([spec.limits(j)[1] for j in names])
    rng = np.random.default_rng(2026)
    qs = rng.uniform(lo, hi, size=(N_CONFIGS, len(names)))
    kdl = kdl_model.fk(qs)
    pelvis = m.body("pelvis").id
    sites = {k: m.site(k).id for k in ("left_ee", "right_ee")}
    cam = m.camera(spec.camera.name).id
    flip = np.diag([1.0, -1.0, -1.0])  # MuJoCo camera axes -> OpenCV optical axes
    worst = 0.0
    for i, q in enumerate(qs):
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        for k, s in sites.items():
            T = _in_pelvis(d, pelvis, d.site_xpos[s], d.site_xmat[s].reshape(3, 3))
            worst = max(worst, np.abs(T - kdl[k][i]).max())
        T = _in_pelvis(d, pelvis, d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3) @ flip)
        worst = max(worst, np.abs(T - kdl["head_camera"][i]).max())
    print(f"max |KDL - MuJoCo| over {N_CONFIGS} configurations (ee + head camera, 4x4 entries): {worst:.3g}")
    assert worst < 1e-6

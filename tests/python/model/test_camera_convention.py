"""The camera convention (egohumanoid.model.camera) against MuJoCo's own rendering: small spheres at
known world positions, seen by a yawed and pitched camera, land where the OpenCV camera model with
``intrinsics_from_fovy`` and the MuJoCo -> OpenCV axis flip puts them, to a tenth of a pixel. The
expected pixels of a sphere are those whose ray (``K^-1`` of the pixel centre) hits it, so the
comparison is exact in perspective (an off-axis sphere's image is an ellipse whose centre is not the
projected sphere centre) and in pixel quantisation. The other candidate principal point,
(W/2, H/2), misses every sphere by half a pixel in u and v."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from egohumanoid.model import camera  # noqa: E402

mujoco = pytest.importorskip("mujoco")

W, H, FOVY = 640, 480, 55.0
SPHERES = [(2.0, 0.0, 1.0), (2.5, 0.6, 1.3), (1.8, -0.5, 0.6), (3.0, 0.9, 0.5), (2.2, -0.8, 1.5), (1.6, 0.3, 0.9)]


def _scene() -> str:
    geoms = "\n".join(
        f'<geom name="s{i}" type="sphere" size="0.04" pos="{x} {y} {z}" rgba="1 1 1 1"/>'
        for i, (x, y, z) in enumerate(SPHERES)
    )
    # camera at (0, 0, 1.1): looking along +x, yawed 0.1 rad to the left and pitched 0.12 rad down
    # (MuJoCo's xyaxes are the camera's x (right) and y (up) axes in the world).
    yaw, pitch = 0.1, 0.12
    fwd = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.sin(pitch)])
    right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    up = np.cross(right, fwd)
    xy = " ".join(f"{v:.12f}" for v in np.r_[right, up])
    return f"""<mujoco>
      <visual><global offwidth="{W}" offheight="{H}"/><quality shadowsize="0" offsamples="0" numslices="96" numstacks="96"/></visual>
      <worldbody>{geoms}<camera name="c" pos="0 0 1.1" xyaxes="{xy}" fovy="{FOVY}"/></worldbody></mujoco>"""


@pytest.fixture(scope="module")
def rendered():
    m = mujoco.MjModel.from_xml_string(_scene())
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    try:
        r = mujoco.Renderer(m, H, W)
    except Exception as e:  # no EGL on this machine
        pytest.skip(f"MuJoCo cannot render here: {e}")
    try:
        r.enable_segmentation_rendering()
        r.update_scene(d, camera="c")
        seg = r.render()
    finally:
        r.close()
    cam = m.camera("c").id
    return m, seg, d.cam_xpos[cam].copy(), d.cam_xmat[cam].copy()


def _centroids(m, seg) -> np.ndarray:
    out = []
    for i in range(len(SPHERES)):
        gid = m.geom(f"s{i}").id
        v, u = np.nonzero((seg[..., 0] == gid) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM))
        assert len(u) > 100, f"sphere {i} covers only {len(u)} pixels"
        out.append((u.mean(), v.mean()))
    return np.array(out)


RADIUS = 0.04


def _expected(K, cam_pos, cam_xmat) -> np.ndarray:
    """Centroids (u, v) of the pixels whose centre's ray hits each sphere, for the camera model K."""
    R_world_cv = camera.mujoco_to_opencv_rotation(cam_xmat)
    c = (np.array(SPHERES) - cam_pos) @ R_world_cv  # sphere centres in the camera: R^T (p - o)
    assert np.all(c[:, 2] > 0)
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(K).T
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    out = []
    for ci in c:
        t = rays @ ci  # closest approach along each ray
        hit = (ci @ ci - t * t) <= RADIUS * RADIUS
        out.append((u[hit].mean(), v[hit].mean()))
    # (the plain projection of the centres is within a fraction of a pixel of those centroids)
    np.testing.assert_allclose(camera.project(K, c), out, atol=0.3)
    return np.array(out)


def test_projection_matches_mujoco_render_sub_pixel(rendered):
    m, seg, pos, xmat = rendered
    seen = _centroids(m, seg)
    K = camera.intrinsics_from_fovy(FOVY, W, H)
    err = np.abs(_expected(K, pos, xmat) - seen)
    print(f"rendered vs expected sphere centroids: max {err.max():.3f} px")
    assert err.max() < 0.1, err
    # the spheres spread over the image, so fx/fy and the flip are exercised, not just the centre
    assert np.ptp(seen[:, 0]) > W / 3 and np.ptp(seen[:, 1]) > H / 3


def test_image_centre_convention_is_half_a_pixel_off(rendered):
    m, seg, pos, xmat = rendered
    seen = _centroids(m, seg)
    K = camera.intrinsics_from_fovy(FOVY, W, H)
    K[0, 2], K[1, 2] = W / 2.0, H / 2.0
    err = _expected(K, pos, xmat) - seen
    assert err.min() > 0.3, err  # every sphere, in u and in v
    assert abs(err.mean() - 0.5) < 0.1, err


def test_flip_is_its_own_inverse_and_spec_uses_it():
    R = camera.pitched_mujoco_camera(30.0)
    np.testing.assert_allclose(camera.opencv_to_mujoco_rotation(camera.mujoco_to_opencv_rotation(R)), R)
    from egohumanoid.model import load_robot_spec

    spec = load_robot_spec()
    K = spec.camera_intrinsics(224, 224)
    np.testing.assert_allclose(K, camera.intrinsics_from_fovy(spec.camera.fovy_deg, 224, 224))
    assert K[0, 2] == K[1, 2] == 111.5
    # OpenCV z (viewing direction) is MuJoCo's -z
    np.testing.assert_allclose(spec.camera_rotation_opencv()[:, 2], -spec.camera_rotation_mujoco()[:, 2])

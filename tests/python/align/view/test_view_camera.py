"""Camera conventions: intrinsics from fovy, MuJoCo <-> OpenCV frames, z-depth, target poses."""

import math

import numpy as np
import pytest

from egohumanoid.align.view import camera as cam


def test_intrinsics_from_fovy_matches_half_angle():
    K = cam.intrinsics_from_fovy(60.0, 640, 360)
    assert K[1, 1] == pytest.approx(180.0 / math.tan(math.radians(30.0)))
    assert K[0, 0] == K[1, 1]
    assert (K[0, 2], K[1, 2]) == (319.5, 179.5)
    with pytest.raises(ValueError):
        cam.intrinsics_from_fovy(0.0, 640, 360)


def test_scale_intrinsics_maps_pixel_edges_to_edges():
    K = cam.intrinsics_from_fovy(60.0, 640, 360)
    K2 = cam.scale_intrinsics(K, (360, 640), (224, 224))
    p = np.array([[0.3, -0.2, 2.0], [-0.5, 0.4, 3.0]])
    uv = cam.project(K, p)
    uv2 = cam.project(K2, p)
    np.testing.assert_allclose((uv2[:, 0] + 0.5), (uv[:, 0] + 0.5) * 224 / 640, atol=1e-9)
    np.testing.assert_allclose((uv2[:, 1] + 0.5), (uv[:, 1] + 0.5) * 224 / 360, atol=1e-9)


def test_look_rotation_is_opencv_frame():
    R = cam.look_rotation(0.0, 0.0)  # looking along world +x, level
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-12)  # forward
    np.testing.assert_allclose(R[:, 1], [0, 0, -1], atol=1e-12)  # down
    np.testing.assert_allclose(R[:, 0], [0, -1, 0], atol=1e-12)  # right (world -y when facing +x)
    R = cam.look_rotation(0.7, 0.5)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    # gravity seen from the camera equals down_in_camera(pitch)
    np.testing.assert_allclose(R.T @ np.array([0, 0, -1.0]), cam.down_in_camera(0.5), atol=1e-12)


def test_lowered_camera_transform_moves_points_up_in_the_image():
    pitch = math.radians(30)
    T = cam.lowered_camera_transform(0.25, pitch)
    # the destination centre, in source coordinates, is 0.25 m along gravity
    c = np.linalg.inv(T)[:3, 3]
    np.testing.assert_allclose(c, 0.25 * cam.down_in_camera(pitch), atol=1e-12)
    # equivalent to two world poses 0.25 m apart vertically
    R = cam.look_rotation(1.0, pitch)
    Tw_h = cam.pose(R, np.array([0.0, 0.0, 1.6]))
    Tw_r = cam.pose(R, np.array([0.0, 0.0, 1.35]))
    np.testing.assert_allclose(cam.relative_transform(Tw_h, Tw_r), T, atol=1e-12)
    # along camera +y when the pitch is unknown
    np.testing.assert_allclose(np.linalg.inv(cam.lowered_camera_transform(0.3, None))[:3, 3], [0, 0.3, 0])
    # extra pitch: the destination looks further down (its forward axis gains +y in the source)
    Tp = cam.lowered_camera_transform(0.0, pitch, math.radians(10))
    fwd = np.linalg.inv(Tp)[:3, 2]
    assert fwd[1] == pytest.approx(math.sin(math.radians(10)))


def _probe_model():
    import mujoco

    xml = """<mujoco>
      <statistic extent="10" center="0 0 1"/>
      <visual><global offwidth="640" offheight="480"/><quality shadowsize="0" offsamples="0"/>
        <headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/><map znear="0.002" zfar="3"/></visual>
      <worldbody>
        <geom name="wall" type="box" pos="5 0 1" size="0.01 20 20" rgba="0.1 0.1 0.1 1"/>
        <geom name="ball" type="sphere" pos="3 0.4 1.9" size="0.03" rgba="1 1 1 1"/>
        <camera name="view" pos="0 0 1.6" fovy="50"/>
      </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model), mujoco.Renderer(model, 240, 320)


def test_mujoco_render_matches_opencv_projection_and_z_depth():
    from egohumanoid.align.view.scenes import render_view

    model, data, renderer = _probe_model()
    try:
        K = cam.intrinsics_from_fovy(50.0, 320, 240)
        R = cam.look_rotation(0.0, 0.0)  # level, facing +x: the wall is a fronto-parallel plane
        T = cam.pose(R, np.array([0.0, 0.0, 1.6]))
        f = render_view(model, data, renderer, T)
        # z-depth (not ray length): constant over the wall plane x = 4.99
        wall = f.depth[f.rgb.max(axis=2) < 60]
        assert wall.size > 1000
        np.testing.assert_allclose(wall, 4.99, atol=2e-3)
        # the ball's pixels are centred where K projects its centre
        ball = np.argwhere(f.rgb.min(axis=2) > 200)
        assert len(ball) > 5
        p_cam = np.linalg.inv(T) @ np.array([3.0, 0.4, 1.9, 1.0])
        assert p_cam[2] == pytest.approx(3.0)  # straight ahead 3 m
        uv = cam.project(K, p_cam[None, :3])[0]
        v_c, u_c = ball.mean(axis=0)
        assert abs(u_c - uv[0]) < 0.5 and abs(v_c - uv[1]) < 0.5
        # a pitched and yawed camera: still where K and the pose say
        T2 = cam.pose(cam.look_rotation(0.15, 0.1), np.array([0.2, -0.1, 1.7]))
        f2 = render_view(model, data, renderer, T2)
        ball2 = np.argwhere(f2.rgb.min(axis=2) > 200)
        p2 = np.linalg.inv(T2) @ np.array([3.0, 0.4, 1.9, 1.0])
        uv2 = cam.project(K, p2[None, :3])[0]
        v2, u2 = ball2.mean(axis=0)
        assert abs(u2 - uv2[0]) < 0.5 and abs(v2 - uv2[1]) < 0.5
    finally:
        renderer.close()

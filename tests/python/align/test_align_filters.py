"""Properties of the alignment's building blocks: SO(3) tangent-space Savitzky-Golay, pose
deltas, gap filling, hysteresis, finger bend, causal gripper = its batch form, locomotion bins."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from egohumanoid.align.config import AlignConfig, GripperConfig, load_align_config
from egohumanoid.align.gripper import CausalGripper, finger_bend, grasp_states_causal, hysteresis
from egohumanoid.align.locomotion import (
    bins_from_velocity,
    delta_height,
    gait_filtered_velocities,
    quantise,
    window_mean,
)
from egohumanoid.align.resample import fill_gaps, interp_index, lerp, uniform_grid, valid_at
from egohumanoid.formats.synthetic import hand_joints_in_ee
from egohumanoid.geometry import so3


def _rot(axis, angles):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return Rotation.from_rotvec(np.outer(angles, axis)).as_matrix()


def test_tangent_filter_reproduces_a_cubic_rotation_exactly():
    t = np.linspace(0, 1, 60)
    base = Rotation.from_rotvec([0.4, -1.0, 2.0]).as_matrix()
    R = base @ _rot([1, 2, 3], 0.5 + 2.0 * t - 1.5 * t**2 + 0.8 * t**3)
    out = so3.smooth_rotations(R, 11, 3)
    assert np.allclose(out[5:-5], R[5:-5], atol=1e-9)  # one-axis polynomial (degree <= order) is exact inside
    at = np.arange(5, 55, 5)
    assert np.allclose(so3.smooth_rotations(R, 11, 3, at=at), R[at], atol=1e-9)
    # the ends use a straight line (so3.EDGE_ORDER): exact for a constant angular velocity, ends included
    R1 = base @ _rot([1, 2, 3], 0.5 + 2.0 * t)
    assert np.allclose(so3.smooth_rotations(R1, 11, 3), R1, atol=1e-9)


def test_end_samples_are_not_noisier_than_the_middle():
    """scipy's mode 'interp' evaluates the cubic off-centre at the ends, 1.95x the centre's noise at
    the first sample; the linear end fit keeps it at 1.24x."""
    from scipy.signal import savgol_filter

    rng = np.random.default_rng(1)
    x = rng.normal(0, 1.0, (20000, 40)) + np.arange(40) * 0.1  # a ramp plus unit noise
    ours = so3.savgol(x.T, 11, 3).T - np.arange(40) * 0.1
    scipy_interp = savgol_filter(x, 11, 3, axis=1, mode="interp") - np.arange(40) * 0.1
    centre = ours[:, 20].std()
    assert ours[:, 0].std() < 1.3 * centre and ours[:, -1].std() < 1.3 * centre
    assert scipy_interp[:, 0].std() > 1.8 * centre
    t = np.linspace(0, 1, 60)
    R = _rot([0.3, 1, 0.2], 0.4 * t)
    noisy = R @ Rotation.from_rotvec(rng.normal(0, 0.02, (60, 3))).as_matrix()
    err = np.linalg.norm(so3.so3_log(np.swapaxes(R, 1, 2) @ so3.smooth_rotations(noisy, 11, 3)), axis=1)
    assert err[0] < 0.04  # a single draw, 2 sigma of the edge noise


def test_tangent_filter_crosses_pi_without_flipping():
    t = np.linspace(0, 1, 100)
    R = _rot([0, 0, 1], np.pi - 0.5 + t)  # passes through a half turn, where rotvec wraps
    out = so3.smooth_rotations(R, 11, 3)
    err = np.linalg.norm(so3.so3_log(np.swapaxes(R, 1, 2) @ out), axis=1)
    assert err.max() < 1e-9


def test_tangent_filter_reduces_noise_and_is_rotation_valued():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 3, 300)
    R_true = _rot([0.3, 1, 0.2], np.sin(2 * t))
    noise = Rotation.from_rotvec(rng.normal(0, 0.03, (300, 3))).as_matrix()
    out = so3.smooth_rotations(R_true @ noise, 11, 3)
    err_in = np.linalg.norm(so3.so3_log(np.swapaxes(R_true, 1, 2) @ R_true @ noise), axis=1)
    err_out = np.linalg.norm(so3.so3_log(np.swapaxes(R_true, 1, 2) @ out), axis=1)
    assert err_out.mean() < 0.7 * err_in.mean()
    assert np.allclose(out @ np.swapaxes(out, 1, 2), np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(out), 1.0)


def test_short_series_do_not_crash():
    R = _rot([0, 0, 1], np.array([0.0, 0.1, 0.2, 0.3]))
    assert so3.smooth_rotations(R, 11, 3).shape == (4, 3, 3)
    assert so3.savgol(np.arange(4.0)[:, None], 11, 3).shape == (4, 1)


def test_pose_deltas_against_scipy_and_a_matrix_chain():
    """pose_deltas against an independent computation (scipy rotation vectors of inv(T_t) @ T_(t+1),
    built from plain matrices), and integrate_deltas against the plain chain T_(t+1) = T_t @ D_t with
    D built by scipy: neither side is checked only against the other function of so3."""
    rng = np.random.default_rng(1)
    rot = Rotation.from_rotvec(rng.normal(0, 1.0, (50, 3)))
    p = rng.normal(0, 0.3, (50, 3))
    T = np.tile(np.eye(4), (50, 1, 1))
    T[:, :3, :3], T[:, :3, 3] = rot.as_matrix(), p
    d = so3.pose_deltas(T)
    assert d.shape == (49, 6)
    for t in range(49):
        R0, R1 = rot[t].as_matrix(), rot[t + 1].as_matrix()
        np.testing.assert_allclose(d[t, :3], R0.T @ (p[t + 1] - p[t]), atol=1e-12)
        np.testing.assert_allclose(Rotation.from_rotvec(d[t, 3:]).as_matrix(), R0.T @ R1, atol=1e-9)
    assert np.all(np.linalg.norm(d[:, 3:], axis=1) <= np.pi + 1e-12)
    steps = rng.normal(0, 0.2, (20, 6))
    chain = [T[0]]
    for s in steps:
        D = np.eye(4)
        D[:3, :3], D[:3, 3] = Rotation.from_rotvec(s[3:]).as_matrix(), s[:3]
        chain.append(chain[-1] @ D)
    np.testing.assert_allclose(so3.integrate_deltas(T[0], steps), np.array(chain), atol=1e-12)
    np.testing.assert_allclose(so3.inv_poses(T) @ T, np.broadcast_to(np.eye(4), T.shape), atol=1e-12)


def test_uniform_resampling_and_validity():
    t = np.array([0.0, 0.011, 0.019, 0.031, 0.04])
    x = t[:, None] * 2.0
    grid = uniform_grid(t, 100.0)
    assert np.allclose(grid, [0.0, 0.01, 0.02, 0.03, 0.04])
    i, a = interp_index(t, grid)
    assert np.allclose(lerp(x, i, a)[:, 0], grid * 2.0)
    valid = np.array([True, True, False, True, True])
    v = valid_at(valid, i, a)
    assert v.tolist() == [True, True, False, False, True]


def test_fill_gaps_interpolates_short_and_holds_long():
    x = np.arange(20.0)[:, None]
    valid = np.ones(20, bool)
    valid[3:5] = False  # short gap -> linear
    valid[8:16] = False  # long gap -> hold 7
    valid[:1] = False  # leading -> first valid
    out, held = fill_gaps(x, valid, max_gap=3)
    assert np.allclose(out[3:5, 0], [3, 4]) and not held[3:5].any()
    assert np.allclose(out[8:16, 0], 7) and held[8:16].all()
    assert out[0, 0] == 1 and held[0]


def test_hysteresis_holds_between_thresholds_and_on_invalid():
    x = np.array([0.0, 1.0, 1.5, 1.0, 0.5, 1.0, 1.5, 2.0, 0.0])
    valid = np.ones(9, bool)
    valid[8] = False
    s = hysteresis(x, 1.25, 0.95, valid)
    assert s.tolist() == [0, 0, 1, 1, 0, 0, 1, 1, 1]


def test_finger_bend_of_a_circular_arc_is_about_its_angle():
    bends = []
    for angle in (0.3, 0.6, 1.0, 2.0, 3.0):
        phi = np.linspace(0, angle, 5)
        r = 0.05
        P = np.stack([r * np.sin(phi), np.zeros(5), r * (np.cos(phi) - 1)], axis=1)
        hand = np.zeros((1, 26, 3))
        hand[0, 6:11] = P
        bends.append(finger_bend(hand, ("index",))[0])
        if angle <= 1.0:
            assert abs(bends[-1] - angle) < 0.05 * angle, angle  # ~ the arc angle for moderate bends
    assert np.all(np.diff(bends) > 0)  # and monotonic beyond
    straight = np.zeros((1, 26, 3))
    straight[0, 6:11, 0] = np.linspace(0, 0.1, 5)
    assert finger_bend(straight, ("index",))[0] < 1e-9


def test_bend_separates_the_synthetic_hand_open_and_closed():
    cfg = GripperConfig()
    for side in ("left", "right"):
        b = finger_bend(hand_joints_in_ee(np.array([0.0, 0.3, 0.7, 1.0]), side), cfg.fingers)
        assert b[0] < cfg.open_below and b[-1] > cfg.close_above and np.all(np.diff(b) > 0)


def test_causal_gripper_stream_equals_batch_and_lags():
    cfg = GripperConfig()
    rng = np.random.default_rng(2)
    curl = np.clip(
        np.concatenate([np.zeros(100), np.linspace(0, 1, 30), np.ones(150), np.linspace(1, 0, 30), np.zeros(100)]), 0, 1
    )
    P = hand_joints_in_ee(curl, "right") + rng.normal(0, 0.001, (len(curl), 26, 3))
    valid = np.ones(len(curl), bool)
    valid[200:220] = False
    P[200:220] = np.nan
    stream = CausalGripper(cfg, 100.0)
    s = np.array([stream.update(None if not valid[i] else P[i]) for i in range(len(curl))])
    b = grasp_states_causal(P, valid, cfg, 100.0)
    assert np.array_equal(s, b)
    assert s[:100].max() == 0 and s[170:290].min() == 1 and s[-50:].max() == 0
    assert np.array_equal(s[200:220], np.ones(20))  # held through the loss


def test_quantise_signs_and_thresholds():
    v = np.array([[0.05, -0.05, 0.25], [0.03, 0.0, -0.25], [-0.2, 0.2, 0.1]])
    assert quantise(v, (0.04, 0.04, 0.2)).tolist() == [[1, -1, 1], [0, 0, -1], [-1, 1, 0]]


def test_window_mean_and_delta_height():
    x = np.arange(12.0)[:, None]
    assert np.allclose(window_mean(x, np.array([0, 5, 10]), 5)[:, 0], [2, 7, 10.5])
    assert np.allclose(delta_height(np.array([1.0, 1.1, 0.9])), [0.1, -0.2, 0.0])  # forward, as the wrist deltas


@pytest.mark.parametrize("stride_hz", [0.5, 0.9, 1.8])
def test_gait_lowpass_rejects_sway_but_keeps_a_turn(stride_hz):
    """Sway at the stride frequency (slow 0.5 Hz to fast 1.8 Hz) never bins; a real turn does."""
    cfg = load_align_config().locomotion
    t = np.arange(0, 10, 0.01)
    turn = np.clip(t - 4, 0, 3) * 0.5  # a real turn: 0.5 rad/s from 4 s to 7 s
    heading = turn + 0.08 * np.sin(2 * np.pi * stride_hz * t + 0.3)  # + gait sway
    lat = 0.02 * np.sin(2 * np.pi * stride_hz * t)  # lateral sway, in the body frame
    xy = np.stack([-np.sin(turn) * lat, np.cos(turn) * lat], axis=1)
    vel = gait_filtered_velocities(xy, heading, 100.0, cfg)
    _, bins = bins_from_velocity(vel, 5, cfg)
    tb = t[::5]
    assert np.all(bins[(tb < 3) | (tb > 8)] == 0)
    assert np.all(bins[(tb > 4.8) & (tb < 6.2), 2] == 1)
    raw = np.gradient(heading, 0.01)
    assert np.abs(raw[t < 3]).max() > 0.24  # without the filter the sway would bin
    assert np.abs(np.gradient(lat, 0.01)[t < 3]).max() > 0.06


def test_config_rejects_bad_values_and_unknown_keys(tmp_path):
    with pytest.raises(ValueError, match="sg_window"):
        load_align_config(overrides={"upper_body": {"sg_window": 10}})
    with pytest.raises(ValueError, match="heading"):
        load_align_config(overrides={"locomotion": {"heading": "tangent"}})
    with pytest.raises(ValueError, match="heading_sg_window"):
        load_align_config(overrides={"locomotion": {"heading_sg_window": 30}})
    with pytest.raises(ValueError, match="hand_frame"):
        load_align_config(overrides={"upper_body": {"hand_frame": "tracker"}})
    with pytest.raises(ValueError, match="did you mean"):
        load_align_config(overrides={"gripper": {"close_abve": 1.0}})
    cfg = load_align_config()
    assert isinstance(cfg, AlignConfig) and cfg.upper_body.sg_window == 11 and cfg.step_s == pytest.approx(0.05)

"""The blender and integrator C ABI through egohumanoid.native.actions.

ctypes layer: configs round-trip with C++ defaults, bad configs and bad inputs raise NativeError with
a message naming what to fix, rejections come back as results with their reason and message, handles
close deterministically. Semantics across the boundary: latency drop and blend weights as in the
paper. Integrator round trip: a random pose sequence -> deltas computed here with numpy/scipy
(D = inv(T_t) @ T_(t+1), rotation vector) -> integrated in C++ reproduces the poses within 1e-9.
Skipped, saying why, when the library is not built.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from egohumanoid import spec
from egohumanoid.native import _lib
from egohumanoid.paths import BUILD_DIR


@pytest.fixture(scope="module")
def A():
    try:
        from egohumanoid.native import actions

        _lib.lib()
        actions.BlenderConfig.default()
    except (_lib.NativeLibraryMissing, OSError, AttributeError) as e:
        pytest.skip(f"C++ actions library not available (build it with `make build`): {e}")
    return actions


def _chunk(rng, n=50, scale=0.005):
    a = np.zeros((n, spec.ACTION_DIM), dtype=np.float32)
    a[:, spec.LEFT_WRIST] = rng.uniform(-scale, scale, (n, 6))
    a[:, spec.RIGHT_WRIST] = rng.uniform(-scale, scale, (n, 6))
    a[:, spec.LOCOMOTION] = rng.integers(-1, 2, (n, 3))
    a[:, spec.GRIPPER] = rng.integers(0, 2, (n, 2))
    a[:, spec.DELTA_HEIGHT] = rng.uniform(-0.005, 0.005, n)
    return a


def _random_poses(rng, n, centre):
    rots = Rotation.random(n, random_state=int(rng.integers(1 << 31)))
    # a smooth-ish path: small random steps composed in the wrist frame
    T = np.zeros((n, 4, 4))
    T[:, 3, 3] = 1
    T[0, :3, :3] = rots[0].as_matrix()
    T[0, :3, 3] = centre
    for t in range(1, n):
        D = np.eye(4)
        D[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.1, 3)).as_matrix()
        D[:3, 3] = rng.normal(0, 0.01, 3)
        T[t] = T[t - 1] @ D
    return T


def _deltas(T):
    """(n, 4, 4) -> (n-1, 6): D = inv(T_t) @ T_(t+1) as (translation, rotation vector)."""
    out = np.zeros((len(T) - 1, 6))
    for t in range(len(T) - 1):
        D = np.linalg.inv(T[t]) @ T[t + 1]
        out[t, :3] = D[:3, 3]
        out[t, 3:] = Rotation.from_matrix(D[:3, :3]).as_rotvec()
    return out


# --- ctypes layer -----------------------------------------------------------------------------
def test_default_configs_match_spec(A):
    b = A.BlenderConfig.default()
    assert b.chunk_length == spec.CHUNK_LENGTH
    assert b.step_period_s == pytest.approx(spec.STEP_PERIOD_S)
    i = A.IntegratorConfig.default()
    lv = spec.LocomotionVelocity()
    assert (i.vx_forward_m_s, i.vx_backward_m_s, i.vy_m_s, i.yaw_rate_rad_s) == pytest.approx(
        (lv.vx_forward_m_s, lv.vx_backward_m_s, lv.vy_m_s, lv.yaw_rad_s)
    )


def test_bad_configs_raise_with_field_names(A):
    bad = dataclasses.replace(A.BlenderConfig.default(), max_overlap=0)
    with pytest.raises(_lib.NativeError, match="max_overlap") as e:
        A.Blender(bad)
    assert e.value.status == _lib.EGO_ERR_ARG
    bad = dataclasses.replace(A.BlenderConfig.default(), max_obs_age_us=10_000_000)
    with pytest.raises(_lib.NativeError, match="max_obs_age_us"):
        A.Blender(bad)
    bad = dataclasses.replace(A.IntegratorConfig.default(), height_min_m=2.0)
    with pytest.raises(_lib.NativeError, match="height_min_m"):
        A.Integrator(bad)
    with pytest.raises(ValueError, match="left_open_rad"):
        A.Integrator(dataclasses.replace(A.IntegratorConfig.default(), left_open_rad=(0.0,) * 6))


def test_rejections_are_results_with_messages(A):
    rng = np.random.default_rng(0)
    with A.Blender() as b:
        assert b.submit(_chunk(rng), seq=5, t_obs_us=0, t_now_us=0).accepted
        r = b.submit(_chunk(rng), seq=5, t_obs_us=0, t_now_us=10)
        assert (r.accepted, r.reason, r.reason_code) == (False, "stale", 2)
        assert "last accepted seq 5" in r.message
        r = b.submit(_chunk(rng)[:, :17], seq=6, t_obs_us=0, t_now_us=10)
        assert r.reason == "shape" and "50x18" in r.message
        c = _chunk(rng)
        c[3, 2] = np.nan
        assert b.submit(c, seq=6, t_obs_us=0, t_now_us=10).reason == "nonfinite"
        c = _chunk(rng)
        c[3, spec.LEFT_WRIST.start] = 0.2
        assert b.submit(c, seq=6, t_obs_us=0, t_now_us=10).reason == "wrist_translation"
        assert b.submit(_chunk(rng), seq=6, t_obs_us=0, t_now_us=10, step_period_s=0.1).reason == "step_period"
        assert b.submit(_chunk(rng), seq=6, t_obs_us=-2_000_000, t_now_us=10).reason == "too_old"
        cnt = b.counters()
        assert cnt["accepted"] == 1 and cnt["rejected"] == 6
        assert cnt["rejected_stale"] == cnt["rejected_shape"] == cnt["rejected_nonfinite"] == 1
        assert cnt["rejected_wrist_translation"] == cnt["rejected_step_period"] == cnt["rejected_too_old"] == 1
        with pytest.raises(ValueError, match="2-D"):
            b.submit(np.zeros(18), seq=7, t_obs_us=0, t_now_us=0)
    assert [A.reject_reason_name(i) for i in range(11)] == [
        "none",
        "shape",
        "stale",
        "future",
        "too_old",
        "step_period",
        "nonfinite",
        "discrete",
        "wrist_translation",
        "wrist_rotation",
        "height",
    ]
    assert A.reject_reason_name(99) == "unknown"


def test_closed_handles_refuse_use(A):
    b = A.Blender()
    b.close()
    b.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        b.next_action(0)
    with A.Integrator() as integ:
        pass
    with pytest.raises(RuntimeError, match="closed"):
        integ.step(np.zeros(18))


def test_integrator_bad_inputs(A):
    with A.Integrator() as integ:
        with pytest.raises(_lib.NativeError, match="rotation block"):
            integ.reset(np.diag([2.0, 1, 1, 1]), np.eye(4), 0.7)
        with pytest.raises(_lib.NativeError, match="last row"):
            bad = np.eye(4)
            bad[3, 0] = 1
            integ.reset(np.eye(4), bad, 0.7)
        integ.reset(np.eye(4), np.eye(4), 0.7)
        a = np.zeros(18)
        a[5] = np.inf
        with pytest.raises(_lib.NativeError, match="non-finite action"):
            integ.step(a)
        with pytest.raises(ValueError, match=r"\(18,\)"):
            integ.step(np.zeros(17))
        with pytest.raises(_lib.NativeError, match="step 2"):
            acts = np.zeros((4, 18))
            acts[2, 0] = np.nan
            integ.integrate(np.eye(4), np.eye(4), acts)


# --- semantics across the boundary ------------------------------------------------------------
def test_latency_drop_and_blend_weights(A):
    rng = np.random.default_rng(1)
    old, new = _chunk(rng), _chunk(rng)
    with A.Blender() as b:
        assert b.submit(old, seq=1, t_obs_us=0, t_now_us=0).accepted
        r = b.submit(new, seq=2, t_obs_us=100_000, t_now_us=230_000)  # k = 2, current grid step 4
        assert r.accepted and r.k == 2 and r.m == 10
        first, plan = b.plan()
        assert first == 4 and plan.shape == (48, 18)
        i = np.arange(10)[:, None]
        w_new = i / 9.0
        cont = [d for d in range(18) if d not in spec.DISCRETE_DIMS]
        want = ((1 - w_new) * old[4:14].astype(np.float64) + w_new * new[2:12].astype(np.float64)).astype(np.float32)
        np.testing.assert_array_equal(plan[:10, cont], want[:, cont])
        disc = list(spec.DISCRETE_DIMS)
        switch = (2 * np.arange(10) >= 9)[:, None]  # w_new >= 0.5
        np.testing.assert_array_equal(plan[:10, disc], np.where(switch, new[2:12, disc], old[4:14, disc]))
        np.testing.assert_array_equal(plan[10:], new[12:])
        s = b.next_action(230_000)
        assert s.available and s.new_step and s.step == 4
        np.testing.assert_array_equal(s.action, old[4])
        assert not b.next_action(230_001).new_step
        assert not b.next_action(10_000_000).available  # ran out: the controller holds


def test_integrator_round_trip_python_deltas(A):
    """Random pose sequences -> deltas in numpy/scipy -> integrated in C++ -> the same poses (1e-9)."""
    rng = np.random.default_rng(2)
    for _ in range(5):
        n = 200
        L = _random_poses(rng, n + 1, [0.3, 0.2, 0.1])
        R = _random_poses(rng, n + 1, [0.3, -0.2, 0.1])
        actions = np.zeros((n, spec.ACTION_DIM))
        actions[:, spec.LEFT_WRIST] = _deltas(L)
        actions[:, spec.RIGHT_WRIST] = _deltas(R)
        actions[:, spec.DELTA_HEIGHT] = rng.uniform(-0.01, 0.01, n)
        left, right, heights, clamps = A.integrate_deltas(L[0], R[0], actions, height0_m=0.7)
        assert left.shape == (n + 1, 4, 4) and clamps == 0
        assert np.max(np.abs(left - L)) < 1e-9
        assert np.max(np.abs(right - R)) < 1e-9
        np.testing.assert_allclose(
            heights, 0.7 + np.concatenate([[0], np.cumsum(actions[:, spec.DELTA_HEIGHT])]), atol=1e-12
        )


def test_integrator_step_matches_batch_and_clamps(A):
    rng = np.random.default_rng(3)
    cfg = A.IntegratorConfig.default()
    L0, R0 = np.eye(4), np.eye(4)
    L0[:3, 3] = [0.3, 0.2, 0.1]
    R0[:3, 3] = [0.3, -0.2, 0.1]
    actions = _chunk(rng, 100, scale=0.02).astype(np.float64)
    actions[:, spec.LEFT_WRIST.start] = 0.02  # drift forward until the workspace clamps (x max 0.65)
    with A.Integrator(cfg) as integ:
        left, right, heights, clamps = integ.integrate(L0, R0, actions, height0_m=0.7)
        integ.reset(L0, R0, 0.7)
        for t in range(100):
            s = integ.step(actions[t])
            np.testing.assert_array_equal(s.left_wrist, left[t + 1])
            np.testing.assert_array_equal(s.right_wrist, right[t + 1])
            assert s.height_m == heights[t + 1]
        assert clamps > 0 and s.left_clamped
        assert np.max(left[:, 0, 3]) <= cfg.left_workspace_max_m[0]
        bins = actions[-1, spec.LOCOMOTION]
        np.testing.assert_allclose(s.velocity, spec.LocomotionVelocity().to_velocity(bins))
        g = actions[-1, spec.GRIPPER] >= 0.5
        np.testing.assert_array_equal(s.hand_q_rad[:7], cfg.left_closed_rad if g[0] else cfg.left_open_rad)
        np.testing.assert_array_equal(s.hand_q_rad[7:], cfg.right_closed_rad if g[1] else cfg.right_open_rad)


def test_default_closed_postures_inside_dex3_ranges(A):
    """Closed postures curl the fingers inside the joint ranges of the reference Dex3 table."""
    from egohumanoid.paths import SHARED_REFERENCE_DIR

    md = SHARED_REFERENCE_DIR / "dex3_hand.md"
    if not md.exists():
        pytest.skip(f"optional: {md} not available: the Dex3 joint ranges come from the shared reference")
    ranges = {}
    for line in md.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[0].endswith("_link") and cells[4] != "-":
            lo, hi = map(float, cells[4].split())
            ranges[cells[0].replace("_link", "")] = (lo, hi)
    order = ["thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1"]
    cfg = A.IntegratorConfig.default()
    for side, open_, closed in (
        ("left", cfg.left_open_rad, cfg.left_closed_rad),
        ("right", cfg.right_open_rad, cfg.right_closed_rad),
    ):
        for j, name in enumerate(order):
            lo, hi = ranges[f"{side}_hand_{name}"]
            assert lo <= open_[j] <= hi and lo <= closed[j] <= hi, (side, name)
        for name in ("index_0", "index_1", "middle_0", "middle_1"):  # curled: past half-way to the far end
            lo, hi = ranges[f"{side}_hand_{name}"]
            far = lo if abs(lo) > abs(hi) else hi
            assert closed[order.index(name)] / far > 0.5, (side, name)


def test_smoother_bench_prints_json():
    exe = Path(os.environ.get("EGOHUMANOID_BUILD_DIR", BUILD_DIR)) / "bin" / "ego_bench_smoother"
    if not exe.exists():
        pytest.skip(f"{exe} not built (make build)")
    out = subprocess.run([str(exe), "--cycles", "2000"], capture_output=True, text=True, timeout=60, check=True)
    d = json.loads(out.stdout)
    assert d["joints"] == 31 and d["cycles"] == 2000
    assert 0 < d["ruckig_mean_us"] <= d["ruckig_p99_us"]
    assert d["position_interventions"] == 0 and d["velocity_interventions"] == 0 and d["errors"] == 0

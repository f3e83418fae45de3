"""`egohumanoid run --robot dds`: controller -> LCM -> ego_dds_bridge -> DDS -> the MuJoCo fake's DDS
face, against the LCM-only run of the same lock-step replay; and a guard tripping on a fault the fake
injects, with the ramp-out timed in simulated time (lock-step, so independent of the machine's load).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from egohumanoid import spec as aspec
from egohumanoid.deploy.launcher import Launcher
from egohumanoid.paths import BUILD_DIR, CONFIG_DIR
from egohumanoid.policy.replay import save_actions

pytestmark = [pytest.mark.integration, pytest.mark.slow]
pytest.importorskip("cyclonedds", reason="cyclonedds-python is built by scripts/setup.sh")
if not (BUILD_DIR / "bin" / "ego_dds_bridge").exists():
    pytest.skip("ego_dds_bridge is not built (needs Cyclone DDS: scripts/setup.sh)", allow_module_level=True)

# Stated tolerance of the DDS path against LCM only: LowCmd_ carries float32 targets and gains, and
# locomotion goes through SetVelocity requests (sent on change at most every 20 ms, unstamped), so
# the base may follow a velocity change a few steps later.
WRIST_TOL_M = 0.003
BASE_TOL_M = 0.01
YAW_TOL_RAD = 0.01


def _run(spec, timeout_s: float = 240.0) -> tuple[dict, np.ndarray]:
    import time

    with Launcher(spec) as la:
        la.start()
        t0 = time.monotonic()
        while not la.sim_done():
            la.check()
            assert time.monotonic() - t0 < timeout_s, "simulator not done in time"
            time.sleep(0.05)
    return json.loads(la.sim_summary.read_text()), np.load(spec.run_dir / "trajectory.npy")


def _bridge_config(tmp_path, **ramp) -> str:
    cfg = yaml.safe_load((CONFIG_DIR / "dds_bridge.yaml").read_text())
    cfg["ramp"].update(ramp)
    path = tmp_path / "bridge.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _replay(tmp_path) -> str:
    a = aspec.empty_actions(60)
    a[:20, 0:3] = np.array([0.0, 0.0, 0.003])  # left wrist 6 cm in 1 s
    a[:20, 6:9] = np.array([0.002, 0.0, 0.0])  # right wrist 4 cm
    a[20:50, aspec.LOCOMOTION] = (1, 0, 1)  # walk and turn 1.5 s
    a[30:, 15] = 1.0  # close the left hand
    return f"replay:{save_actions(tmp_path / 'dds_replay.npy', a)}"


def test_run_through_dds_reproduces_the_lcm_only_run(run_spec, tmp_path):
    policy = _replay(tmp_path)
    lcm_sum, lcm_traj = _run(run_spec(policy=policy, lockstep=True, duration_s=3.5))
    spec = run_spec(
        policy=policy,
        lockstep=True,
        duration_s=3.5,
        robot="dds",
        bridge_config=_bridge_config(tmp_path, soft_start_s=0.0),
    )
    dds_sum, dds_traj = _run(spec)
    n = min(len(lcm_traj), len(dds_traj))
    assert n >= 170
    d = np.abs(lcm_traj[:n] - dds_traj[:n])
    wrist = max(
        np.linalg.norm(lcm_traj[:n, 5:8] - dds_traj[:n, 5:8], axis=1).max(),
        np.linalg.norm(lcm_traj[:n, 8:11] - dds_traj[:n, 8:11], axis=1).max(),
    )
    base = np.linalg.norm(lcm_traj[:n, 1:4] - dds_traj[:n, 1:4], axis=1).max()
    print(
        f"DDS vs LCM: wrist {wrist * 1e3:.2f} mm, base {base * 1e3:.2f} mm, yaw {d[:, 4].max():.4f} rad, "
        f"closure {d[:, 11:13].max():.3f}"
    )
    assert lcm_traj[-1, 1] > 0.15, "the replay walks"  # the comparison is not between two still robots
    assert wrist < WRIST_TOL_M and base < BASE_TOL_M and d[:, 4].max() < YAW_TOL_RAD
    assert d[:, 11:13].max() < 0.05
    fake = dds_sum["dds"]
    assert fake["rejected"] == {} and fake["echo_timeouts"] == 0 and fake["counts"]["arm_sdk"] >= 1700
    assert dds_sum["lockstep_waits"]["command_timeouts"] == 0
    assert fake["fsm_id"] == 500  # the bridge started walking mode
    bridge = json.loads((spec.run_dir / "bridge_summary.json").read_text())
    assert bridge["states_bad_crc"] == 0 and bridge["loco_errors"] == 0 and bridge["commands_rejected"] == 0
    assert bridge["trip_reason"] == "stop requested (signal)"  # only the end of the run


def test_a_tilt_from_the_fake_trips_the_bridge_and_ramps_the_weight_out(run_spec, tmp_path):
    spec = run_spec(
        policy="scripted:demo",
        lockstep=True,
        duration_s=5.0,
        robot="dds",
        dds_faults=["tilt@2.0"],
        bridge_config=_bridge_config(tmp_path, soft_start_s=0.5, ramp_out_s=2.0),
    )
    summ, _ = _run(spec)
    bridge = json.loads((spec.run_dir / "bridge_summary.json").read_text())
    assert "IMU tilt" in bridge["trip_reason"]
    w = np.array(summ["dds"]["weights"])  # (sim time [us], weight) per applied arm_sdk command
    t = (w[:, 0] - w[0, 0]) / 1e6
    ramp_in = t[np.argmax(w[:, 1] >= 1.0)]
    assert 0.45 <= ramp_in <= 0.55, f"weight reached 1 after {ramp_in:.3f} s (soft_start_s 0.5)"
    after = w[t >= 2.0 - 1e-9]
    assert np.all(np.diff(after[:, 1]) <= 1e-6), "after the trip the weight only goes down"
    t_zero = (after[np.argmax(after[:, 1] <= 0.0), 0] - w[0, 0]) / 1e6
    assert after[-1, 1] == 0.0 and 3.95 <= t_zero <= 4.06, f"weight 0 at {t_zero:.3f} s (trip at 2.0, ramp 2.0 s)"
    assert summ["lockstep_waits"]["command_timeouts"] == 0  # the stopped bridge still ticks the fake

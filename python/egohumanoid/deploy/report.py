"""The run report: report.json and a PNG of the base and wrist trajectories.

Sources: the simulator's summary (final base pose, wrist poses in the base frame, its counters),
the policy client's summary (inference and image latency; for a remote ``openpi:`` policy the
round trip, the server's and the policy's own time, and the frames it could not answer), and the recorded LCM log (the
controller's status: mode changes and counters; camera-frame-to-first-joint-command latency).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from egohumanoid.transport.log import read_log

_STATUS_FIELDS = (
    "timestamp_us",
    "mode",
    "mode_name",
    "mode_since_us",
    "mode_reason",
    "cycles",
    "overruns",
    "chunks_received",
    "chunks_accepted",
    "chunks_rejected",
    "reject_stale",
    "reject_nonfinite",
    "reject_shape",
    "reject_bounds",
    "messages_rejected",
    "queue_drops",
    "chunks_superseded",
    "ik_unreachable",
    "active_chunk_seq",
    "last_chunk_age_us",
    "cycle_mean_us",
    "cycle_p99_us",
    "cycle_max_us",
    "chunk_latency_p50_us",
    "chunk_latency_p99_us",
    "state_age_us",
    "realtime_priority",
    "memory_locked",
    "error_count",
    "last_error_us",
    "last_error",
)


def status_dict(m) -> dict:
    return {f: getattr(m, f) for f in _STATUS_FIELDS if hasattr(m, f)}


def _pct(v: list[float]) -> dict:
    if not v:
        return {}
    a = np.asarray(v, dtype=float)
    return {
        "n": int(a.size),
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


def analyse_log(path: Path, suffix: str) -> dict:
    """Controller status (last, mode changes), message counts, camera-to-command latency."""
    counts: dict[str, int] = {}
    undecodable: dict[str, int] = {}
    last_status = None  # the last status while the robot was still publishing state
    final_status = None  # the very last status (after the sim stopped, real time: HOLD on stale state)
    last_state_ts = None
    modes: list[dict] = []
    pending_obs: int | None = None
    cam_to_cmd_ms: list[float] = []
    t0 = None
    for key, _, msg in read_log(
        path,
        suffix,
        (
            "controller_status",
            "action_chunk",
            "joint_command",
            "robot_state",
            "locomotion_command",
            "camera_rgb",
            "sim_clock",
            "operator_command",
        ),
    ):
        counts[key] = counts.get(key, 0) + 1
        if msg is None:
            undecodable[key] = undecodable.get(key, 0) + 1
            continue
        if key == "robot_state":
            last_state_ts = msg.timestamp_us
        elif key == "controller_status":
            if t0 is None:
                t0 = msg.timestamp_us
            if not modes or modes[-1]["mode"] != msg.mode_name:
                # when the controller entered the mode, and why (the status that first shows it comes later)
                modes.append(
                    {
                        "timestamp_us": msg.timestamp_us,
                        "mode": msg.mode_name,
                        "since_us": msg.mode_since_us,
                        "reason": msg.mode_reason,
                    }
                )
            final_status = msg
            if last_state_ts is not None and msg.timestamp_us - last_state_ts < 40_000:
                last_status = msg
        elif key == "action_chunk":
            if pending_obs is None:
                pending_obs = msg.obs_timestamp_us
        elif key == "joint_command" and pending_obs is not None:
            cam_to_cmd_ms.append((msg.timestamp_us - pending_obs) / 1e3)
            pending_obs = None
    return {
        "messages": counts,
        "undecodable_messages": undecodable,
        "controller": status_dict(last_status) if last_status is not None else None,
        "controller_final": status_dict(final_status) if final_status is not None else None,
        "mode_changes": modes,
        "last_state_timestamp_us": last_state_ts,
        "camera_to_first_joint_command_ms": _pct(cam_to_cmd_ms),
    }


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def build_report(run_dir: Path, suffix: str, meta: dict) -> dict:
    sim = _load(run_dir / "sim_summary.json")
    clients = sorted(run_dir.glob("client_summary*.json"))
    client = [json.loads(p.read_text()) for p in clients]
    lg = analyse_log(run_dir / "lcm.log", suffix) if (run_dir / "lcm.log").exists() else {}
    ctl = lg.get("controller") or {}
    rep = {
        "run": meta,
        "final_base": sim["final_base"] if sim else None,
        "final_wrists_base": sim["final_wrists_base"] if sim else None,
        "initial_wrists_base": sim["initial_wrists_base"] if sim else None,
        "controller": ctl,
        "controller_after_sim_stopped": lg.get("controller_final"),
        "mode_changes": lg.get("mode_changes", []),
        "last_state_timestamp_us": lg.get("last_state_timestamp_us"),
        "latency": {
            "camera_to_first_joint_command_ms": lg.get("camera_to_first_joint_command_ms", {}),
            "chunk_transport_us": {"p50": ctl.get("chunk_latency_p50_us"), "p99": ctl.get("chunk_latency_p99_us")},
            "inference_ms": [c.get("inference_ms", {}) for c in client],
            "image_message_ms": [c.get("image_latency_ms", {}) for c in client],
            # remote policies (openpi:ws://...): wall clock on the client / the server, whatever the run's clock
            "policy_round_trip_ms": [c["remote"]["round_trip_ms"] for c in client if "remote" in c],
            "server_infer_ms": [c["remote"]["server_infer_ms"] for c in client if "remote" in c],
            "server_policy_infer_ms": [c["remote"]["policy_infer_ms"] for c in client if "remote" in c],
            "clock": "simulated time (lock-step)" if meta.get("lockstep") else "wall clock (CLOCK_REALTIME)",
        },
        "sim": {
            k: sim[k]
            for k in (
                "sim_time_s",
                "wall_time_s",
                "real_time_factor",
                "camera_frames",
                "render_ms",
                "rejected",
                "rejected_total",
                "lockstep_waits",
                "grasp_events",
                "holding",
            )
        }
        if sim
        else None,
        "client": client,
        "policy_unavailable": sum(c.get("policy_unavailable", 0) for c in client),
        "messages": lg.get("messages", {}),
        "undecodable_messages": lg.get("undecodable_messages", {}),
    }
    return rep


def plot_trajectories(traj: np.ndarray, out: Path, title: str = "") -> Path:
    """PNG: base path (top view), base height and yaw, wrist positions in the base frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    if len(traj):
        t = traj[:, 0]
        x, y, z, yaw = traj[:, 1], traj[:, 2], traj[:, 3], traj[:, 4]
        a = ax[0, 0]
        a.plot(x, y, "k-", lw=1.5)
        step = max(1, len(t) // 15)
        a.quiver(
            x[::step], y[::step], np.cos(yaw[::step]), np.sin(yaw[::step]), color="tab:blue", scale=25, width=0.004
        )
        a.plot(x[0], y[0], "go", label="start")
        a.plot(x[-1], y[-1], "rs", label="end")
        a.set_xlabel("x [m]")
        a.set_ylabel("y [m]")
        a.set_title("base (pelvis) path, world, top view")
        a.axis("equal")
        a.grid(alpha=0.3)
        a.legend(loc="best")
        a = ax[0, 1]
        a.plot(t, z, label="height [m]")
        a.plot(t, yaw, label="yaw [rad]")
        a.set_xlabel("t [s]")
        a.set_title("base height and yaw")
        a.grid(alpha=0.3)
        a.legend(loc="best")
        for h, (col, name) in enumerate(((5, "left"), (8, "right"))):
            a = ax[1, h]
            for i, c in enumerate("xyz"):
                a.plot(t, traj[:, col + i], label=c)
            a.set_xlabel("t [s]")
            a.set_ylabel("[m]")
            a.set_title(f"{name} wrist (palm site) in the base frame")
            a.grid(alpha=0.3)
            a.legend(loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out

"""Scripted operator input for the simulated headset: a YAML file of keyframes (``controls=PATH``
in a ``sim:`` source spec) and a standing operator's stream (``sim:static[:SECONDS]``), so teleop
sessions run and are tested without a headset.

Keyframes: a list of mappings with ``t`` [s from the stream's start] and any of
``left_controller`` / ``right_controller`` / ``headset`` (pose rows ``x y z qx qy qz qw`` in the
SDK's y-up world: linearly interpolated between keyframes, quaternions normalised),
``left_trigger`` ``right_trigger`` ``left_grip`` ``right_grip`` (0..1), ``left_axis`` ``right_axis``
(``[x, y]``, x right, y forward), ``A`` ``B`` ``X`` ``Y`` (bools): scalars, sticks and buttons hold
their value until the next keyframe that names them. A pose given at one keyframe only holds too.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from egohumanoid.capture.sim_source import SimStream

POSES = ("left_controller", "right_controller", "headset")
HELD = ("left_trigger", "right_trigger", "left_grip", "right_grip", "left_axis", "right_axis", "A", "B", "X", "Y")

#: Where a standing operator's devices are at rest (y-up world, metres): headset at 1.6 m looking
#: along -z; controllers 0.35 m in front of the chest, 0.2 m to each side.
REST = {
    "headset": [0.0, 1.6, 0.0, 0.0, 0.0, 0.0, 1.0],
    "left_controller": [-0.2, 1.1, -0.35, 0.0, 0.0, 0.0, 1.0],
    "right_controller": [0.2, 1.1, -0.35, 0.0, 0.0, 0.0, 1.0],
}


class ControlScript:
    """``controls(t_s) -> dict`` for :class:`~egohumanoid.capture.sim_source.SimSource`."""

    def __init__(self, keyframes: list[dict], source: str = "<controls>"):
        if not isinstance(keyframes, list) or not keyframes:
            raise ValueError(f"{source}: controls must be a non-empty list of keyframes")
        known = {"t", *POSES, *HELD}
        last = -np.inf
        for i, k in enumerate(keyframes):
            if not isinstance(k, dict) or "t" not in k:
                raise ValueError(f"{source}: keyframe {i} needs a time 't'")
            bad = set(k) - known
            if bad:
                raise ValueError(f"{source}: keyframe {i} has unknown key(s) {sorted(bad)}; known: {sorted(known)}")
            if float(k["t"]) < last:
                raise ValueError(f"{source}: keyframe {i} at t={k['t']} is before the one above it")
            last = float(k["t"])
            for p in POSES:
                if p in k and np.asarray(k[p], float).shape != (7,):
                    raise ValueError(f"{source}: keyframe {i}: {p} must be 7 numbers (x y z qx qy qz qw)")
        self.keys = keyframes
        self.t = np.array([float(k["t"]) for k in keyframes])

    @staticmethod
    def load(path: str | Path) -> ControlScript:
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"controls file {p} not found")
        return ControlScript(yaml.safe_load(p.read_text()), str(p))

    def __call__(self, t: float) -> dict:
        out: dict = {}
        for name in HELD:
            for k in self.keys:
                if k["t"] > t:
                    break
                if name in k:
                    out[name] = k[name]
        for name in POSES:
            at = [(float(k["t"]), np.asarray(k[name], float)) for k in self.keys if name in k]
            if not at:
                continue
            times = np.array([a for a, _ in at])
            j = int(np.searchsorted(times, t, side="right"))
            if j == 0:
                row = at[0][1]
            elif j == len(at):
                row = at[-1][1]
            else:
                (t0, r0), (t1, r1) = at[j - 1], at[j]
                u = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
                q1 = r1[3:] if np.dot(r0[3:], r1[3:]) >= 0 else -r1[3:]
                row = np.concatenate([(1 - u) * r0[:3] + u * r1[:3], (1 - u) * r0[3:] + u * q1])
                row[3:] /= np.linalg.norm(row[3:])
            out[name] = row
        return out


def static_stream(duration_s: float = 600.0, rate_hz: float = 100.0) -> SimStream:
    """A standing operator: headset and controllers at :data:`REST`, no body or hand tracking."""
    n = int(duration_s * rate_hz) + 1
    return SimStream(
        t_rel_s=np.arange(n) / rate_hz,
        body=np.zeros((n, 24, 7)),
        hands=np.zeros((n, 2, 26, 7)),
        hand_active=np.zeros((n, 2)),
        controllers=np.repeat(np.array([[REST["left_controller"], REST["right_controller"]]]), n, axis=0),
        headset=np.repeat(np.array([REST["headset"]]), n, axis=0),
        path="static",
    )

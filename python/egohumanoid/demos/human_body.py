"""A kinematic human body: proportional segment lengths from the body height, and the 24 PICO body
joints and 2 x 26 OpenXR hand joints of a posture.

Segment lengths are fractions of the body height (Drillis & Contini's proportions, as tabulated in
Winter's *Biomechanics and Motor Control of Human Movement*): eye height 0.936 H, shoulder height
0.818 H, hip height 0.530 H, shoulder width 0.259 H, upper arm 0.186 H, forearm 0.146 H, hand
0.108 H, thigh 0.245 H, shank 0.246 H. A posture is the pelvis pose (position, heading), a torso
lean, the two end-effector poses (palm centre, x toward the fingers, z out of the back of the hand,
as the action space defines them) and the finger curl of each hand; arms and legs follow by
two-bone inverse kinematics (elbows down and out, knees forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egohumanoid.formats.human_hdf5 import BODY, HAND
from egohumanoid.formats.synthetic import hand_joints_in_ee

#: Segment lengths and heights as fractions of the body height.
RATIOS = {
    "eye_z": 0.936,
    "head_z": 0.91,
    "neck_z": 0.85,
    "shoulder_z": 0.818,
    "pelvis_z": 0.55,
    "hip_z": 0.530,
    "shoulder_half": 0.1295,
    "hip_half": 0.05,
    "upper_arm": 0.186,
    "forearm": 0.146,
    "hand": 0.108,
    "thigh": 0.245,
    "shank": 0.246,
    "ankle_z": 0.039,
    "foot": 0.10,
}
#: The hand model of formats/synthetic.py is a 1.70 m person's; other heights scale it.
HAND_MODEL_HEIGHT_M = 1.70
#: The eyes sit this far ahead of the head joint (the headset's tracked point) [m, per m of height].
EYE_FORWARD = 0.05


@dataclass(frozen=True)
class BodyShape:
    """One person's proportions. ``height_m`` in [1.60, 1.80] for the demonstrators here."""

    height_m: float = 1.70

    def __post_init__(self):
        if not 1.4 <= self.height_m <= 2.1:
            raise ValueError(f"body height {self.height_m} m is outside 1.4-2.1 m")

    def __getattr__(self, name: str) -> float:
        if name in RATIOS:
            return RATIOS[name] * self.height_m
        raise AttributeError(name)

    @property
    def arm_m(self) -> float:
        return self.upper_arm + self.forearm

    @property
    def hand_scale(self) -> float:
        return self.height_m / HAND_MODEL_HEIGHT_M

    @property
    def torso_m(self) -> float:
        """Pelvis joint to the shoulder line [m]."""
        return self.shoulder_z - self.pelvis_z


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def two_bone(
    root: np.ndarray, tip: np.ndarray, l1: float, l2: float, pole: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) root and target -> the middle joint (elbow, knee) and the reached tip, bending toward
    ``pole`` (N, 3); a target out of reach is approached along the line (straight limb)."""
    d = tip - root
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    reach = np.clip(dist, abs(l1 - l2) + 1e-4, l1 + l2 - 1e-4)
    u = _unit(d)
    tip_r = root + u * reach
    a = (l1**2 - l2**2 + reach**2) / (2 * reach)  # along the root-tip line
    h = np.sqrt(np.maximum(l1**2 - a**2, 0.0))
    side = pole - np.sum(pole * u, axis=-1, keepdims=True) * u
    side = _unit(np.where(np.linalg.norm(side, axis=-1, keepdims=True) > 1e-6, side, np.cross(u, [0.0, 1.0, 0.0])))
    return root + u * a + side * h, tip_r


@dataclass
class Posture:
    """N postures in a z-up world."""

    pelvis: np.ndarray  # (N, 3) pelvis joint [m]
    heading: np.ndarray  # (N,) pelvis heading (yaw) incl. gait sway [rad]
    lean: np.ndarray  # (N,) forward torso lean [rad]
    ee_world: np.ndarray  # (N, 2, 4, 4) palm (EE) poses, left then right
    curl: np.ndarray  # (N, 2) finger closure in [0, 1]
    feet: np.ndarray  # (N, 2, 3) ankle positions, left then right [m]


def skeleton(shape: BodyShape, p: Posture) -> tuple[np.ndarray, np.ndarray]:
    """The posture's joints: body (N, 24, 3) and hands (N, 2, 26, 3) in the world [m]."""
    n = len(p.pelvis)
    c, s = np.cos(p.heading), np.sin(p.heading)
    fwd = np.stack([c, s, np.zeros(n)], axis=1)
    left = np.stack([-s, c, np.zeros(n)], axis=1)
    up = np.array([0.0, 0.0, 1.0])
    cl, sl = np.cos(p.lean)[:, None], np.sin(p.lean)[:, None]
    spine_dir = cl * up + sl * fwd  # the torso leans forward
    body = np.zeros((n, 24, 3))
    pel = p.pelvis
    body[:, BODY["pelvis"]] = pel
    torso = shape.torso_m
    for name, f in (("spine1", 0.2), ("spine2", 0.45), ("spine3", 0.7)):
        body[:, BODY[name]] = pel + f * torso * spine_dir
    neck = pel + (shape.neck_z - shape.pelvis_z) * spine_dir
    body[:, BODY["neck"]] = neck
    body[:, BODY["head"]] = pel + (shape.head_z - shape.pelvis_z) * spine_dir
    sh_c = pel + torso * spine_dir
    for k, side in enumerate(("left", "right")):
        sgn = 1.0 if k == 0 else -1.0
        body[:, BODY[f"{side}_collar"]] = sh_c + sgn * 0.35 * shape.shoulder_half * left
        shoulder = sh_c + sgn * shape.shoulder_half * left
        body[:, BODY[f"{side}_shoulder"]] = shoulder
        ee = p.ee_world[:, k]
        hand = hand_joints_in_ee(p.curl[:, k], side) * shape.hand_scale
        hj = np.einsum("nij,nkj->nki", ee[:, :3, :3], hand) + ee[:, None, :3, 3]
        wrist = hj[:, HAND["wrist"]]
        pole = -up + sgn * 0.5 * left - 0.3 * fwd  # elbows down, a little out and back
        elbow, _ = two_bone(shoulder, wrist, shape.upper_arm, shape.forearm, pole)
        body[:, BODY[f"{side}_elbow"]] = elbow
        body[:, BODY[f"{side}_wrist"]] = wrist
        body[:, BODY[f"{side}_hand"]] = hj[:, HAND["palm"]]
        hip = pel - (shape.pelvis_z - shape.hip_z) * up + sgn * shape.hip_half * left
        body[:, BODY[f"{side}_hip"]] = hip
        ankle = p.feet[:, k]
        knee, ankle_r = two_bone(hip, ankle, shape.thigh, shape.shank, fwd)
        body[:, BODY[f"{side}_knee"]] = knee
        body[:, BODY[f"{side}_ankle"]] = ankle_r
        body[:, BODY[f"{side}_foot"]] = ankle_r + shape.foot * fwd - shape.ankle_z * up
        if k == 0:
            hands = np.zeros((n, 2, 26, 3))
        hands[:, k] = hj
    return body, hands


def palm_sides(shape: BodyShape) -> float:
    """Half the distance between the palms in a relaxed two-hand carry [m]."""
    return 0.9 * shape.shoulder_half

"""Stage detectors on constructed states: every success path and the paper's failure cases.

States are built by hand (no physics): a robot pose, palms, measured hand closures, objects with
their grip boxes and velocities, target regions, faces and contacts. Each scenario is a list of
states fed to a TaskTracker at 20 Hz.
"""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid.tasks.state import Box, Face, ObjectState, TaskState
from egohumanoid.tasks.tracker import TaskTracker, average_score, stage_rates, success_rate

I3 = np.eye(3)
DT = 0.05


def B(c, half) -> Box:
    return Box(np.array(c, float), I3, np.array(half, float))


def obj(pos, half, vel=(0, 0, 0), rot=I3) -> ObjectState:
    pos = np.array(pos, float)
    return ObjectState(
        pos,
        np.array(rot, float),
        np.array(vel, float),
        np.zeros(3),
        Box(pos, np.array(rot, float), np.array(half, float)),
    )


def S(
    t,
    base,
    objects,
    *,
    closure=(1.0, 1.0),
    palms=None,
    palm_vel=None,
    base_vel=(0, 0, 0),
    yaw=0.0,
    regions=None,
    faces=None,
    contacts=(),
) -> TaskState:
    base = np.array([base[0], base[1], 0.78])
    if palms is None:
        palms = [base + [0.28, 0.18, 0.02], base + [0.28, -0.18, 0.02]]
    return TaskState(
        t=t,
        base_pos=base,
        base_yaw=yaw,
        base_vel=np.array(base_vel, float),
        base_yaw_rate=0.0,
        palms=np.array(palms, float),
        palm_vel=np.zeros((2, 3)) if palm_vel is None else np.array(palm_vel),
        closure=np.array(closure, float),
        objects=objects,
        regions=regions or {},
        faces=faces or {},
        contacts=frozenset(contacts),
    )


def run(task: str, states) -> TaskTracker:
    tr = TaskTracker(task)
    for s in states:
        if not tr.update(s):
            break
    return tr


def frames(t0: float, seconds: float):
    return [t0 + k * DT for k in range(int(round(seconds / DT)) + 1)]


# ---- Pillow Placement: bed face at x = 2 (normal -x), head region centred at (2.3, 0) ---------------
P_REG = {"target": B([2.3, 0.0, 0.5], [0.27, 0.27, 0.1])}
P_FACE = {"bed": Face(np.array([2.0, 0.0, 0.42]), np.array([-1.0, 0.0, 0.0]))}
PILLOW = [0.17, 0.16, 0.065]


def pillow_carry_states(t0=0.0, x_stop=1.7):
    """Walk from x = 0 to x_stop holding the pillow between the palms, then stand."""
    out = []
    for t in frames(t0, 3.0):
        x = min(x_stop, 0.6 * t)
        v = 0.6 if x < x_stop else 0.0
        p = obj([x + 0.33, 0, 0.8], PILLOW, vel=(v, 0, 0))
        out.append(
            S(t, (x, 0), {"pillow": p}, base_vel=(v, 0, 0), palm_vel=[[v, 0, 0]] * 2, regions=P_REG, faces=P_FACE)
        )
    return out


def pillow_rest_states(t0, pos, contacts, base=(1.7, 0)):
    """Released (hands open and withdrawn), the pillow resting at ``pos``."""
    far = [[base[0] + 0.1, 0.4, 1.0], [base[0] + 0.1, -0.4, 1.0]]
    return [
        S(
            t,
            base,
            {"pillow": obj(pos, PILLOW)},
            closure=(0, 0),
            palms=far,
            regions=P_REG,
            faces=P_FACE,
            contacts=contacts,
        )
        for t in frames(t0, 1.0)
    ]


def test_pillow_success():
    tr = run(
        "pillow_placement", pillow_carry_states() + pillow_rest_states(3.1, [2.3, 0.05, 0.49], [("pillow", "target")])
    )
    assert tr.result.stages == [True, True] and tr.result.success and tr.result.score == 1.0
    assert tr.result.ended == "success"


def test_pillow_dropped_during_carry_fails_s1():
    states = pillow_carry_states()
    dropped = [
        S(
            s.t,
            s.base_pos,
            s.objects,
            closure=(0.0, 0.0),
            base_vel=s.base_vel,
            palm_vel=s.palm_vel,
            regions=P_REG,
            faces=P_FACE,
        )
        if s.t > 1.0
        else s
        for s in states
    ]
    tr = run("pillow_placement", dropped)
    assert tr.result.stages == [False, False] and tr.result.score == 0.0
    assert tr.result.failure["stage"] == "carry" and "dropped" in tr.result.failure["reason"]


def test_pillow_carried_but_stopped_too_far_never_passes_s1():
    tr = run("pillow_placement", pillow_carry_states(x_stop=1.0))
    assert tr.result.stages == [False, False] and not tr.done


def test_pillow_outside_head_region_fails_s2():
    tr = run(
        "pillow_placement", pillow_carry_states() + pillow_rest_states(3.1, [2.3, 0.7, 0.49], [("pillow", "target")])
    )
    assert tr.result.stages == [True, False] and tr.result.score == 0.5
    assert tr.result.failure == {
        "stage": "place",
        "reason": "pillow placed outside the target region",
        "t_s": pytest.approx(3.6),
    }


def test_pillow_slid_off_bed_fails_s2():
    tr = run(
        "pillow_placement", pillow_carry_states() + pillow_rest_states(3.1, [1.9, 0.0, 0.07], [("pillow", "floor")])
    )
    assert tr.result.stages == [True, False] and "floor" in tr.result.failure["reason"]


def test_pillow_still_sliding_is_not_placed():
    moving = [
        S(
            s.t,
            s.base_pos,
            {"pillow": obj(s.objects["pillow"].pos, PILLOW, vel=(0.2, 0, 0))},
            closure=(0, 0),
            palms=s.palms,
            regions=P_REG,
            faces=P_FACE,
            contacts=s.contacts,
        )
        for s in pillow_rest_states(3.1, [2.3, 0.0, 0.49], [("pillow", "target")])
    ]
    tr = run("pillow_placement", pillow_carry_states() + moving)
    assert tr.result.stages == [True, False] and not tr.done


# ---- Trash Disposal: bin face at x = 2 (normal -x), interior box behind it -------------------------
T_REG = {"interior": B([2.2, 0.0, 0.33], [0.18, 0.22, 0.31]), "opening": B([2.0, 0.0, 0.76], [0.02, 0.13, 0.11])}
T_FACE = {"bin": Face(np.array([2.0, 0.0, 0.76]), np.array([-1.0, 0.0, 0.0]))}
CAN = [0.033, 0.033, 0.06]


def trash_carry_states(x_stop=1.7):
    out = []
    for t in frames(0.0, 3.0):
        x = min(x_stop, 0.6 * t)
        v = 0.6 if x < x_stop else 0.0
        base = np.array([x, 0.0, 0.78])
        palms = [base + [0.28, 0.18, 0.02], base + [0.28, -0.18, 0.02]]
        out.append(
            S(
                t,
                (x, 0),
                {"trash": obj(palms[1] + [0.03, 0, 0], CAN, vel=(v, 0, 0))},
                closure=(0, 1),
                palms=palms,
                base_vel=(v, 0, 0),
                palm_vel=[[v, 0, 0]] * 2,
                regions=T_REG,
                faces=T_FACE,
            )
        )
    return out


def trash_rest(t0, pos, contacts):
    far = [[1.9, 0.3, 0.8], [1.9, -0.3, 0.8]]
    return [
        S(
            t,
            (1.7, 0),
            {"trash": obj(pos, CAN)},
            closure=(0, 0),
            palms=far,
            regions=T_REG,
            faces=T_FACE,
            contacts=contacts,
        )
        for t in frames(t0, 1.0)
    ]


def test_trash_success():
    tr = run("trash_disposal", trash_carry_states() + trash_rest(3.1, [2.2, 0.0, 0.08], [("trash", "inside")]))
    assert tr.result.stages == [True, True] and tr.result.success


def test_trash_stuck_on_rim_fails_s2():
    tr = run("trash_disposal", trash_carry_states() + trash_rest(3.1, [2.0, 0.0, 0.68], [("trash", "rim")]))
    assert tr.result.stages == [True, False] and tr.result.failure["reason"] == "trash stuck at the rim"


def test_trash_left_outside_fails_s2():
    tr = run("trash_disposal", trash_carry_states() + trash_rest(3.1, [1.8, 0.3, 0.06], [("trash", "floor")]))
    assert tr.result.stages == [True, False] and "outside" in tr.result.failure["reason"]


def test_trash_approach_facing_away_does_not_pass_s1():
    turned = [
        S(
            s.t,
            s.base_pos,
            s.objects,
            closure=s.closure,
            palms=s.palms,
            base_vel=s.base_vel,
            palm_vel=s.palm_vel,
            yaw=1.2,
            regions=T_REG,
            faces=T_FACE,
        )
        for s in trash_carry_states()
    ]
    assert run("trash_disposal", turned).result.stages == [False, False]


# ---- Toy Transfer: toy on a stand at (1.3, 0), table region centred at (0.5, 2.0) ---------------------
TOY = [0.06, 0.15, 0.07]
Y_REG = {"target": B([0.5, 2.0, 0.78], [0.45, 0.18, 0.1])}


def toy_states(one_hand=False, place_at=(0.5, 2.0, 0.77), place_contacts=(("toy", "target"),)):
    out, t = [], 0.0
    toy0 = np.array([1.3, 0.0, 0.79])
    for t in frames(0.0, 2.0):  # walk up to the stand
        x = min(1.0, 0.6 * t)
        v = 0.6 if x < 1.0 else 0.0
        out.append(
            S(
                t,
                (x, 0),
                {"toy": obj(toy0, TOY)},
                closure=(0, 0),
                base_vel=(v, 0, 0),
                regions=Y_REG,
                contacts=[("toy", "support")],
            )
        )
    base = np.array([1.0, 0.0, 0.78])
    palms = np.array([toy0 + [0, 0.18, 0], toy0 + [0, -0.18, 0]])
    closure = (1.0, 0.0) if one_hand else (1.0, 1.0)
    for k, t in enumerate(frames(2.05, 1.0)):  # close and lift 10 cm
        lift = min(0.1, 0.2 * k * DT)
        out.append(
            S(
                t,
                base[:2],
                {"toy": obj(toy0 + [0, 0, lift], TOY)},
                closure=closure,
                palms=palms + [0, 0, lift],
                regions=Y_REG,
                contacts=[] if lift > 0 else [("toy", "support")],
            )
        )
    lifted = toy0 + [0, 0, 0.1]
    for k, t in enumerate(frames(3.1, 3.0)):  # turn left and walk to (0.5, 1.45), facing +y
        f = min(1.0, k * DT / 2.5)
        b = np.array([1.0 - 0.5 * f, 1.45 * f, 0.78])
        v = (np.array([-0.5, 1.45, 0]) / 2.5) if f < 1 else np.zeros(3)
        rel = lifted - base
        c, s_ = np.cos(np.pi / 2 * f), np.sin(np.pi / 2 * f)
        r = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
        toy_p = b + r @ rel
        out.append(
            S(
                t,
                b[:2],
                {"toy": obj(toy_p, TOY, vel=v, rot=r)},
                closure=closure,
                yaw=np.pi / 2 * f,
                palms=[toy_p + r @ [0, 0.18, 0], toy_p + r @ [0, -0.18, 0]],
                base_vel=v,
                palm_vel=[v, v],
                regions=Y_REG,
            )
        )
    far = [[0.3, 1.4, 1.0], [0.7, 1.4, 1.0]]
    for t in frames(6.2, 1.0):  # released on the table (or wherever given)
        out.append(
            S(
                t,
                (0.5, 1.45),
                {"toy": obj(place_at, TOY)},
                closure=(0, 0),
                palms=far,
                yaw=np.pi / 2,
                regions=Y_REG,
                contacts=place_contacts,
            )
        )
    return out


def test_toy_success():
    tr = run("toy_transfer", toy_states())
    assert tr.result.stages == [True, True, True, True], tr.result.failure


def test_toy_one_hand_grasp_fails_s2():
    tr = run("toy_transfer", toy_states(one_hand=True))
    assert tr.result.stages == [True, False, False, False]
    assert tr.result.failure["stage"] == "grasp" and "one-hand" in tr.result.failure["reason"]


def test_toy_placed_then_falling_off_table_fails_s4():
    tr = run("toy_transfer", toy_states(place_at=(0.5, 2.3, 0.1), place_contacts=(("toy", "floor"),)))
    assert tr.result.stages == [True, True, True, False] and tr.result.score == 0.75
    assert tr.result.failure["stage"] == "place"


def test_toy_knocked_off_stand_fails_s1():
    states = [
        S(
            s.t,
            s.base_pos,
            {"toy": obj([1.5, 0, 0.05], TOY)},
            closure=(0, 0),
            regions=Y_REG,
            contacts=[("toy", "floor")],
        )
        for s in toy_states()[:5]
    ]
    tr = run("toy_transfer", states)
    assert tr.result.stages == [False] * 4 and "knocked" in tr.result.failure["reason"]


# ---- Cart Stowing: toy on a table at (1.6, 0.5); the cart's handle at the right palm ------------------
HANDLE = [0.015, 0.21, 0.015]
C_TOY = [0.045, 0.045, 0.045]


def cart_obj(x, y=0.0):
    c = obj([x + 0.45, y + 0.18, 0.5], [0.3, 0.25, 0.3])
    return ObjectState(c.pos, I3, np.zeros(3), np.zeros(3), B([x, y, 0.8], HANDLE))


def cart_regions(x):
    return {"basket": B([x + 0.45, 0.0, 0.55], [0.26, 0.24, 0.12])}


def cart_states(stow=True, push_before_stow=False):
    out = []
    toy = np.array([1.6, 0.5, 0.8])
    for t in frames(0.0, 3.0):  # push the cart 1.3 m holding the handle with both hands
        x = min(1.3, 0.6 * t)
        v = 0.6 if x < 1.3 else 0.0
        out.append(
            S(
                t,
                (x, 0),
                {"toy": obj(toy, C_TOY), "cart": cart_obj(x + 0.28)},
                base_vel=(v, 0, 0),
                regions=cart_regions(x + 0.28),
                contacts=[("toy", "support"), ("cart", "floor")],
            )
        )
    base = np.array([1.3, 0.0, 0.78])
    cx = 1.58
    for t in frames(3.05, 0.5):  # let go of the handle, take the toy with the left hand
        held = toy + [0, 0, 0.05]
        out.append(
            S(
                t,
                base[:2],
                {"toy": obj(held, C_TOY), "cart": cart_obj(cx)},
                closure=(1, 0),
                palms=[held, base + [0.28, -0.18, 0.02]],
                regions=cart_regions(cx),
                contacts=[("cart", "floor")],
            )
        )
    if push_before_stow:  # push on with the toy still in the left hand
        for k, t in enumerate(frames(3.6, 2.0)):
            dx = 0.5 * k * DT
            b = base + [dx, 0, 0]
            held = toy + [dx, 0, 0.05]
            out.append(
                S(
                    t,
                    b[:2],
                    {"toy": obj(held, C_TOY, vel=(0.5, 0, 0)), "cart": cart_obj(cx + dx)},
                    closure=(1, 1),
                    palms=[held, [cx + dx, -0.0, 0.8]],
                    base_vel=(0.5, 0, 0),
                    palm_vel=[[0.5, 0, 0]] * 2,
                    regions=cart_regions(cx + dx),
                    contacts=[("cart", "floor")],
                )
            )
        return out
    drop = [cx + 0.45, 0.0, 0.45] if stow else [cx + 0.45, 0.6, 0.04]
    contacts = [("toy", "basket")] if stow else [("toy", "floor")]
    for t in frames(3.6, 1.0):  # released over the basket (or beside it)
        out.append(
            S(
                t,
                base[:2],
                {"toy": obj(drop, C_TOY), "cart": cart_obj(cx)},
                closure=(0, 0),
                palms=[base + [0.2, 0.3, 1.0], base + [0.2, -0.3, 1.0]],
                regions=cart_regions(cx),
                contacts=contacts + [("cart", "floor")],
            )
        )
    for k, t in enumerate(frames(4.65, 2.0)):  # grip the handle again and push on 0.8 m
        dx = 0.4 * k * DT
        b = base + [dx, 0, 0]
        out.append(
            S(
                t,
                b[:2],
                {"toy": obj([cx + dx + 0.45, 0, 0.45], C_TOY, vel=(0.4, 0, 0)), "cart": cart_obj(cx + dx)},
                base_vel=(0.4, 0, 0),
                palms=[[cx + dx, 0.36, 0.8], [cx + dx, 0.0, 0.8]],
                regions=cart_regions(cx + dx),
                contacts=[("toy", "basket"), ("cart", "floor")],
            )
        )
    return out


def test_cart_success():
    tr = run("cart_stowing", cart_states())
    assert tr.result.stages == [True, True, True, True], tr.result.failure


def test_cart_toy_released_outside_basket_fails_s3():
    tr = run("cart_stowing", cart_states(stow=False))
    assert tr.result.stages == [True, True, False, False]
    assert tr.result.failure["stage"] == "stow" and "outside the basket" in tr.result.failure["reason"]


def test_cart_pushed_before_stowing_does_not_count_s4():
    tr = run("cart_stowing", cart_states(push_before_stow=True))
    assert tr.result.stages == [True, True, False, False]


def test_cart_tipped_over_fails():
    c, s_ = np.cos(0.6), np.sin(0.6)
    tipped = np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]])
    states = cart_states()[:3]
    bad = [
        S(
            s.t,
            s.base_pos,
            {
                "toy": s.objects["toy"],
                "cart": ObjectState(s.objects["cart"].pos, tipped, np.zeros(3), np.zeros(3), s.objects["cart"].box),
            },
            regions=s.regions,
            contacts=s.contacts,
        )
        for s in states
    ]
    tr = run("cart_stowing", bad)
    assert tr.result.failure["reason"] == "cart tipped over"


# ---- end conditions and aggregates -----------------------------------------------------------
def test_time_limit_and_arena_end_the_trial():
    still = [S(t, (0, 0), {"pillow": obj([0.33, 0, 0.8], PILLOW)}, regions=P_REG, faces=P_FACE) for t in (0.0, 40.0)]
    tr = run("pillow_placement", still)
    assert tr.result.ended == "time_limit" and tr.result.score == 0.0
    away = [
        S(t, (x, 0), {"pillow": obj([x + 0.33, 0, 0.8], PILLOW)}, regions=P_REG, faces=P_FACE)
        for t, x in ((0.0, 0.0), (1.0, -3.6))
    ]
    assert run("pillow_placement", away).result.ended == "left_arena"


def test_aggregates():
    a = run(
        "pillow_placement", pillow_carry_states() + pillow_rest_states(3.1, [2.3, 0.05, 0.49], [("pillow", "target")])
    )
    b = run(
        "pillow_placement", pillow_carry_states() + pillow_rest_states(3.1, [2.3, 0.7, 0.49], [("pillow", "target")])
    )
    res = [a.result, b.result]
    assert average_score(res) == pytest.approx(0.75) and success_rate(res) == 0.5
    assert stage_rates(res) == [1.0, 0.5]
    assert a.result.as_dict()["stages"] == {"carry": True, "place": True}


def test_held_object_grazing_a_wall_is_still_held_but_resting_on_a_support_is_not():
    from egohumanoid.tasks import predicates
    from egohumanoid.tasks.config import default_config

    th = default_config().thresholds
    base = np.array([1.0, 0.0, 0.78])
    palms = [base + [0.28, 0.18, 0.02], base + [0.28, -0.18, 0.02]]
    can = {"trash": obj(palms[1] + [0.03, 0, 0], CAN)}
    for contacts, want in (
        ([], True),
        ([("trash", "rim")], True),
        ([("trash", "inside")], False),
        ([("trash", "floor")], False),
    ):
        s = S(0.0, base[:2], can, closure=(0, 1), palms=palms, contacts=contacts)
        assert predicates.held(s, "trash", th) is want, contacts
    # an open hand at the same place does not hold it
    assert not predicates.held(S(0.0, base[:2], can, closure=(0, 0.1), palms=palms), "trash", th)

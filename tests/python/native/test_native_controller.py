"""The Python face of the in-process lock-step controller (native/controller.py over ego_controller.h):
commands on a state, the input checks' refusals as False, the status, close and the context manager.
The C++ semantics are tested by ctest (tests/cpp/test_capi_controller.cpp), the whole episode against
the LCM path by tests/integration/test_inproc_equivalence.py."""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid import spec

T0 = 1_000_000


def _state(**kw) -> dict:
    s = {
        "q": np.zeros(29),
        "dq": np.zeros(29),
        "tau": np.zeros(29),
        "hand_q": np.zeros(14),
        "hand_dq": np.zeros(14),
        "base_pos": np.array([0.0, 0.0, 0.75]),
        "base_quat": np.array([1.0, 0.0, 0.0, 0.0]),
        "base_lin_vel": np.zeros(3),
        "base_ang_vel": np.zeros(3),
    }
    s.update(kw)
    return s


@pytest.fixture
def ctl():
    from egohumanoid.native.controller import LockstepController

    with LockstepController() as c:
        yield c


def test_commands_follow_a_chunk(ctl):
    assert ctl.period_us == 2000
    assert ctl.step(T0) is None  # no state yet
    for k in range(1, 40):  # within the chunk timeout (90 ms): it stays RUNNING
        t = T0 + k * ctl.period_us
        assert ctl.push_state(t, _state())
        if k == 1:
            chunk = np.zeros((spec.CHUNK_LENGTH, spec.ACTION_DIM), np.float32)
            chunk[:, spec.LOCOMOTION.start] = 1.0
            assert ctl.push_chunk(0, t, t, chunk)
        joint, loco = ctl.step(t)
        assert joint["timestamp_us"] == loco["timestamp_us"] == t
        assert joint["q"].shape == (29,) and joint["hand_kp"].shape == (14,)
    st = ctl.status(t)
    assert st["mode_name"] == "RUNNING" and st["chunks_accepted"] == 1 and st["cycles"] == 40
    assert loco["vx"] > 0


def test_refusals_are_false_and_counted(ctl):
    assert not ctl.push_state(T0, _state(base_quat=np.array([0.5, 0.0, 0.0, 0.0])))
    assert not ctl.push_chunk(0, T0, T0, np.zeros((50, 17), np.float32))
    st = ctl.status(T0)
    assert st["messages_rejected"] == 1 and st["reject_shape"] == 1
    assert "shape" in st["last_error"]
    with pytest.raises(ValueError, match="base_pos"):
        ctl.push_state(T0, _state(base_pos=np.zeros(2)))


def test_closed_handle_refuses_use():
    from egohumanoid.native.controller import LockstepController

    c = LockstepController()
    c.close()
    c.close()
    with pytest.raises(RuntimeError, match="closed"):
        c.step(T0)

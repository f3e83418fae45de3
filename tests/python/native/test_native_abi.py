"""The C ABI's conventions, checked across the boundary (cpp/capi/*.h against native/_lib.py):

- status codes: the Python mirror equals the header's enum (parsed here) and the library's own names;
  normal outcomes other than plain success (unreachable IK, rejected chunk) are positive codes, errors
  negative (the raw C return values are checked, not only the wrappers' view of them);
- each handle kind has its own pointer type: a wrong handle raises TypeError before reaching C;
- every symbol is declared in one place (native/_lib.py's Symbols tables).
"""

from __future__ import annotations

import ctypes
import re
from pathlib import Path

import numpy as np
import pytest

from egohumanoid.native import _lib

CAPI = Path(__file__).resolve().parents[3] / "cpp" / "capi"


def _header_enum(text: str, name: str) -> dict[str, int]:
    body = re.search(r"enum\s+" + name + r"\s*\{(.*?)\};", text, re.S)
    assert body, f"enum {name} not found"
    return {m[0]: int(m[1]) for m in re.findall(r"^\s*(EGO_\w+)\s*=\s*(-?\d+)", body[1], re.M)}


def _header_defines(text: str, prefix: str) -> dict[str, int]:
    return {m[0]: int(m[1]) for m in re.findall(r"#define\s+(" + prefix + r"\w*)\s+(-?\d+)\b", text)}


@pytest.fixture(scope="module")
def native():
    try:
        from egohumanoid.native import actions, kinematics

        _lib.lib()
    except (_lib.NativeLibraryMissing, OSError) as e:
        pytest.skip(f"C++ library not available (build it with `make build`): {e}")
    return actions, kinematics


def test_status_codes_match_header():
    header = (CAPI / "egohumanoid_c.h").read_text()
    assert _header_enum(header, "ego_status") == {s.name: int(s) for s in _lib.Status}
    assert _header_defines(header, "EGO_ABI_VERSION") == {"EGO_ABI_VERSION": _lib.ABI_VERSION}


def test_status_codes_match_library(native):
    so = _lib.lib()
    for s in _lib.Status:
        assert so.ego_status_name(int(s)).decode() == s.name
    assert so.ego_status_name(12345) is None


def test_normal_outcomes_positive_errors_negative():
    assert _lib.EGO_OK == 0
    assert _lib.EGO_UNREACHABLE > 0 and _lib.EGO_REJECTED > 0
    assert all(int(s) < 0 for s in _lib.Status if s.name.startswith("EGO_ERR_"))
    assert _lib.check(_lib.EGO_REJECTED, "x") == _lib.EGO_REJECTED
    with pytest.raises(_lib.NativeError, match="EGO_ERR_ARG"):
        _lib.check(_lib.EGO_ERR_ARG, "x")


def test_reject_reasons_match_header(native):
    actions, _ = native
    header = (CAPI / "ego_actions.h").read_text()
    defines = _header_defines(header, "EGO_REJECT_")
    assert _header_defines(header, "EGO_NUM_REJECT_REASONS") == {"EGO_NUM_REJECT_REASONS": actions.NUM_REJECT_REASONS}
    assert sorted(defines.values()) == list(range(actions.NUM_REJECT_REASONS))
    for name, code in defines.items():
        assert actions.reject_reason_name(code) == name.removeprefix("EGO_REJECT_").lower()
    assert actions.reject_reason_name(actions.NUM_REJECT_REASONS) == "unknown"
    assert defines["EGO_REJECT_NONE"] == actions.REJECT_NONE


def test_kinematics_constants_match_header(native):
    _, kinematics = native
    header = (CAPI / "ego_kinematics.h").read_text()
    assert _header_defines(header, "EGO_SIDE_") == {
        "EGO_SIDE_LEFT": kinematics._SIDES["left"],
        "EGO_SIDE_RIGHT": kinematics._SIDES["right"],
    }
    assert _header_defines(header, "EGO_JOINTS_") == {
        "EGO_JOINTS_BODY": kinematics._GROUPS["body"][0],
        "EGO_JOINTS_HAND": kinematics._GROUPS["hand"][0],
    }


def test_rejected_chunk_is_a_positive_status(native):
    actions, _ = native
    with actions.Blender() as b:
        bad = np.zeros((3, 18), np.float32)  # wrong shape: rejected, not an error
        reason = ctypes.c_int()
        st = actions._C.ego_blender_submit(
            b._handle(),
            1,
            0,
            b.config.step_period_s,
            3,
            18,
            bad.ctypes.data_as(ctypes.POINTER(ctypes.c_float)),
            0,
            ctypes.byref(reason),
            None,
            None,
        )
        assert st == _lib.EGO_REJECTED > 0
        assert actions.reject_reason_name(reason.value) == "shape"
        assert "rejected: shape" in _lib.last_error()
        res = b.submit(bad, seq=2, t_obs_us=0, t_now_us=0)
        assert not res.accepted and res.reason == "shape"


def test_unreachable_ik_is_a_positive_status(native):
    _, kinematics = native
    if not kinematics.DEFAULT_URDF.exists():
        pytest.skip(f"{kinematics.DEFAULT_URDF} missing: generate it (egohumanoid model generate)")
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.3, 0.5]
    q = np.zeros(7)
    D = ctypes.POINTER(ctypes.c_double)
    with kinematics.RobotModel() as robot:
        st = kinematics._C.ego_robot_model_arm_ik(
            robot._handle(), 0, far.ctypes.data_as(D), None, None, q.ctypes.data_as(D), None
        )
        assert st == _lib.EGO_UNREACHABLE > 0
        res = robot.arm_ik("left", far)
        assert not res.ok and res.status == _lib.EGO_UNREACHABLE


def test_wrong_handle_kind_is_a_type_error(native):
    actions, kinematics = native
    left = np.eye(4)
    D = ctypes.POINTER(ctypes.c_double)
    with actions.Blender() as b, actions.Integrator() as integ:
        integ.reset(left, left, 0.7)  # the right kind works
        with pytest.raises(TypeError, match="ego_integrator_reset"):
            actions._C.ego_integrator_reset(b._handle(), left.ctypes.data_as(D), left.ctypes.data_as(D), 0.7)
        with pytest.raises(TypeError, match="ego_blender_reset"):
            actions._C.ego_blender_reset(integ._handle())
        with pytest.raises(TypeError):
            kinematics._C.ego_robot_model_fk(b._handle(), None, 29, None, None, None)
        with pytest.raises(TypeError):  # an untyped pointer is refused too
            actions._C.ego_blender_reset(ctypes.c_void_p(ctypes.cast(b._handle(), ctypes.c_void_p).value))
        assert b.counters()["received"] == 0  # nothing reached C


def test_declarations_only_in_lib():
    native_dir = Path(_lib.__file__).parent
    for p in native_dir.glob("*.py"):
        if p.name == "_lib.py":
            continue
        text = p.read_text()
        assert ".argtypes" not in text and ".restype" not in text and "c_void_p" not in text, p.name
    assert "blend.py" not in Path(_lib.__file__).read_text()


def test_load_refuses_a_library_whose_status_names_differ(tmp_path):
    names = {int(s): s.name.encode() for s in _lib.Status}
    _lib._check_status_names(names.get, tmp_path / "lib.so")  # agreeing names pass
    names[int(_lib.Status.EGO_REJECTED)] = b"EGO_ERR_REJECTED"
    with pytest.raises(_lib.NativeLibraryMissing, match="status 2 is b'EGO_ERR_REJECTED' in C, EGO_REJECTED"):
        _lib._check_status_names(names.get, tmp_path / "lib.so")
    del names[int(_lib.Status.EGO_REJECTED)]
    with pytest.raises(_lib.NativeLibraryMissing, match="status 2 is None"):
        _lib._check_status_names(names.get, tmp_path / "lib.so")

"""The action-space spec agrees across its three homes: config/action_space.yaml (the source of
truth), egohumanoid.spec (Python) and the C++ header generated from it,
cpp/include/egohumanoid/generated/action_spec.hpp (through the C ABI)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from egohumanoid import spec
from egohumanoid.native import _lib
from egohumanoid.paths import config_path


@pytest.fixture(scope="module")
def layout():
    try:
        return _lib.action_layout()
    except (_lib.NativeLibraryMissing, OSError, AttributeError) as e:
        pytest.skip(f"C++ library not available (build it with `make build`): {e}")


def test_cpp_layout_matches_python_spec(layout):
    assert layout["dim"] == spec.ACTION_DIM
    assert layout["chunk_length"] == spec.CHUNK_LENGTH
    assert layout["left_wrist"] == spec.LEFT_WRIST.start
    assert layout["right_wrist"] == spec.RIGHT_WRIST.start
    assert layout["locomotion"] == spec.LOCOMOTION.start
    assert layout["gripper"] == spec.GRIPPER.start
    assert layout["delta_height"] == spec.DELTA_HEIGHT
    assert (layout["body_joints"], layout["hand_joints"]) == (29, 14)


def test_python_spec_matches_yaml():
    with open(config_path("action_space.yaml")) as f:
        y = yaml.safe_load(f)
    fields = y["fields"]
    assert y["dim"] == spec.ACTION_DIM and y["chunk_length"] == spec.CHUNK_LENGTH
    assert pytest.approx(1.0 / y["rate_hz"]) == spec.STEP_PERIOD_S
    for name, sl in (
        ("left_wrist_delta", spec.LEFT_WRIST),
        ("right_wrist_delta", spec.RIGHT_WRIST),
        ("locomotion", spec.LOCOMOTION),
        ("gripper", spec.GRIPPER),
    ):
        assert (fields[name]["start"], fields[name]["stop"]) == (sl.start, sl.stop), name
    assert fields["delta_height"]["start"] == spec.DELTA_HEIGHT
    # the fields tile [0, dim) without gaps or overlaps
    spans = sorted((f["start"], f["stop"]) for f in fields.values())
    assert spans[0][0] == 0 and spans[-1][1] == spec.ACTION_DIM
    assert all(a[1] == b[0] for a, b in zip(spans, spans[1:]))
    assert len(spec.ACTION_NAMES) == spec.ACTION_DIM


def test_discrete_dims_agree_with_cpp_blender(layout):
    """The blender treats exactly spec.DISCRETE_DIMS as switched: a blend of two chunks that differ
    everywhere averages every other dimension."""
    try:
        from egohumanoid.native import actions
    except _lib.NativeLibraryMissing as e:
        pytest.skip(str(e))
    old = np.zeros((spec.CHUNK_LENGTH, spec.ACTION_DIM), dtype=np.float32)
    new = np.zeros_like(old)
    cont = [d for d in range(spec.ACTION_DIM) if d not in spec.DISCRETE_DIMS]
    old[:, cont] = 0.001
    new[:, cont] = 0.003
    new[:, spec.LOCOMOTION] = 1
    new[:, spec.GRIPPER] = 1
    with actions.Blender(actions.BlenderConfig.default()) as b:
        assert b.submit(old, seq=1, t_obs_us=0, t_now_us=0).accepted
        r = b.submit(new, seq=2, t_obs_us=0, t_now_us=0)
        assert r.m == 10
        _, plan = b.plan()
    mid = plan[4]  # w_new = 4/9: continuous averaged, discrete still old
    np.testing.assert_allclose(mid[cont], 0.001 + 4 / 9 * 0.002, rtol=1e-6)
    assert np.all(mid[list(spec.DISCRETE_DIMS)] == 0)
    assert np.all(plan[5][list(spec.DISCRETE_DIMS)] == 1)


def test_cpp_header_is_generated_from_the_yaml(tmp_path):
    """The C++ constants come from the YAML (through egohumanoid.spec): the committed header is the
    generator's output, and an edited header is drift that `egohumanoid model generate --check` reports."""
    from egohumanoid.model import generate
    from egohumanoid.model.cpp_action_spec import cpp_action_spec

    text = cpp_action_spec()
    assert generate.DEFAULT_ACTION_SPEC_HEADER.read_text() == text
    for line in (
        f"kActionDim = {spec.ACTION_DIM};",
        f"kChunkLength = {spec.CHUNK_LENGTH};",
        f"kRateHz = {spec.RATE_HZ!r};",
        f"kLeftWrist = {spec.LEFT_WRIST.start};",
        f"kGripper = {spec.GRIPPER.start};",
        f"kDeltaHeight = {spec.DELTA_HEIGHT};",
    ):
        assert line in text, line
    generate.write(tmp_path / "g1", cpp_dir=tmp_path)
    assert generate.check(tmp_path / "g1", cpp_dir=tmp_path) == []
    header = tmp_path / "action_spec.hpp"
    header.write_text(text.replace(f"kChunkLength = {spec.CHUNK_LENGTH};", "kChunkLength = 49;"))
    assert any("action_spec.hpp differs" in p for p in generate.check(tmp_path / "g1", cpp_dir=tmp_path))

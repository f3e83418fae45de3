"""config/controller.yaml read from Python (egohumanoid.native.controller_config): strict like the
controller's own loader, with the controller's keys and defaults, and the same values for its three
readers (the blender config, the policy check before a run, the teleop operator model) as before."""

from __future__ import annotations

import dataclasses
import re

import pytest
import yaml

from egohumanoid.config import ConfigError
from egohumanoid.native.controller_config import (
    DEFAULT_PATH,
    ControllerConfig,
    load_controller_config,
    parse_controller_config,
)
from egohumanoid.paths import REPO_ROOT

CPP_LOADER = REPO_ROOT / "cpp" / "src" / "loop" / "controller_config.cpp"
CPP_HEADER = REPO_ROOT / "cpp" / "src" / "loop" / "controller_config.hpp"


def _raw():
    return yaml.safe_load(DEFAULT_PATH.read_text())


def test_the_committed_file_loads_with_every_value():
    cfg = load_controller_config()
    raw = _raw()
    for section, keys in raw.items():
        for key, value in keys.items():
            got = getattr(getattr(cfg, section), key)
            assert got == (tuple(value) if isinstance(value, list) else value), f"{section}.{key}"


@pytest.mark.parametrize(
    "text, message",
    [
        ("chunk: {max_overlapp: 3}", "controller.yaml:chunk: unknown key 'max_overlapp' (did you mean 'max_overlap'?)"),
        ("chunks: {}", "controller.yaml: unknown key 'chunks' (did you mean 'chunk'?)"),
        ("loop: {rate_hz: fast}", "controller.yaml:loop.rate_hz: expected float, got 'fast' (str)"),
        ("ik: {max_iterations: 1.5}", "controller.yaml:ik.max_iterations: expected int, got 1.5 (float)"),
        ("timeouts: {auto_start: 1}", "controller.yaml:timeouts.auto_start: expected bool, got 1 (int)"),
        ("workspace: {left_min_m: [0, 0]}", "controller.yaml:workspace.left_min_m: expected 3 values"),
        ("chunk: 5", "controller.yaml:chunk: expected a mapping"),
        (
            "chunk: {num_steps: 50}",
            "chunk.num_steps is no longer a controller setting: the chunk length is "
            "chunk_length in config/action_space.yaml",
        ),
        ("[1, 2]", "controller.yaml: the top level must be a mapping of sections"),
    ],
)
def test_bad_keys_and_values_are_rejected_with_what_to_fix(tmp_path, text, message):
    p = tmp_path / "controller.yaml"
    p.write_text(text + "\n")
    with pytest.raises(ConfigError) as e:
        load_controller_config(p)
    assert message in str(e.value)


def test_missing_file_and_bad_yaml_say_so(tmp_path):
    with pytest.raises(ConfigError, match="cannot read the controller config"):
        load_controller_config(tmp_path / "nope.yaml")
    (tmp_path / "bad.yaml").write_text("chunk: {max_overlap: [\n")
    with pytest.raises(ConfigError, match="YAML syntax error"):
        load_controller_config(tmp_path / "bad.yaml")


def test_empty_file_and_empty_sections_keep_the_defaults():
    assert parse_controller_config(None) == ControllerConfig()
    assert parse_controller_config({"chunk": None, "loop": {"rate_hz": 250}}) == dataclasses.replace(
        ControllerConfig(), loop=dataclasses.replace(ControllerConfig().loop, rate_hz=250.0)
    )


def _cpp_schema() -> dict[tuple[str, str], str]:
    """(section, key) -> ControllerConfig member, from the C++ loader's schema table."""
    text = CPP_LOADER.read_text()
    out, section = {}, None
    for line in text[text.index("schema()") :].splitlines():
        m = re.match(r'\s*\{"(\w+)",\s*$', line) or re.match(r'\s*\{"(\w+)",\s*\{\{"', line)
        if m and "scalar(" not in line.split(m.group(1), 1)[0]:
            section = m.group(1)
        for key, member in re.findall(r'\{"(\w+)",\s*(?:scalar|vec3)\(&C::(\w+)\)\}', line):
            out[(section, key)] = member
        if line.startswith("}"):
            break
    return out


def _cpp_defaults() -> dict[str, object]:
    """ControllerConfig member -> default, from the C++ header."""
    text = CPP_HEADER.read_text()
    start = text.index("struct ControllerConfig {")
    body = text[start : text.index("\n};", start)]
    out: dict[str, object] = {}
    for m in re.finditer(r"std::array<double, 3> (\w+)\{([^}]*)\};", body):
        out[m.group(1)] = tuple(float(v) for v in m.group(2).split(","))
    for m in re.finditer(r"^\s*(double|int|bool|std::string) ([^;(]+);", body, re.M):
        kind, decls = m.groups()
        for decl in decls.split(","):
            name, value = (s.strip() for s in decl.split("="))
            out[name] = {
                "double": float,
                "int": int,
                "bool": lambda v: v == "true",
                "std::string": lambda v: v.strip('"'),
            }[kind](value)
    return out


def test_keys_and_defaults_are_the_controllers():
    """The Python dataclasses have exactly the C++ loader's keys, with the C++ struct's defaults."""
    schema, defaults = _cpp_schema(), _cpp_defaults()
    assert len(schema) > 50, "the C++ schema table was not found"
    cfg = ControllerConfig()
    python_keys = {(s.name, k.name) for s in dataclasses.fields(cfg) for k in dataclasses.fields(getattr(cfg, s.name))}
    assert python_keys == set(schema)
    for (section, key), member in schema.items():
        assert getattr(getattr(cfg, section), key) == defaults[member], f"{section}.{key} (C++ {member})"


# ---- the three readers get the values they read before the shared loader ----------------------------------
def test_blender_config_from_the_controller_yaml_is_unchanged():
    from egohumanoid.native import _lib

    try:
        from egohumanoid.native.actions import BlenderConfig

        before = BlenderConfig.default()
    except (_lib.NativeLibraryMissing, OSError) as e:
        pytest.skip(f"C++ library not available (make build): {e}")
    chunk = _raw()["chunk"]
    before = dataclasses.replace(
        before,
        max_overlap=int(chunk["max_overlap"]),
        max_wrist_translation_m=float(chunk["max_wrist_translation_m"]),
        max_wrist_rotation_rad=float(chunk["max_wrist_rotation_rad"]),
        max_delta_height_m=float(chunk["max_delta_height_m"]),
        max_obs_age_us=int(float(chunk["max_age_ms"]) * 1000.0),
        future_tolerance_us=int(float(chunk["max_future_ms"]) * 1000.0),
    )
    assert BlenderConfig.from_controller_yaml(DEFAULT_PATH) == before


def test_run_and_teleop_read_the_same_chunk_bounds():
    from egohumanoid.demos.teleop_script import chunk_bounds

    chunk = _raw()["chunk"]
    before = (
        float(chunk["max_wrist_translation_m"]),
        float(chunk["max_wrist_rotation_rad"]),
        float(chunk["max_delta_height_m"]),
    )
    assert chunk_bounds() == before
    c = load_controller_config(DEFAULT_PATH).chunk
    assert (c.max_wrist_translation_m, c.max_wrist_rotation_rad, c.max_delta_height_m) == before


def test_run_checks_replay_files_against_the_bounds(tmp_path):
    """`egohumanoid run --policy replay:FILE` refuses a file beyond the controller's bounds and now also
    a controller config with a typo (it was read leniently before)."""
    import numpy as np

    from egohumanoid import spec
    from egohumanoid.deploy.run_cli import check_policy

    actions = np.zeros((60, spec.ACTION_DIM), np.float32)
    actions[10, spec.LEFT_WRIST.start] = 0.06  # beyond max_wrist_translation_m = 0.05
    path = tmp_path / "a.npy"
    np.save(path, actions)
    with pytest.raises(ValueError, match="a.npy"):
        check_policy(f"replay:{path}", DEFAULT_PATH)
    actions[10, spec.LEFT_WRIST.start] = 0.04
    np.save(path, actions)
    check_policy(f"replay:{path}", DEFAULT_PATH)
    typo = tmp_path / "controller.yaml"
    typo.write_text("chunk: {max_wrist_translation: 0.1}\n")
    with pytest.raises(ConfigError, match="did you mean 'max_wrist_translation_m'"):
        check_policy(f"replay:{path}", typo)


def test_chunks_further_apart_than_the_timeout_are_refused_and_a_matching_config_written(tmp_path):
    """Chunks every N camera frames arrive N x 50 ms apart: a chunk timeout below that (+ margin) would
    HOLD the robot between them. The check says what to set; config_for_chunk_every writes the copy."""
    from egohumanoid.native.controller_config import (
        DEFAULT_PATH,
        check_chunk_timeout,
        chunk_timeout_needed_ms,
        config_for_chunk_every,
        load_controller_config,
    )

    base = load_controller_config()
    assert base.timeouts.chunk_timeout_ms == chunk_timeout_needed_ms(1) == 90.0
    check_chunk_timeout(base, 1)
    with pytest.raises(ValueError, match=r"chunks every 5 camera frames \(250 ms apart\).*at least 290 ms"):
        check_chunk_timeout(base, 5)
    assert config_for_chunk_every(1, tmp_path) == DEFAULT_PATH and not list(tmp_path.iterdir())
    p = config_for_chunk_every(5, tmp_path)
    assert p == tmp_path / "controller.yaml"
    c = load_controller_config(p)
    assert c.timeouts.chunk_timeout_ms == 290.0
    check_chunk_timeout(c, 5)
    assert dataclasses.replace(c, timeouts=base.timeouts) == base, "only the chunk timeout differs"


def test_an_in_process_run_refuses_chunks_further_apart_than_a_given_configs_timeout(tmp_path):
    from egohumanoid.deploy.inproc import run_inproc
    from egohumanoid.native.controller_config import DEFAULT_PATH

    mine = tmp_path / "mine.yaml"
    mine.write_text(DEFAULT_PATH.read_text())
    with pytest.raises(ValueError, match="would HOLD between chunks"):
        run_inproc(tmp_path / "r", "empty", "scripted:demo", 1.0, chunk_every_n_frames=3, controller_config=mine)
    assert not (tmp_path / "r" / "sim_summary.json").exists()


def test_integrator_config_from_the_controller_yaml_is_the_files(tmp_path):
    """The integrator the controller builds: the file's workspace box, height range and bin velocities
    (not the C++ struct's defaults, which differ: heights 0.55-0.8 m); read from the file given."""
    from egohumanoid.native.actions import IntegratorConfig

    raw = _raw()
    c = IntegratorConfig.from_controller_yaml(DEFAULT_PATH)
    assert c.left_workspace_min_m == tuple(raw["workspace"]["left_min_m"])
    assert c.right_workspace_max_m == tuple(raw["workspace"]["right_max_m"])
    assert (c.height_min_m, c.height_max_m) == (
        raw["locomotion"]["min_base_height_m"],
        raw["locomotion"]["max_base_height_m"],
    )
    assert c.height_min_m != IntegratorConfig.default().height_min_m, "the C++ default differs: the file wins"
    raw["locomotion"]["min_base_height_m"] = 0.5
    raw["locomotion"]["vy_m_s"] = 0.15
    p = tmp_path / "controller.yaml"
    p.write_text(yaml.safe_dump(raw))
    c2 = IntegratorConfig.from_controller_yaml(p)
    assert (c2.height_min_m, c2.vy_m_s) == (0.5, 0.15) and c2.left_open_rad == c.left_open_rad

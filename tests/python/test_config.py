"""config.load_dataclass / load_yaml: values are checked against the dataclass annotations, and a bad
one gets a ConfigError naming the file, the key, the expected type and the value."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from egohumanoid.config import ConfigError, load_dataclass, load_yaml, override


@dataclass(frozen=True)
class Inner:
    rate_hz: float = 20.0  # [Hz]
    count: int = 3
    enabled: bool = True
    name: str = "x"


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=Inner)
    range_m: tuple[float, float] = (0.2, 1.2)
    sizes: tuple[int, ...] = (1, 2)
    names: list[str] = field(default_factory=list)
    limit: float | None = None
    path: Path | None = None
    gains: dict[str, float] = field(default_factory=dict)


def _yaml(tmp_path, text: str) -> Path:
    p = tmp_path / "thing.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, key, expected, value",
    [
        ("inner: {rate_hz: fast}", "inner.rate_hz", "float", "'fast'"),
        ("inner: {rate_hz: true}", "inner.rate_hz", "float", "True"),
        ("inner: {count: 2.5}", "inner.count", "int", "2.5"),
        ("inner: {count: '3'}", "inner.count", "int", "'3'"),
        ("inner: {enabled: 1}", "inner.enabled", "bool", "1"),
        ("inner: {name: 5}", "inner.name", "str", "5"),
        ("range_m: 0.5", "range_m", "tuple[float, float]", "0.5"),
        ("range_m: [0.2, low]", "range_m[1]", "float", "'low'"),
        ("sizes: [1, 2.5]", "sizes[1]", "int", "2.5"),
        ("names: [a, 3]", "names[1]", "str", "3"),
        ("limit: high", "limit", "float | None", "'high'"),
        ("gains: {kp: x}", "gains.kp", "float", "'x'"),
        ("gains: [1, 2]", "gains", "dict[str, float]", "[1, 2]"),
    ],
)
def test_a_wrong_type_names_file_key_type_and_value(tmp_path, text, key, expected, value):
    p = _yaml(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_yaml(Outer, p)
    msg = str(e.value)
    assert f"thing.yaml:{key}" in msg and f"expected {expected}" in msg and value in msg, msg


def test_a_list_valued_section_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match=r"thing.yaml:inner: expected a mapping .*\[1, 2\]"):
        load_yaml(Outer, _yaml(tmp_path, "inner: [1, 2]"))
    with pytest.raises(ConfigError, match="thing.yaml:inner: expected a mapping"):
        load_yaml(Inner, _yaml(tmp_path, "inner: [1, 2]"), "inner")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_dataclass(Inner, [1, 2], "x.yaml")


def test_a_wrong_tuple_length_is_named(tmp_path):
    with pytest.raises(ConfigError, match=r"thing.yaml:range_m: expected 2 values .*\[0.1, 0.2, 0.3\]"):
        load_yaml(Outer, _yaml(tmp_path, "range_m: [0.1, 0.2, 0.3]"))


def test_good_values_are_converted(tmp_path):
    cfg = load_yaml(
        Outer,
        _yaml(
            tmp_path,
            "inner: {rate_hz: 10, count: 4, enabled: false}\nrange_m: [0, 1]\n"
            "sizes: [3]\nnames: [a]\nlimit: null\npath: /tmp/x\ngains: {kp: 2}\n",
        ),
    )
    assert cfg.inner == Inner(rate_hz=10.0, count=4, enabled=False)
    assert isinstance(cfg.inner.rate_hz, float) and cfg.range_m == (0.0, 1.0) and isinstance(cfg.range_m[0], float)
    assert cfg.sizes == (3,) and cfg.names == ["a"] and cfg.limit is None and cfg.path == Path("/tmp/x")
    assert cfg.gains == {"kp": 2.0}
    assert load_dataclass(Outer, {"limit": 3}).limit == 3.0


def test_unknown_keys_still_suggest(tmp_path):
    with pytest.raises(ConfigError, match="did you mean 'rate_hz'"):
        load_yaml(Outer, _yaml(tmp_path, "inner: {rate_h: 1}"))


def test_overrides_are_checked_too():
    cfg = Outer()
    assert override(cfg, "inner.rate_hz=5").inner.rate_hz == 5.0
    with pytest.raises(ConfigError, match=r"rate_hz: expected float, got 'fast'"):
        override(cfg, "inner.rate_hz=fast")


def test_the_project_configs_load():
    """Every config file of the project fits its dataclasses (the checks are not too strict)."""
    from egohumanoid.align.config import load_align_config
    from egohumanoid.align.view.config import load_view_config
    from egohumanoid.deploy.policy_client import load_client_config
    from egohumanoid.sim.config import load_sim_config

    load_align_config(), load_view_config(), load_client_config(), load_sim_config()

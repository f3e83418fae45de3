"""A checkpoint's own deployment settings: ``deploy.json`` beside its weights.

How often a policy re-plans is part of the policy, as LeRobot's ``n_action_steps`` is: the committed
robot-only models were chosen at a chunk query interval validated on their own starts (docs/results/
robot_only/README.md, "how often to infer"), and run far worse at the client's default of every
frame. So a checkpoint folder may carry::

    {"chunk_every_n_frames": 30, "chosen": {"seed": 230504, "trials": 20, ...}}

``chunk_every_n_frames`` is what ``egohumanoid eval`` and ``egohumanoid run`` use for that policy when
no ``--chunk-every`` / ``--every`` is given; ``chosen`` is free-form provenance (how it was chosen).
Precedence, everywhere: the command line, then the checkpoint's file, then config/policy.yaml's
``client.chunk_every_n_frames``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from egohumanoid.config import ConfigError

DEPLOY_FILE = "deploy.json"
KEYS = ("chunk_every_n_frames", "chosen")


@dataclass(frozen=True)
class DeploySettings:
    chunk_every_n_frames: int
    path: Path  # the file it was read from
    chosen: dict = field(default_factory=dict)


def _vla_path(spec: str) -> Path | None:
    return Path(spec[len("vla:") :]).expanduser() if spec.startswith("vla:") else None


def deploy_file(spec: str) -> Path | None:
    """The ``deploy.json`` of a ``vla:`` spec's checkpoint (in its folder, or its run's), or None."""
    path = _vla_path(spec)
    if path is None:
        return None
    from egohumanoid.learn.checkpoint import latest

    ck = latest(path)
    if ck is None:
        return None
    for f in (ck / DEPLOY_FILE, ck.parent / DEPLOY_FILE, ck.parent.parent / DEPLOY_FILE):
        if f.is_file():
            return f
    return None


def read_deploy_settings(spec: str) -> DeploySettings | None:
    """The spec's checkpoint's settings; None when it has none. ConfigError, naming the file and what to
    fix, when the file is not valid."""
    f = deploy_file(spec)
    if f is None:
        return None
    try:
        raw = json.loads(f.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"{f}: not readable JSON ({e})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{f}: expected an object with chunk_every_n_frames")
    unknown = sorted(set(raw) - set(KEYS))
    if unknown:
        raise ConfigError(f"{f}: unknown key(s) {', '.join(unknown)} (known: {', '.join(KEYS)})")
    n = raw.get("chunk_every_n_frames")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"{f}: chunk_every_n_frames must be an integer >= 1 (camera frames per inference), got {n!r}")
    chosen = raw.get("chosen", {})
    if not isinstance(chosen, dict):
        raise ConfigError(f"{f}: chosen must be an object (how the setting was chosen)")
    return DeploySettings(n, f, chosen)


def chunk_every_for(spec: str, override: int | None = None) -> tuple[int, str]:
    """(frames per inference, where it came from) for one policy: ``override`` (the command line), the
    checkpoint's ``deploy.json``, or config/policy.yaml."""
    if override is not None:
        if override < 1:
            raise ValueError(f"chunk every {override} frames: must be >= 1")
        return int(override), "command line"
    d = read_deploy_settings(spec)
    if d is not None:
        return d.chunk_every_n_frames, str(d.path)
    from egohumanoid.deploy.policy_client import load_client_config

    return load_client_config().chunk_every_n_frames, "config/policy.yaml"


def paired_controller_config(
    spec: str, every_override: int | None, controller_config: str | Path, out_dir: str | Path
) -> tuple[int, Path, str | None]:
    """(frames per inference, the controller config to run, a note to print or None) for a run of
    policy ``spec``: with the default config/controller.yaml and chunks rarer than its timeout allows,
    a copy in ``out_dir/config`` with the timeout raised (``egohumanoid eval`` does the same); a config
    the user gave is only checked (ValueError saying what to change). ConfigError: the config is bad."""
    from egohumanoid.native.controller_config import (
        DEFAULT_PATH,
        check_chunk_timeout,
        config_for_chunk_every,
        load_controller_config,
    )

    every, source = chunk_every_for(spec, every_override)
    cc = load_controller_config(controller_config)
    if Path(controller_config).resolve() == DEFAULT_PATH.resolve():
        new = config_for_chunk_every(every, Path(out_dir) / "config")
        if Path(new).resolve() != DEFAULT_PATH.resolve():
            note = (
                f"the policy infers on every {every} frames ({source}): the controller runs with {new} "
                "(its chunk timeout raised to match)"
            )
            return every, Path(new).resolve(), note
        return every, Path(controller_config), None
    check_chunk_timeout(cc, every, str(controller_config))
    return every, Path(controller_config), None

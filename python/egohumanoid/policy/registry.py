"""Policy specs on the command line: ``replay:PATH``, ``scripted:NAME``, ``vla:CHECKPOINT``,
``python:MODULE:ATTR`` or ``openpi:ws://HOST:PORT`` (a policy served over openpi's websocket protocol).

``make_policy(spec)`` builds one; a typo in the kind or the script name gets the closest known
name suggested. Learned policies will register here under their own kind.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable

from egohumanoid.policy.base import Policy
from egohumanoid.policy.replay import ReplayPolicy
from egohumanoid.policy.scripted import ScriptedPolicy
from egohumanoid.policy.vla import VlaPolicy


def _replay(arg: str) -> Policy:
    if not arg:
        raise ValueError("replay needs a file: replay:PATH (a (T, 18) .npy or .csv at 20 Hz)")
    return ReplayPolicy(arg)


def _scripted(arg: str) -> Policy:
    return ScriptedPolicy(arg)


def _vla(arg: str) -> Policy:
    if not arg:
        raise ValueError("vla needs a checkpoint: vla:PATH (a checkpoint folder or an `egohumanoid train` run folder)")
    return VlaPolicy(arg)


def _python(arg: str) -> Policy:
    """``python:MODULE:ATTR``: ATTR is a Policy class or factory (called without arguments) or a Policy
    instance, importable in the client's environment (a learned policy before it gets its own kind)."""
    mod_name, sep, attr = arg.partition(":")
    if not sep or not mod_name or not attr:
        raise ValueError(f"python policy '{arg}': use python:MODULE:ATTR (e.g. python:my_pkg.policies:MyPolicy)")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as e:
        raise ValueError(f"python policy: cannot import module '{mod_name}' ({e})") from None
    try:
        obj = getattr(mod, attr)
    except AttributeError:
        raise ValueError(f"python policy: module '{mod_name}' has no attribute '{attr}'") from None
    is_instance = hasattr(obj, "infer") and not isinstance(obj, type)
    pol = obj if is_instance else obj() if callable(obj) else obj
    if not (callable(getattr(pol, "infer", None)) and callable(getattr(pol, "reset", None))):
        raise ValueError(
            f"python policy {mod_name}:{attr} is not a policy: it needs infer(observation) -> (50, 18) and reset()"
        )
    if not isinstance(getattr(pol, "name", None), str):
        try:
            pol.name = f"python:{arg}"
        except AttributeError:
            raise ValueError(f"python policy {mod_name}:{attr} needs a str attribute 'name'") from None
    return pol


def _openpi(arg: str) -> Policy:
    """``openpi:ws://HOST:PORT[?key=value...]``: a remote policy (config/policy.yaml section ``openpi``; the
    query overrides it). Nothing connects here: the first ``infer`` does, and reconnects after failures."""
    from egohumanoid.policy.openpi.remote import OpenpiRemotePolicy, parse_spec

    url, cfg = parse_spec(arg)
    return OpenpiRemotePolicy(url, cfg)


KINDS: dict[str, tuple[Callable[[str], Policy], str]] = {
    "replay": (_replay, "replay:PATH  play an 18-D action file (.npy (T,18) or .csv) at 20 Hz"),
    "scripted": (_scripted, "scripted:NAME  one of reach, walk, turn, squat, grasp, demo"),
    "vla": (_vla, "vla:CHECKPOINT  the local VLA (a checkpoint or `egohumanoid train` run folder)"),
    "python": (_python, "python:MODULE:ATTR  your Policy class/factory/instance (infer(obs) -> (50, 18), reset())"),
    "openpi": (
        _openpi,
        "openpi:ws://HOST:PORT  a policy served over openpi's websocket protocol (pi0.5 by openpi, "
        "or `egohumanoid serve`)",
    ),
}


def make_policy(spec: str) -> Policy:
    kind, sep, arg = spec.partition(":")
    if kind not in KINDS:
        close = difflib.get_close_matches(kind, list(KINDS), n=1)
        hint = f" (did you mean '{close[0]}:...'?)" if close else ""
        raise ValueError(
            f"unknown policy kind '{kind}' in '{spec}'{hint}; use one of: " + "; ".join(h for _, h in KINDS.values())
        )
    if not sep:
        raise ValueError(f"policy spec '{spec}' needs an argument: " + KINDS[kind][1])
    return KINDS[kind][0](arg)

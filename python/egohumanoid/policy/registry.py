"""Policy specs on the command line: ``replay:PATH`` or ``scripted:NAME``.

``make_policy(spec)`` builds one; a typo in the kind or the script name gets the closest known
name suggested. Learned policies will register here under their own kind.
"""

from __future__ import annotations

import difflib
from typing import Callable

from egohumanoid.policy.base import Policy


def _replay(arg: str) -> Policy:
    from egohumanoid.policy.replay import ReplayPolicy
    if not arg:
        raise ValueError("replay needs a file: replay:PATH (a (T, 18) .npy or .csv at 20 Hz)")
    return ReplayPolicy(arg)


def _scripted(arg: str) -> Policy:
    from egohumanoid.policy.scripted import ScriptedPolicy
    return ScriptedPolicy(arg)


KINDS: dict[str, tuple[Callable[[str], Policy], str]] = {
    "replay": (_replay, "replay:PATH  play an 18-D action file (.npy (T,18) or .csv) at 20 Hz"),
    "scripted": (_scripted, "scripted:NAME  one of reach, walk, turn, squat, grasp, demo"),
}


def make_policy(spec: str) -> Policy:
    kind, sep, arg = spec.partition(":")
    if kind not in KINDS:
        close = difflib.get_close_matches(kind, list(KINDS), n=1)
        hint = f" (did you mean '{close[0]}:...'?)" if close else ""
        raise ValueError(f"unknown policy kind '{kind}' in '{spec}'{hint}; use one of: "
                         + "; ".join(h for _, h in KINDS.values()))
    if not sep:
        raise ValueError(f"policy spec '{spec}' needs an argument: " + KINDS[kind][1])
    return KINDS[kind][0](arg)

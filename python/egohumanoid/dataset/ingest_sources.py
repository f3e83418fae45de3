"""What ``egohumanoid dataset ingest`` finds in the folders it is given.

- ``--human DIR``: a ``record human`` folder (``take_NNNN.hdf5`` + ``take_NNNN.mp4`` + its
  ``.timestamps.txt``), or any folder of human episodes in the official HDF5 layout (``<stem>.mp4``
  beside each). A take the recorder did not finish (``*.partial``) or a video without its HDF5 is
  reported, never skipped silently.
- ``--robot DIR``: a ``teleop`` session (``session.json``, ``episodes/episode_NNNN.npz``, ``run/``), a
  folder of such sessions, or a folder of official-layout robot HDF5 files (``episode_<i>.hdf5``,
  formats/robot_hdf5.py).

Each episode is named as ``dataset build`` names its own, ``<style>-<seed>``: the recording's folder
name and the take's (episode's) number, so ``take_0003.hdf5`` of ``rec_kitchen/`` is
``rec_kitchen-3``. A folder that holds none of these is an :class:`IngestInputError` naming what it
expected (exit 2 before any work).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

HDF5_EXTS = (".hdf5", ".h5")
PARTIAL = ".partial"


class IngestInputError(ValueError):
    """A folder given to ``dataset ingest`` is missing, empty or of the wrong kind; the message says which."""


@dataclass(frozen=True)
class Found:
    kind: str  # human | robot
    source: str  # take (a human HDF5) | teleop (a session's episode .npz) | official_hdf5 (a robot HDF5)
    path: Path  # the episode's file
    style: str  # the recording's folder name (the episode tag scene_style)
    number: int  # the take's / episode's number in its recording (the episode tag trial_seed)

    @property
    def name(self) -> str:
        return f"{self.style}-{self.number}"


def _number(stem: str, fallback: int) -> int:
    m = re.search(r"(\d+)$", stem)
    return int(m.group(1)) if m else fallback


def is_teleop_session(p: Path) -> bool:
    return p.is_dir() and ((p / "session.json").is_file() or ((p / "episodes").is_dir() and (p / "run").is_dir()))


def _hdf5s(p: Path) -> list[Path]:
    return sorted(x for x in p.iterdir() if x.is_file() and x.suffix.lower() in HDF5_EXTS)


def _folder(p: Path, flag: str) -> Path:
    if not p.exists():
        raise IngestInputError(f"{flag} {p}: no such folder")
    if p.is_dir() and not any(p.iterdir()):
        raise IngestInputError(f"{flag} {p}: the folder is empty")
    return p


def _unfinished(p: Path, style: str) -> list[dict]:
    """Takes the recorder left unfinished, or a video whose take was never written: reported by name."""
    problems, seen = [], set()
    for x in sorted(p.glob(f"*{PARTIAL}")):
        stem = x.name.split(".")[0]
        if stem not in seen:
            seen.add(stem)
            problems.append(
                {
                    "episode": f"human/{style}-{_number(stem, -1)}",
                    "error": f"{stem}: an unfinished take "
                    f"({x.name}: the recorder stopped while writing it); not ingested",
                }
            )
    for v in sorted(p.glob("*.mp4")):
        if v.stem not in seen and not any(v.with_suffix(e).exists() for e in HDF5_EXTS):
            problems.append(
                {
                    "episode": f"human/{style}-{_number(v.stem, -1)}",
                    "error": f"{v.name} has no {v.stem}.hdf5 beside it (its take was not saved); not ingested",
                }
            )
    return problems


def find_human(path: str | Path) -> tuple[list[Found], list[dict]]:
    """The human episodes of a folder (or one HDF5 file) and the problems found beside them."""
    from egohumanoid.formats.robot_hdf5 import is_official_robot_hdf5

    p = _folder(Path(path), "--human")
    if p.is_file():
        if p.suffix.lower() not in HDF5_EXTS:
            raise IngestInputError(f"--human {p}: not an HDF5 take (take_NNNN.hdf5 of `egohumanoid record human`)")
        files, style, problems = [p], p.parent.resolve().name, []
    else:
        style = p.resolve().name
        files = _hdf5s(p)
        problems = _unfinished(p, style)
        if not files and not problems:
            if is_teleop_session(p):
                raise IngestInputError(f"--human {p}: a teleop session (robot episodes): pass it with --robot")
            raise IngestInputError(
                f"--human {p}: holds no takes (take_NNNN.hdf5 and .mp4, as `egohumanoid record "
                "human --out DIR` writes them, or human episodes in the official HDF5 layout)"
            )
    robots = [f for f in files if is_official_robot_hdf5(f)]
    if robots:
        raise IngestInputError(
            f"--human {p}: {robots[0].name} is a robot episode in the official layout: pass its folder with --robot"
        )
    return [Found("human", "take", f, style, _number(f.stem, i)) for i, f in enumerate(files)], problems


def find_robot(path: str | Path) -> tuple[list[Found], list[dict]]:
    """The robot episodes of a teleop session, a folder of sessions, or official-layout HDF5 files."""
    from egohumanoid.formats.robot_hdf5 import is_official_robot_hdf5

    p = _folder(Path(path), "--robot")
    if p.is_file():
        if not is_official_robot_hdf5(p):
            raise IngestInputError(
                f"--robot {p}: not a robot episode in the official HDF5 layout "
                "(observation_eef_state, teleop_navigate_command)"
            )
        return [Found("robot", "official_hdf5", p, p.parent.resolve().name, _number(p.stem, 0))], []
    sessions = [p] if is_teleop_session(p) else [d for d in sorted(p.iterdir()) if is_teleop_session(d)]
    found, problems = [], []
    for s in sessions:
        style = s.resolve().name
        eps = sorted((s / "episodes").glob("episode_*.npz")) if (s / "episodes").is_dir() else []
        if not eps:
            problems.append(
                {
                    "episode": f"robot/{style}",
                    "error": f"teleop session {s} has no saved episode "
                    "(episodes/episode_NNNN.npz: no span was closed with A)",
                }
            )
        found += [Found("robot", "teleop", e, style, _number(e.stem, i)) for i, e in enumerate(eps)]
    if sessions:
        return found, problems
    files = _hdf5s(p)
    robots = [f for f in files if is_official_robot_hdf5(f)]
    style = p.resolve().name
    for f in files:
        if f not in robots:
            problems.append(
                {
                    "episode": f"robot/{style}-{_number(f.stem, -1)}",
                    "error": f"{f.name}: not a robot episode in the official HDF5 layout (no "
                    "observation_eef_state / teleop_navigate_command); not ingested",
                }
            )
    if not robots:
        if files and all(f.stem.startswith("take_") for f in files):
            raise IngestInputError(f"--robot {p}: holds human takes (take_NNNN.hdf5): pass it with --human")
        raise IngestInputError(
            f"--robot {p}: neither a teleop session (session.json, episodes/, run/ as "
            "`egohumanoid teleop --out DIR` writes them), a folder of sessions, nor a folder of "
            "robot episodes in the official HDF5 layout (episode_<i>.hdf5)"
        )
    return [Found("robot", "official_hdf5", f, style, _number(f.stem, i)) for i, f in enumerate(robots)], problems

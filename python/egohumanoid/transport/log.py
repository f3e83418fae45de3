"""Reading the LCM logs a run records (lcm-logger's file format; :mod:`.recorder` writes them).

Channels map to their keys and message types through the channel table (config/channels.yaml); a
run's suffix is given or detected. ``read_log`` decodes; ``iter_events`` gives raw events with their
file offsets (so a reader can index large messages, e.g. camera frames, and ``read_events_at`` them later).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from egohumanoid.transport.channels import Channels, channel_table, message_type

#: The first four bytes of every LCM log event (and so of the file).
LCM_LOG_MAGIC = b"\xed\xa1\xda\x01"


class LogError(ValueError):
    """The log cannot be used; the message says why."""


def is_lcm_log(path: str | Path) -> bool:
    """Whether ``path`` is a file that starts with the LCM log magic."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            return f.read(4) == LCM_LOG_MAGIC
    except OSError:
        return False


def find_log(path: str | Path) -> Path:
    """The LCM log itself, or the one log inside a run directory (found by its magic number)."""
    p = Path(path)
    if not p.exists():
        raise LogError(f"{p}: not found")
    if p.is_file():
        return p
    logs = [c for c in sorted(p.rglob("*")) if c.is_file() and is_lcm_log(c)]
    if not logs:
        raise LogError(f"{p}: no LCM log in this directory (expected the file lcm-logger writes)")
    if len(logs) > 1:
        raise LogError(f"{p}: several LCM logs ({', '.join(str(x) for x in logs)}); pass one")
    return logs[0]


def _open(path: Path):
    import lcm

    try:
        return lcm.EventLog(str(path), "r")
    except OSError as e:
        raise LogError(f"{path}: not a readable LCM log ({e})") from e


def iter_events(path: str | Path) -> Iterator[tuple[int, str, int, bytes]]:
    """Yield (file offset, channel, log timestamp [us], raw data) of every complete event, in log order."""
    log = _open(Path(path))
    try:
        while True:
            off = log.tell()
            ev = log.read_next_event()
            if ev is None:
                return
            yield off, ev.channel, int(ev.timestamp), ev.data
    finally:
        log.close()


def read_events_at(path: str | Path, offsets) -> Iterator[bytes]:
    """The raw data of the events at ``offsets`` (from :func:`iter_events`), in the order given."""
    log = _open(Path(path))
    try:
        for off in offsets:
            log.seek(int(off))
            yield log.read_next_event().data
    finally:
        log.close()


def detect_suffix(channels_seen: set[str], key: str = "robot_state", path: str = "log") -> str:
    """The run suffix of a log, from the channel names it holds: the one that follows ``key``'s base name."""
    base = channel_table().channels[key].name
    if base in channels_seen:
        return ""
    cands = sorted({c[len(base) :] for c in channels_seen if c.startswith(base)})
    if len(cands) == 1:
        return cands[0]
    if not channels_seen:
        raise LogError(f"{path}: the log holds no complete event (empty, or cut off right after it started)")
    if not cands:
        raise LogError(
            f"{path}: no '{base}' channel in the log (channels: {sorted(channels_seen)}); "
            f"record with egohumanoid run --record, which logs the robot state"
        )
    raise LogError(f"{path}: several '{base}*' channels ({cands}); pass the channel suffix")


def read_log(
    path: str | Path, suffix: str = "", keys: tuple[str, ...] | None = None
) -> Iterator[tuple[str, int, object | None]]:
    """Yield (channel key, log timestamp [us], decoded message or None if undecodable) in log order.
    ``keys`` restricts to some channel keys (e.g. ("joint_command",)); unknown channels are skipped."""
    by_name = {n: k for n, k in Channels(suffix).keys_by_name().items() if keys is None or k in keys}
    types = {k: message_type(k) for k in by_name.values()}
    for _, channel, ts, data in iter_events(path):
        key = by_name.get(channel)
        if key is None:
            continue
        try:
            msg = types[key].decode(data)
        except Exception:  # noqa: BLE001 - malformed messages are recorded too (tests inject them)
            msg = None
        yield key, ts, msg

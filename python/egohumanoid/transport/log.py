"""Reading the LCM logs a run records (lcm-logger's file format; :mod:`.recorder` writes them).

Channels map to their keys and message types through the channel table (config/channels.yaml); a
run's suffix is given or detected. ``read_log`` decodes; ``iter_events`` gives raw events with their
file offsets (so a reader can index large messages, e.g. camera frames, and ``read_events_at`` them later).

A log may also be stored compressed: ``<name>.xz`` holds the same stream of events, xz-compressed
(``xz -dc lcm.log.xz`` gives an lcm-logger file; a kept robot episode's run is stored so, with its
camera frames' pixels in a lossless video beside it, formats/lcm_compact.py). Every function here reads
both forms alike: ``find_log`` finds ``lcm.log.xz`` where ``lcm.log`` is asked for and is gone, and
``iter_events`` gives the offsets of the decompressed stream. Where both ``X`` and ``X.xz`` exist (a
compaction that stopped before removing ``X``), ``X`` is the log.
"""

from __future__ import annotations

import lzma
import struct
from collections.abc import Iterator
from pathlib import Path

from egohumanoid.transport.channels import Channels, channel_table, message_type

#: The first four bytes of every LCM log event (and so of the file).
LCM_LOG_MAGIC = b"\xed\xa1\xda\x01"
#: The name a compressed log adds to its raw log's (``lcm.log`` -> ``lcm.log.xz``).
COMPRESSED_SUFFIX = ".xz"
#: The first six bytes of an xz file.
XZ_MAGIC = b"\xfd7zXZ\x00"
#: An event's header: magic, event number, timestamp [us], channel length, data length (big-endian).
EVENT_HEADER = struct.Struct(">IqqII")
_MAGIC_INT = int.from_bytes(LCM_LOG_MAGIC, "big")


class LogError(ValueError):
    """The log cannot be used; the message says why."""


def is_compressed_log(path: str | Path) -> bool:
    """Whether ``path`` is an xz file (a compressed log, when :func:`is_lcm_log` says it is a log)."""
    try:
        with open(path, "rb") as f:
            return f.read(6) == XZ_MAGIC
    except OSError:
        return False


def is_lcm_log(path: str | Path) -> bool:
    """Whether ``path`` is a file that starts with the LCM log magic, raw or xz-compressed."""
    p = Path(path)
    try:
        if is_compressed_log(p):
            with lzma.open(p, "rb") as f:
                return f.read(4) == LCM_LOG_MAGIC
        with open(p, "rb") as f:
            return f.read(4) == LCM_LOG_MAGIC
    except (OSError, lzma.LZMAError, EOFError):
        return False


def compressed_name(path: str | Path) -> Path:
    """Where the compressed form of the raw log ``path`` lives (``lcm.log`` -> ``lcm.log.xz``)."""
    p = Path(path)
    return p.with_name(p.name + COMPRESSED_SUFFIX)


def find_log(path: str | Path) -> Path:
    """The LCM log itself (``X``, or ``X.xz`` when ``X`` is gone), or the one log inside a run directory
    (found by its magic number; a raw log and its compressed form count as one, the raw one)."""
    p = Path(path)
    if not p.exists():
        if compressed_name(p).is_file():
            return compressed_name(p)
        raise LogError(f"{p}: not found")
    if p.is_file():
        return p
    logs = [c for c in sorted(p.rglob("*")) if c.is_file() and is_lcm_log(c)]
    raw = set(logs)
    logs = [
        c
        for c in logs
        if not (c.name.endswith(COMPRESSED_SUFFIX) and c.with_name(c.name[: -len(COMPRESSED_SUFFIX)]) in raw)
    ]
    if not logs:
        raise LogError(f"{p}: no LCM log in this directory (expected the file lcm-logger writes)")
    if len(logs) > 1:
        raise LogError(f"{p}: several LCM logs ({', '.join(str(x) for x in logs)}); pass one")
    return logs[0]


def _read_compressed(path: Path) -> bytes:
    try:
        with lzma.open(path, "rb") as f:
            return f.read()
    except (OSError, lzma.LZMAError, EOFError) as e:
        raise LogError(f"{path}: not a readable compressed LCM log ({e})") from e


def _events_in(buf: bytes, path: Path, start: int = 0, stop_after_one: bool = False):
    """(offset, event number, channel, timestamp, data) of the events of an lcm-logger stream in memory."""
    pos, n = start, len(buf)
    while pos + EVENT_HEADER.size <= n:
        magic, num, ts, clen, dlen = EVENT_HEADER.unpack_from(buf, pos)
        if magic != _MAGIC_INT:
            raise LogError(f"{path}: no event at byte {pos} of the decompressed log (corrupt)")
        a = pos + EVENT_HEADER.size
        end = a + clen + dlen
        if end > n:  # cut off in the middle of its last event: the complete ones only, as lcm's reader
            return
        yield pos, num, buf[a : a + clen].decode("utf-8", "replace"), ts, buf[a + clen : end]
        if stop_after_one:
            return
        pos = end


def iter_log_events(path: str | Path) -> Iterator[tuple[int, int, str, int, bytes]]:
    """Yield (offset, event number, channel, timestamp [us], data) of every complete event, raw or
    compressed log alike (offsets in the decompressed stream)."""
    p = Path(path)
    if is_compressed_log(p):
        yield from _events_in(_read_compressed(p), p)
        return
    log = _open(p)
    try:
        while True:
            off = log.tell()
            ev = log.read_next_event()
            if ev is None:
                return
            yield off, int(ev.eventnum), ev.channel, int(ev.timestamp), ev.data
    finally:
        log.close()


def _open(path: Path):
    import lcm

    try:
        return lcm.EventLog(str(path), "r")
    except OSError as e:
        raise LogError(f"{path}: not a readable LCM log ({e})") from e


def iter_events(path: str | Path) -> Iterator[tuple[int, str, int, bytes]]:
    """Yield (file offset, channel, log timestamp [us], raw data) of every complete event, in log order
    (a compressed log: offsets in its decompressed stream)."""
    for off, _, channel, ts, data in iter_log_events(path):
        yield off, channel, ts, data


def read_events_at(path: str | Path, offsets) -> Iterator[bytes]:
    """The raw data of the events at ``offsets`` (from :func:`iter_events`), in the order given."""
    p = Path(path)
    if is_compressed_log(p):
        buf = _read_compressed(p)
        for off in offsets:
            ev = next(_events_in(buf, p, int(off), stop_after_one=True), None)
            if ev is None:
                raise LogError(f"{p}: no complete event at offset {off}")
            yield ev[4]
        return
    log = _open(p)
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

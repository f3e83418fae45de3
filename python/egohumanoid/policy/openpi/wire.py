"""openpi's wire format: msgpack with numpy arrays as tagged maps.

An array travels as ``{b"__ndarray__": True, b"data": <raw bytes>, b"dtype": "<f4", b"shape": [..]}``
and a numpy scalar as ``{b"__npgeneric__": True, b"data": <value>, b"dtype": "<i8"}`` (the tags and
fields are bytes, so they never collide with str keys). This is what openpi-client's
``msgpack_numpy`` reads and writes; object, void and complex arrays are refused (openpi would fall
back to pickle for them, which is unsafe to decode).

``unpackb`` checks every array it decodes (a known dtype, a shape of non-negative ints, exactly
``prod(shape) * itemsize`` data bytes) and raises ``WireError`` saying which is wrong.
"""

from __future__ import annotations

import math

import msgpack
import numpy as np

_ARRAY, _SCALAR = b"__ndarray__", b"__npgeneric__"
_REFUSED_KINDS = {"O": "object", "V": "void (structured)", "c": "complex"}


class WireError(ValueError):
    """A message is not valid openpi msgpack-numpy; the text says what is wrong."""


def _encode(obj):
    if isinstance(obj, (np.ndarray, np.generic)) and obj.dtype.kind in _REFUSED_KINDS:
        raise WireError(
            f"cannot send a numpy {_REFUSED_KINDS[obj.dtype.kind]} value ({obj.dtype}): "
            "use numeric, bool or string arrays"
        )
    if isinstance(obj, np.ndarray):
        return {
            _ARRAY: True,
            b"data": np.ascontiguousarray(obj).tobytes(),
            b"dtype": obj.dtype.str,
            b"shape": list(obj.shape),
        }
    if isinstance(obj, np.generic):
        return {_SCALAR: True, b"data": obj.item(), b"dtype": obj.dtype.str}
    raise TypeError(
        f"cannot encode a {type(obj).__name__} in openpi msgpack (use dict, list, str, numbers, bytes or numpy arrays)"
    )


def _dtype(d) -> np.dtype:
    try:
        dt = np.dtype(d.decode() if isinstance(d, bytes) else d)
    except TypeError as e:
        raise WireError(f"array dtype {d!r} is not a numpy dtype ({e})") from None
    if dt.kind in _REFUSED_KINDS:
        raise WireError(f"array dtype {dt} ({_REFUSED_KINDS[dt.kind]}) is refused")
    return dt


def _decode(obj: dict):
    if _ARRAY in obj:
        dt = _dtype(obj.get(b"dtype"))
        shape, data = obj.get(b"shape"), obj.get(b"data")
        if not isinstance(shape, (list, tuple)) or not all(isinstance(s, int) and s >= 0 for s in shape):
            raise WireError(f"array shape {shape!r} is not a list of non-negative integers")
        if not isinstance(data, bytes):
            raise WireError(f"array data is a {type(data).__name__}, expected bytes")
        need = math.prod(shape) * dt.itemsize
        if len(data) != need:
            raise WireError(f"array of shape {tuple(shape)} and dtype {dt} needs {need} data bytes, got {len(data)}")
        return np.frombuffer(data, dtype=dt).reshape(shape)
    if _SCALAR in obj:
        return _dtype(obj.get(b"dtype")).type(obj.get(b"data"))
    return obj


def packb(obj) -> bytes:
    """One message (a dict of str keys to arrays, numbers, strings, nested dicts/lists)."""
    return msgpack.packb(obj, default=_encode)


def unpackb(data: bytes):
    """Decode one message; ``WireError`` for anything that is not openpi msgpack-numpy."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise WireError(f"expected a binary frame, got {type(data).__name__}")
    try:
        return msgpack.unpackb(data, object_hook=_decode, strict_map_key=False)
    except WireError:
        raise
    except (ValueError, TypeError, msgpack.ExtraData, msgpack.FormatError, msgpack.StackError) as e:
        raise WireError(f"not a msgpack message ({type(e).__name__}: {e})") from None

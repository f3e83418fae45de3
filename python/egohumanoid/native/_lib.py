"""Loads the C++ core's shared library (build/lib/libegohumanoid_c.so) and checks its ABI.

Per-area wrappers (``native/kinematics.py``, ``native/blend.py``, ...) call ``lib()`` and declare
``argtypes``/``restype`` for their own symbols with ``declare``; ``check(status, fn)`` turns a
negative status into a Python exception carrying the library's last-error string. ctypes never
appears in the public API of those wrappers.
"""

from __future__ import annotations

import ctypes
import os
from functools import lru_cache
from pathlib import Path

from egohumanoid.paths import BUILD_DIR

#: Must equal EGO_ABI_VERSION in cpp/capi/egohumanoid_c.h.
ABI_VERSION = 1

EGO_OK = 0
EGO_ERR_ARG = -1
EGO_ERR_FILE = -10
EGO_ERR_MODEL = -11
EGO_ERR_UNREACHABLE = -20
EGO_ERR_REJECTED = -30
EGO_ERR_INTERNAL = -99


class NativeError(RuntimeError):
    """A call into the C++ core failed; ``status`` is its code."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


class NativeLibraryMissing(ImportError):
    """The shared library has not been built."""


def library_path() -> Path:
    return Path(os.environ.get("EGOHUMANOID_LIB", BUILD_DIR / "lib" / "libegohumanoid_c.so"))


@lru_cache(maxsize=1)
def lib() -> ctypes.CDLL:
    """The loaded library (loaded once), ABI version checked."""
    path = library_path()
    if not path.exists():
        raise NativeLibraryMissing(f"{path} not found: build the C++ core first (make build)")
    so = ctypes.CDLL(str(path))
    so.ego_abi_version.restype = ctypes.c_int
    so.ego_abi_version.argtypes = []
    so.ego_last_error.restype = ctypes.c_char_p
    so.ego_last_error.argtypes = []
    got = so.ego_abi_version()
    if got != ABI_VERSION:
        raise NativeLibraryMissing(
            f"{path} has ABI version {got}, this Python package expects {ABI_VERSION}: rebuild (make build)")
    declare("ego_action_layout", [ctypes.POINTER(ctypes.c_int), ctypes.c_int], so=so)
    return so


def declare(name: str, argtypes: list, restype=ctypes.c_int, so: ctypes.CDLL | None = None):
    """Declare one symbol's signature and return the function."""
    fn = getattr(so or lib(), name)
    fn.argtypes = argtypes
    fn.restype = restype
    return fn


def last_error() -> str:
    msg = lib().ego_last_error()
    return msg.decode("utf-8", "replace") if msg else ""


def check(status: int, fn: str) -> int:
    """Raise NativeError for a negative status; return the status otherwise."""
    if status < 0:
        raise NativeError(status, f"{fn} failed ({status}): {last_error() or 'no message'}")
    return status


def action_layout() -> dict[str, int]:
    """The action layout compiled into C++ (for cross-checks with egohumanoid.spec)."""
    buf = (ctypes.c_int * 9)()
    check(lib().ego_action_layout(buf, 9), "ego_action_layout")
    keys = ["dim", "chunk_length", "left_wrist", "right_wrist", "locomotion", "gripper", "delta_height",
            "body_joints", "hand_joints"]
    return dict(zip(keys, list(buf)))


class NativeHandle:
    """Base of the Python classes that own one opaque C handle: deterministic close (also as a
    context manager and at garbage collection), and a clear error on use after close.

    A subclass sets ``_DESTROY`` (the C destroy symbol) and stores the handle in ``self._h`` and
    the library in ``self._so`` before anything can fail.
    """

    _DESTROY = ""

    def close(self) -> None:
        h = getattr(self, "_h", None)
        if h is not None and h.value:
            getattr(self._so, self._DESTROY)(h)
        self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        self.close()

    def _handle(self) -> ctypes.c_void_p:
        if getattr(self, "_h", None) is None:
            raise RuntimeError(f"{type(self).__name__} is closed")
        return self._h

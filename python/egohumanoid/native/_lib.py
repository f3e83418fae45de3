"""Loads the C++ core's shared library (build/lib/libegohumanoid_c.so), checks its ABI and declares
every symbol: the one place where ctypes signatures are written down.

Per-area wrappers (``native/kinematics.py``, ``native/actions.py``) describe their symbols as a
``Symbols`` table (name -> (argtypes, restype)) and call them through it; the table declares them
all on first use and runs the area's own load-time check (struct sizes). Each handle kind has its
own pointer type (``handle_type``), so passing a blender where an integrator is expected raises
TypeError instead of reaching C. ``check(status, fn)`` turns a negative status (an error) into a
``NativeError`` carrying the library's last-error string and returns the others: positive codes
(``EGO_UNREACHABLE``, ``EGO_REJECTED``) are normal outcomes the caller inspects. ctypes never
appears in the public API of the wrappers.
"""

from __future__ import annotations

import ctypes
import enum
import functools
import os
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

from egohumanoid import paths

#: Must equal EGO_ABI_VERSION in cpp/capi/egohumanoid_c.h.
ABI_VERSION = 3


class Status(enum.IntEnum):
    """enum ego_status of cpp/capi/egohumanoid_c.h (names and values checked against the library at
    load time, and against the header by tests/python/native/test_native_abi.py)."""

    EGO_OK = 0
    EGO_UNREACHABLE = 1  # IK: closest configuration returned, target not reached (a result)
    EGO_REJECTED = 2  # chunk rejected by a rule (a result; the reason comes with it)
    EGO_ERR_ARG = -1
    EGO_ERR_FILE = -10
    EGO_ERR_MODEL = -11
    EGO_ERR_INTERNAL = -99


EGO_OK = Status.EGO_OK
EGO_UNREACHABLE = Status.EGO_UNREACHABLE
EGO_REJECTED = Status.EGO_REJECTED
EGO_ERR_ARG = Status.EGO_ERR_ARG
EGO_ERR_FILE = Status.EGO_ERR_FILE
EGO_ERR_MODEL = Status.EGO_ERR_MODEL
EGO_ERR_INTERNAL = Status.EGO_ERR_INTERNAL


class NativeError(RuntimeError):
    """A call into the C++ core failed; ``status`` is its (negative) code."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


class NativeLibraryMissing(ImportError):
    """The shared library has not been built, or was built from other sources (ABI mismatch)."""


def library_path() -> Path:
    """EGOHUMANOID_LIB, else <build dir>/lib/libegohumanoid_c.so (see egohumanoid.paths)."""
    if "EGOHUMANOID_LIB" in os.environ:
        return Path(os.environ["EGOHUMANOID_LIB"])
    return paths.BUILD_DIR / "lib" / "libegohumanoid_c.so"


def handle_type(c_name: str):
    """A distinct pointer type for one opaque C handle kind (``struct c_name*``)."""
    return ctypes.POINTER(type(c_name, (ctypes.Structure,), {}))


def _typed(name: str, fn):
    """fn, with ctypes' ArgumentError (a wrong handle kind, a wrong pointer) raised as TypeError."""

    @functools.wraps(fn)
    def call(*args):
        try:
            return fn(*args)
        except ctypes.ArgumentError as e:
            raise TypeError(f"{name}: {e}") from None

    return call


def _declare(so: ctypes.CDLL, name: str, argtypes: list, restype) -> Callable:
    try:
        fn = getattr(so, name)
    except AttributeError:
        raise NativeLibraryMissing(f"{library_path()} lacks {name}: rebuild it (make build)") from None
    fn.argtypes = argtypes
    fn.restype = restype
    return _typed(name, fn)


_COMMON = {
    "ego_abi_version": ([], ctypes.c_int),
    "ego_last_error": ([], ctypes.c_char_p),
    "ego_status_name": ([ctypes.c_int], ctypes.c_char_p),
    "ego_action_layout": ([ctypes.POINTER(ctypes.c_int), ctypes.c_int], ctypes.c_int),
}


@lru_cache(maxsize=1)
def _common() -> dict[str, Callable]:
    path = library_path()
    if not path.exists():
        raise NativeLibraryMissing(
            f"{path} not found: build the C++ core first (make build), or point "
            "EGOHUMANOID_BUILD_DIR (or EGOHUMANOID_LIB) at a build"
        )
    so = ctypes.CDLL(str(path))
    version = _declare(so, "ego_abi_version", [], ctypes.c_int)
    got = version()
    if got != ABI_VERSION:
        raise NativeLibraryMissing(
            f"{path} has ABI version {got}, this Python package expects {ABI_VERSION}: rebuild (make build)"
        )
    fns = {name: _declare(so, name, a, r) for name, (a, r) in _COMMON.items()}
    _check_status_names(fns["ego_status_name"], path)
    fns["_so"] = so
    return fns


def _check_status_names(status_name: Callable[[int], bytes | None], path: Path) -> None:
    """Every Status member must have the same name in the library (ego_status_name)."""
    for s in Status:
        name = status_name(int(s))
        if name is None or name.decode() != s.name:
            raise NativeLibraryMissing(
                f"{path}: status {int(s)} is {name!r} in C, {s.name} in Python: the "
                "library and python/egohumanoid/native/_lib.py disagree; rebuild (make build)"
            )


def lib() -> ctypes.CDLL:
    """The loaded library (loaded once), ABI version and status codes checked."""
    return _common()["_so"]


class Symbols:
    """One area's C symbols: ``sigs`` maps name -> (argtypes, restype); all are declared on first
    use, then ``after(self)`` runs once (a load-time check such as struct sizes). Call a symbol as
    an attribute: ``_C.ego_blender_reset(h)``."""

    def __init__(self, sigs: dict[str, tuple[list, object]], after: Callable[[Symbols], None] | None = None):
        self._sigs = sigs
        self._after = after
        self._fns: dict[str, Callable] | None = None

    def _load(self) -> dict[str, Callable]:
        if self._fns is None:
            so = lib()
            self._fns = {name: _declare(so, name, a, r) for name, (a, r) in self._sigs.items()}
            try:
                if self._after is not None:
                    self._after(self)  # calls symbols through self
            except BaseException:
                self._fns = None  # a failed check is raised again on the next use
                raise
        return self._fns

    def __getattr__(self, name: str) -> Callable:
        if name.startswith("_"):
            raise AttributeError(name)
        fns = self._load()
        try:
            return fns[name]
        except KeyError:
            raise AttributeError(f"{name} is not declared in this Symbols table") from None


def last_error() -> str:
    msg = _common()["ego_last_error"]()
    return msg.decode("utf-8", "replace") if msg else ""


def check(status: int, fn: str) -> int:
    """Raise NativeError for a negative status (an error); return the status otherwise (0 or a
    positive normal outcome)."""
    if status < 0:
        raise NativeError(status, f"{fn} failed ({status_name(status)}): {last_error() or 'no message'}")
    return status


def status_name(status: int) -> str:
    try:
        return Status(status).name
    except ValueError:
        return f"unknown status {status}"


def action_layout() -> dict[str, int]:
    """The action layout compiled into C++ (for cross-checks with egohumanoid.spec)."""
    buf = (ctypes.c_int * 9)()
    check(_common()["ego_action_layout"](buf, 9), "ego_action_layout")
    keys = [
        "dim",
        "chunk_length",
        "left_wrist",
        "right_wrist",
        "locomotion",
        "gripper",
        "delta_height",
        "body_joints",
        "hand_joints",
    ]
    return dict(zip(keys, list(buf)))


class NativeHandle:
    """Base of the Python classes that own one opaque C handle: deterministic close (also as a
    context manager and at garbage collection), and a clear error on use after close.

    A subclass sets ``_DESTROY`` (its Symbols table and the destroy symbol's name) and stores the
    typed handle in ``self._h`` before anything can fail.
    """

    _DESTROY: tuple[Symbols, str] | None = None

    def close(self) -> None:
        h = getattr(self, "_h", None)
        if h:  # a NULL typed pointer is false
            table, name = self._DESTROY
            getattr(table, name)(h)
        self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        self.close()

    def _handle(self):
        if getattr(self, "_h", None) is None:
            raise RuntimeError(f"{type(self).__name__} is closed")
        return self._h

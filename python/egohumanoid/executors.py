"""Run the same per-item work locally or on Ray: one interface for every batch command.

    with make_executor("local", jobs=4) as ex:          # a process pool (serial when jobs <= 1)
        for item, result, error in ex.map_unordered(fn, items):
            ...
    with make_executor("ray") as ex: ...                # a local Ray instance (ray.init())
    with make_executor("ray://HEAD:10001") as ex: ...   # or ray:ADDRESS: a running cluster

``fn`` must be a module-level function (picklable); each item is a tuple of its arguments.
Results come back in completion order, each with the item it belongs to; an exception in one item
is returned as its ``error`` (never raised), so a bad file does not stop the others.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

log = logging.getLogger(__name__)

Outcome = tuple[tuple, Any, BaseException | None]


def _one_render_thread() -> None:
    """In a pool worker: Mesa's software renderer (llvmpipe) rasterises in the calling thread instead of
    a thread per core, unless the user chose (``LP_NUM_THREADS``). With one worker per core its
    threads only add hand-offs: 10-15 % more CPU per rendered frame, the same pixels
    (docs/human_episodes.md "Cost"; tests/python/test_executors.py)."""
    os.environ.setdefault("LP_NUM_THREADS", "0")


class LocalExecutor:
    """A process pool with ``jobs`` workers; in this process when ``jobs <= 1``."""

    name = "local"

    def __init__(self, jobs: int):
        self.jobs = max(1, int(jobs))

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def map_unordered(self, fn: Callable, items: Iterable[tuple]) -> Iterator[Outcome]:
        items = list(items)
        if self.jobs <= 1 or len(items) <= 1:
            for it in items:
                try:
                    yield it, fn(*it), None
                except Exception as e:  # returned to the caller, who reports it by item
                    yield it, None, e
            return
        with ProcessPoolExecutor(max_workers=min(self.jobs, len(items)), initializer=_one_render_thread) as pool:
            futs = {pool.submit(fn, *it): it for it in items}
            for fut in as_completed(futs):
                try:
                    yield futs[fut], fut.result(), None
                except Exception as e:  # returned to the caller
                    yield futs[fut], None, e


class RayExecutor:
    """Each item a Ray task (``num_cpus`` each). ``address`` None starts a local instance with
    ``jobs`` CPUs; otherwise it joins that cluster (``ray://HOST:PORT`` or ``auto``)."""

    name = "ray"

    def __init__(self, address: str | None = None, jobs: int | None = None, cpus_per_task: float = 1.0):
        try:
            import ray  # noqa: F401
        except ImportError as e:
            raise RuntimeError("--executor ray needs the 'ray' package: pip install ray") from e
        self.address, self.jobs, self.cpus_per_task = address, jobs, float(cpus_per_task)
        self._started = False

    def __enter__(self) -> RayExecutor:
        import ray

        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no usage reports leave the host
        if not ray.is_initialized():
            kw: dict = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.WARNING}
            if self.address:
                ray.init(address=self.address, **kw)
            else:
                self._init_local(ray, kw)
            self._started = True
        return self

    #: Attempts at starting a local instance: Ray waits a fixed 30 s for its raylet to register (not
    #: configurable), which a loaded 2-core machine can miss; a second start usually finds it warm.
    LOCAL_START_ATTEMPTS = 3

    def _init_local(self, ray, kw: dict) -> None:
        for attempt in range(1, self.LOCAL_START_ATTEMPTS + 1):
            try:
                ray.init(num_cpus=self.jobs or os.cpu_count() or 1, **kw)
                return
            except Exception as e:  # noqa: BLE001 - Ray raises a bare Exception for this timeout
                if "timed out during startup" not in str(e) or attempt == self.LOCAL_START_ATTEMPTS:
                    raise
                logging.getLogger(__name__).warning("Ray's local start timed out (attempt %d); trying again", attempt)
                ray.shutdown()

    def __exit__(self, *exc) -> None:
        if self._started:
            import ray

            ray.shutdown()
            self._started = False

    def map_unordered(self, fn: Callable, items: Iterable[tuple]) -> Iterator[Outcome]:
        import ray

        remote = ray.remote(num_cpus=self.cpus_per_task, max_retries=0)(fn)
        refs = {remote.remote(*it): it for it in items}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            ref = done[0]
            try:
                yield refs[ref], ray.get(ref), None
            except ray.exceptions.RayTaskError as e:  # the item's own exception, unwrapped
                cause = getattr(e, "cause", None)
                yield refs[ref], None, cause if isinstance(cause, Exception) else e
            except Exception as e:  # a lost worker and the like
                yield refs[ref], None, e


def make_executor(spec: str, jobs: int) -> LocalExecutor | RayExecutor:
    """``local`` | ``ray`` (a local instance with ``jobs`` CPUs) | ``ray:ADDRESS`` (a cluster)."""
    if spec == "local":
        return LocalExecutor(jobs)
    if spec == "ray":
        return RayExecutor(None, jobs)
    if spec.startswith("ray:"):
        return RayExecutor(spec[len("ray:") :], None)
    raise ValueError(f"unknown executor '{spec}': use local, ray, or ray:ADDRESS (e.g. ray:auto, ray:ray://head:10001)")

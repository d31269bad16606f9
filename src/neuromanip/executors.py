"""Executors for the independent pieces of a sweep: a local process pool or Ray.

A piece is a top-level function called with keyword arguments; it must be
deterministic given its arguments (every piece carries its own seed and trains with one
torch thread), so both executors return identical results for the same pieces.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, Literal

from neuromanip.errors import UserError

ExecutorName = Literal["local", "ray"]
EXECUTORS: tuple[str, ...] = ("local", "ray")


class LocalExecutor:
    """Runs pieces in one pool of ``workers`` processes (in-process when ``workers`` is 1).

    The pool lives as long as the executor, so several parts that call ``map`` at the same
    time (from threads) share it and never run more than ``workers`` pieces at once: each
    piece gets a core, which keeps the timings a part measures honest. Pieces wait in a
    queue in front of the pool and the next free core takes the waiting piece of highest
    ``priority`` (first come first served among equals; a running piece is never
    stopped), so ``reproduce`` can run the critical path first. Workers are started with
    ``forkserver`` (never ``fork``): the caller may be running threads.
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or max(1, os.cpu_count() or 1)
        self._pool: ProcessPoolExecutor | None = None
        # Re-entrant: a job that is already done runs its callback inside submit().
        self._lock = threading.RLock()
        self._waiting: list[tuple[float, int, Callable[..., Any], dict[str, Any], Future[Any]]]
        self._waiting = []
        self._order = itertools.count()
        self._running = 0

    @property
    def slots(self) -> int:
        """How many pieces can run at the same time."""
        return self.workers

    def map(
        self, fn: Callable[..., Any], pieces: Sequence[dict[str, Any]], *, priority: float = 0.0
    ) -> list[Any]:
        """``[fn(**p) for p in pieces]``, in parallel, results in input order; waiting
        pieces of a higher ``priority`` start first."""
        if self.workers == 1:
            return [fn(**p) for p in pieces]
        futures: list[Future[Any]] = []
        with self._lock:
            for piece in pieces:
                future: Future[Any] = Future()
                heapq.heappush(self._waiting, (-priority, next(self._order), fn, piece, future))
                futures.append(future)
            self._start_waiting()
        return [f.result() for f in futures]

    def _start_waiting(self) -> None:
        """Hand waiting pieces to free workers (called with the lock held)."""
        if self._pool is None:
            context = multiprocessing.get_context("forkserver")
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context)
        while self._waiting and self._running < self.workers:
            _, _, fn, piece, future = heapq.heappop(self._waiting)
            self._running += 1
            job = self._pool.submit(fn, **piece)
            job.add_done_callback(functools.partial(self._finished, future=future))

    def _finished(self, job: Future[Any], future: Future[Any]) -> None:
        with self._lock:
            self._running -= 1
            if self._pool is not None:
                self._start_waiting()
        error = job.exception()
        if error is not None:
            future.set_exception(error)
        else:
            future.set_result(job.result())

    def close(self) -> None:
        """Shut the worker processes down."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown()
                self._pool = None


class Prioritised:
    """An executor whose ``map`` gives every piece the same ``priority`` (what a part of
    ``reproduce`` receives; executors without priorities ignore it)."""

    def __init__(self, executor: Any, priority: float) -> None:
        self.executor = executor
        self.priority = priority

    @property
    def slots(self) -> int:
        """The wrapped executor's slots."""
        return int(getattr(self.executor, "slots", 1))

    def map(self, fn: Callable[..., Any], pieces: Sequence[dict[str, Any]]) -> list[Any]:
        """The wrapped executor's ``map`` at this priority."""
        return list(self.executor.map(fn, pieces, priority=self.priority))


class RayExecutor:
    """Runs pieces as Ray tasks: joins ``address`` (e.g. "auto") or starts a local Ray."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise UserError(
                "--executor: 'ray' needs Ray; install it with pip install 'neuromanip[ray]'"
            ) from None
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address:
                kwargs["address"] = address
            else:
                kwargs["num_cpus"] = num_cpus or os.cpu_count() or 1
            try:
                ray.init(**kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise UserError(f"--address: cannot join Ray at {address!r} ({exc})") from None
            self._started = True

    @property
    def slots(self) -> int:
        """How many pieces the Ray cluster can run at the same time (its CPUs)."""
        return max(1, int(self._ray.cluster_resources().get("CPU", 1)))

    def map(
        self, fn: Callable[..., Any], pieces: Sequence[dict[str, Any]], *, priority: float = 0.0
    ) -> list[Any]:
        """``[fn(**p) for p in pieces]`` as Ray tasks, results in input order (Ray's own
        scheduler orders them; ``priority`` is accepted and not used)."""
        remote = self._ray.remote(num_cpus=1)(_call)
        return list(self._ray.get([remote.remote(fn, p) for p in pieces]))

    def close(self) -> None:
        """Shut down the Ray instance this executor started (not a joined cluster)."""
        if self._started:
            self._ray.shutdown()
            self._started = False


def _call(fn: Callable[..., Any], kwargs: dict[str, Any]) -> Any:
    return fn(**kwargs)


def make_executor(
    name: str, *, address: str | None = None, workers: int | None = None
) -> LocalExecutor | RayExecutor:
    """The executor called ``name`` ("local" or "ray")."""
    if name == "local":
        if address:
            raise UserError("--address: only used with --executor ray")
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(address, num_cpus=workers)
    raise UserError(f"--executor: {name!r} is not allowed; choose one of {', '.join(EXECUTORS)}")

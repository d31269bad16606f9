"""The local executor's priority queue in front of its process pool."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from neuromanip.executors import LocalExecutor, Prioritised


def _stamp(path: str, seconds: float) -> str:
    """Write the start time to ``path``, then work for ``seconds``."""
    Path(path).write_text(repr(time.time()))
    time.sleep(seconds)
    return Path(path).name


def _fail(message: str) -> None:
    raise ValueError(message)


def _wait_for(*paths: Path) -> None:
    deadline = time.time() + 60.0
    while not all(p.exists() for p in paths):
        assert time.time() < deadline, "pieces did not start"
        time.sleep(0.01)


def test_a_free_worker_takes_the_waiting_piece_of_highest_priority(tmp_path: Path) -> None:
    executor = LocalExecutor(2)
    try:
        short, long = tmp_path / "short", tmp_path / "long"
        blockers = [{"path": str(short), "seconds": 0.5}, {"path": str(long), "seconds": 3.0}]
        results: dict[str, list[str]] = {}

        def run(name: str, pieces: list[dict[str, object]], priority: float) -> None:
            results[name] = executor.map(_stamp, pieces, priority=priority)

        threads = [threading.Thread(target=run, args=("blockers", blockers, 0.0))]
        threads[0].start()
        _wait_for(short, long)  # both workers busy: the next pieces wait in the queue
        low, high = tmp_path / "low", tmp_path / "high"
        for name, path, priority in (("low", low, 0.0), ("high", high, 5.0)):
            thread = threading.Thread(
                target=run, args=(name, [{"path": str(path), "seconds": 0.5}], priority)
            )
            thread.start()
            threads.append(thread)
        for thread in threads:
            thread.join()
        # Submitted later, started first: the short blocker's worker took "high".
        assert float(high.read_text()) < float(low.read_text())
        assert float(low.read_text()) >= float(high.read_text()) + 0.5
        assert results == {"blockers": ["short", "long"], "low": ["low"], "high": ["high"]}
    finally:
        executor.close()


def test_prioritised_view_forwards_slots_results_and_errors(tmp_path: Path) -> None:
    executor = LocalExecutor(2)
    try:
        view = Prioritised(executor, 3.0)
        assert view.slots == 2
        pieces = [{"path": str(tmp_path / f"p{k}"), "seconds": 0.0} for k in range(3)]
        assert view.map(_stamp, pieces) == ["p0", "p1", "p2"]
        with pytest.raises(ValueError, match="broken piece"):
            view.map(_fail, [{"message": "broken piece"}])
        assert view.map(_stamp, pieces[:1]) == ["p0"]  # the pool still serves after an error
    finally:
        executor.close()

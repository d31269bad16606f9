"""``neuromanip reproduce``: every study, one report, resumable.

Each part runs its independent pieces through an executor and returns a
``PartReport``. A finished part is saved as ``DIR/<part>/part.json`` with the hash of its
configuration and is reused when the same configuration runs again; unfinished parts
resume their pieces from checkpoints.

Parts run at the same time when they do not depend on each other (a thread per part),
and all their pieces share the executor's slots, so a 2-core machine never runs more
than two pieces at once; a waiting piece of a part on a longer chain of estimated work
(the reach part, which prune and project wait on) takes the next free slot first.
A part that needs another (pruning needs the trained reaching networks) starts when
that one has finished, and reads its folder, a sibling of its own.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Any

from neuromanip.claims import Figure, PartReport, Row, StudyPart
from neuromanip.config import SCALES, config_hash
from neuromanip.errors import UserError
from neuromanip.executors import Prioritised
from neuromanip.publish import PROVENANCE, provenance
from neuromanip.report import write_report
from neuromanip.runs import atomic_write_json, to_jsonable

Log = Callable[[str], None]
# Progress events: (part, state) with state one of waiting, running, reused, done.
Progress = Callable[[str, str], None]


def _no_progress(name: str, state: str) -> None:
    """The default progress sink: nothing."""


# The parts registry, as Gymnasium's: a name maps to the module that declares the part
# (``PART``, a ``StudyPart``). In the order of the report: seed 001 (reach, prune,
# project), seed 000 (grasp), seed 002 (sma, camera, tele). A new study adds one line.
PART_MODULES: dict[str, str] = {
    "reach": "neuromanip.studies.reach.part",
    "prune": "neuromanip.studies.prune.part",
    "project": "neuromanip.studies.project.part",
    "grasp": "neuromanip.studies.grasp.part",
    "sma": "neuromanip.studies.sma.part",
    "camera": "neuromanip.studies.camera.part",
    "tele": "neuromanip.studies.tele.part",
}


def load_part(name: str) -> StudyPart:
    """The declaration of part ``name`` (``PART`` of its module)."""
    part: StudyPart = importlib.import_module(PART_MODULES[name]).PART
    if part.runner is None or part.name != name:
        raise RuntimeError(f"{PART_MODULES[name]}.PART does not declare the {name!r} part")
    return part


PARTS: dict[str, StudyPart] = {name: load_part(name) for name in PART_MODULES}


def parse_only(only: str | None, scale: str = "quick") -> list[str]:
    """The part names of ``--only`` plus the parts they need, in report order.

    Without ``--only``: every part that has the scale.
    """
    if not only:
        return [n for n, spec in PARTS.items() if scale in spec.estimates_s]
    names = [n.strip() for n in only.split(",") if n.strip()]
    for name in names:
        if name not in PARTS:
            raise UserError(f"--only: {name!r} is not a part; choose from {', '.join(PARTS)}")
        if scale not in PARTS[name].estimates_s:
            have = ", ".join(PARTS[name].estimates_s)
            raise UserError(f"--scale: the {name} part has no {scale!r} scale; it has {have}")
    wanted = set(names)
    frontier = list(names)
    while frontier:
        for need in PARTS[frontier.pop()].needs:
            if need not in wanted:
                wanted.add(need)
                frontier.append(need)
    return [n for n in PARTS if n in wanted]


def _load_part(path: Path, digest: str) -> PartReport | None:
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if saved.get("hash") != digest:
        return None
    report = saved["report"]
    report["rows"] = [Row(**r) for r in report["rows"]]
    report["figures"] = [Figure(Path(f["png"]), f["caption"]) for f in report["figures"]]
    return PartReport(**report)


def part_digest(name: str, scale: str) -> str:
    """The hash that decides reuse of a finished part: its name, the scale, its resolved
    configuration (``StudyPart.configure``) and the digests of the parts it needs."""
    part = PARTS[name]
    return config_hash(
        {
            "part": name,
            "scale": scale,
            "config": part.configure(scale) if part.configure is not None else None,
            "needs": {n: part_digest(n, scale) for n in part.needs},
        }
    )


def _run_part(
    name: str, out: Path, scale: str, executor: Any, log: Log, progress: Progress
) -> PartReport:
    """Reuse the part's saved report when its configuration hash matches, else run it."""
    part_dir = out / name
    digest = part_digest(name, scale)
    report = _load_part(part_dir / "part.json", digest)
    if report is not None:
        log(f"{name}: reused finished part")
        progress(name, "reused")
        return report
    log(f"{name}: running")
    progress(name, "running")
    runner = PARTS[name].runner
    assert runner is not None
    report = runner(part_dir, scale, executor)
    saved = {"hash": digest, "report": dataclasses.asdict(report)}
    atomic_write_json(part_dir / "part.json", saved)
    log(f"{name}: done in {report.wall_s:.0f} s")
    progress(name, "done")
    return report


def _schedule(
    names: list[str], out: Path, scale: str, executor: Any, log: Log, progress: Progress
) -> dict[str, PartReport]:
    """Run the parts, each as soon as the parts it needs are done, a thread per part."""
    slots = max(1, int(getattr(executor, "slots", 1)))
    done: dict[str, PartReport] = {}
    if slots == 1:
        for name in names:  # dependency order is report order
            done[name] = _run_part(name, out, scale, executor, log, progress)
        return done
    priority = _critical_path_s(names, scale)
    running: dict[Future[PartReport], str] = {}
    waiting = list(names)
    with ThreadPoolExecutor(max_workers=len(names)) as threads:
        while waiting or running:
            for name in [n for n in waiting if all(d in done for d in PARTS[n].needs)]:
                waiting.remove(name)
                view = Prioritised(executor, priority[name])  # the critical path first
                job = threads.submit(_run_part, name, out, scale, view, log, progress)
                running[job] = name
            if not running:
                blocked = ", ".join(waiting)
                raise RuntimeError(f"parts {blocked} wait on parts that did not run")
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                done[running.pop(future)] = future.result()
    return done


def reproduce(
    out: Path,
    *,
    scale: str,
    only: str | None,
    executor: Any,
    log: Log,
    progress: Progress = _no_progress,
    command: str = "",
) -> dict[str, Any]:
    """Run the chosen parts, write DIR/report.html, DIR/results.json and
    DIR/provenance.json (``command``, the scale, each part's configuration hash)."""
    if scale not in SCALES:
        raise UserError(f"--scale: {scale!r} is not allowed; choose one of {', '.join(SCALES)}")
    names = parse_only(only, scale)
    estimate = _estimate_s(names, scale, max(1, int(getattr(executor, "slots", 1))))
    log(f"scale {scale}: parts {', '.join(names)}; estimated {estimate / 60:.0f} min")
    for name in names:
        progress(name, "waiting")
    start = time.perf_counter()
    done = _schedule(names, out, scale, executor, log, progress)
    reports = [done[n] for n in names]
    total = time.perf_counter() - start
    merged: dict[str, Any] = {"scale": scale, "total_wall_s": total}
    for report in reports:
        merged.update(report.results)
        merged[f"{report.name}_wall_s"] = report.wall_s
    atomic_write_json(out / "results.json", to_jsonable(merged))
    write_report(out / "report.html", reports, scale=scale, total_wall_s=total)
    digests = {n: part_digest(n, scale) for n in names}
    atomic_write_json(out / PROVENANCE, {**provenance(command, scale), "parts": digests})
    return {"results": merged, "reports": reports}


def _critical_path_s(names: list[str], scale: str) -> dict[str, float]:
    """Per part, the estimated seconds from its start to the end of the longest chain of
    parts that wait on it (itself included): the pieces' priority."""
    tail: dict[str, float] = {}
    for n in reversed(names):  # report order is dependency order
        after = [tail[m] for m in names if n in PARTS[m].needs and m in tail]
        tail[n] = PARTS[n].estimates_s[scale] + max(after, default=0.0)
    return tail


def _estimate_s(names: list[str], scale: str, slots: int) -> float:
    """Wall-time estimate: the estimates are single-core seconds shared over the slots,
    but never less than the longest chain of parts that must run one after another."""
    cost = {n: PARTS[n].estimates_s[scale] for n in names}
    chain: dict[str, float] = {}
    for n in names:  # report order is dependency order
        chain[n] = cost[n] + max((chain[d] for d in PARTS[n].needs if d in chain), default=0.0)
    return max(sum(cost.values()) / slots, max(chain.values(), default=0.0))

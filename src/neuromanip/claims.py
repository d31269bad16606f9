"""The paper's claims as data, and the rows, figures and part reports made from them.

A study declares its claims (results key, the paper's value, how to compare) in its
``claims.py``; ``StudyPart.report`` turns a finished run into the part's ``PartReport``.
This module sits below both the studies and ``report.py``: the studies declare, the
report only renders.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

Verdict = Literal["meets", "beats", "misses", "n/a"]


@dataclasses.dataclass
class Row:
    """One line of an ours-vs-paper table."""

    quantity: str
    paper: str
    ours: str
    verdict: Verdict = "n/a"


@dataclasses.dataclass
class Figure:
    """A PNG figure and its caption."""

    png: Path
    caption: str


@dataclasses.dataclass
class PartReport:
    """What one part of a reproduce run contributes to the report."""

    name: str
    title: str
    seed: str
    sample_sizes: str
    wall_s: float
    rows: list[Row]
    figures: list[Figure]
    config: dict[str, Any]
    results: dict[str, Any]
    # The study results the rows were made from (``StudyPart.rows(source)`` makes them
    # again): what ``neuromanip publish`` keeps for the docs.
    source: dict[str, Any] = dataclasses.field(default_factory=dict)


#: How a verdict is printed in the tables (report, summary.md, docs, README).
MARKS: dict[str, str] = {"meets": "✓ meets", "beats": "▲ beats", "misses": "✗ misses", "n/a": "–"}


PartRunner = Callable[[Path, str, Any], "PartReport"]
"""A part's runner: (its folder, the scale, the executor) -> its report."""

Rule = Literal["near", "higher", "lower", "at_most", "at_least", "info"]


@dataclasses.dataclass(frozen=True)
class Claim:
    """One row of a part's ours-vs-paper table.

    ``rule`` says how ``results[key]`` is marked against ``target``: ``near`` (within
    ``tol``, else beats/misses by ``higher_is_better``), ``higher``/``lower`` (meets within
    ``tol``, beats beyond it in the good direction), ``at_most``/``at_least`` (a goal: meets
    or misses), ``info`` (no mark).
    """

    key: str
    quantity: str
    paper: str
    target: float | None = None
    rule: Rule = "info"
    tol: float = 0.0
    fmt: str = "{:.3f}"
    higher_is_better: bool = True


def number(results: dict[str, Any], key: str) -> float | None:
    """``results[key]`` as a float, or None when it is absent, not a number or NaN."""
    value = results.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return None if math.isnan(value) else float(value)


def verdict(ours: float | None, claim: Claim) -> Verdict:
    """The mark of ``ours`` against the claim."""
    if ours is None or claim.target is None or claim.rule == "info":
        return "n/a"
    target, tol = claim.target, claim.tol
    if claim.rule == "at_most":
        return "meets" if ours <= target + tol else "misses"
    if claim.rule == "at_least":
        return "meets" if ours >= target - tol else "misses"
    if abs(ours - target) <= tol:
        return "meets"
    if claim.rule == "near":
        better = ours > target if claim.higher_is_better else ours < target
    else:
        better = ours > target if claim.rule == "higher" else ours < target
    return "beats" if better else "misses"


#: Suffixes of a claim's seed statistics in results.json (``<key>_mean`` and so on).
SEED_STATS = ("mean", "ci95_low", "ci95_high", "seeds")


def seed_summary(results: dict[str, Any], key: str) -> tuple[float, float, float, int] | None:
    """``(mean, ci95_low, ci95_high, seeds)`` of ``key`` over seeds where the study
    measured it over more than one seed (``<key>_mean`` ... ``<key>_seeds``), else None."""
    values = [number(results, f"{key}_{stat}") for stat in SEED_STATS]
    if any(v is None for v in values) or (values[3] or 0) < 2:
        return None
    mean, lo, hi, seeds = values
    assert mean is not None and lo is not None and hi is not None and seeds is not None
    return mean, lo, hi, int(seeds)


def rows(results: dict[str, Any], claims: Sequence[Claim]) -> list[Row]:
    """The table rows of the claims, ours formatted with each claim's ``fmt``. Where the
    study measured a claim over several seeds, ours is the mean over them, marked, with
    its 95 % interval and the number of seeds beside it."""
    out = []
    for claim in claims:
        ours = number(results, claim.key)
        text = "not measured" if ours is None else claim.fmt.format(ours)
        over_seeds = seed_summary(results, claim.key)
        if over_seeds is not None:
            ours, lo, hi, seeds = over_seeds
            text = (
                f"{claim.fmt.format(ours)} [{claim.fmt.format(lo)}, {claim.fmt.format(hi)}]"
                f" ({seeds} seeds)"
            )
        out.append(Row(claim.quantity, claim.paper, text, verdict(ours, claim)))
    return out


def range_row(quantity: str, paper: dict[str, Any] | None, lo: float, hi: float) -> Row:
    """A measured min…max beside the paper's (``paper`` has ``min_deg``/``max_deg``, or is
    None); it meets when ours lies inside the paper's range."""
    within = paper is not None and paper["min_deg"] <= lo and hi <= paper["max_deg"]
    paper_text = f"{paper['min_deg']}…{paper['max_deg']}" if paper else "—"
    return Row(quantity, paper_text, f"{lo:.1f}…{hi:.1f}", "meets" if within else "misses")


def figures(folder: Path, captions: dict[str, str]) -> list[Figure]:
    """The PNG figures ``folder/<stem>.png`` that exist, with their captions."""
    return [
        Figure(folder / f"{stem}.png", caption)
        for stem, caption in captions.items()
        if (folder / f"{stem}.png").exists()
    ]


def flat(prefix: str, results: dict[str, Any]) -> dict[str, Any]:
    """The study's scalar results under ``<prefix>_<key>`` for the merged results.json."""
    return {
        f"{prefix}_{k}": v
        for k, v in results.items()
        if isinstance(v, int | float | bool | str) and not k.startswith("paper_")
    }


@dataclasses.dataclass(frozen=True)
class StudyPart:
    """A study's part of ``neuromanip reproduce``: its report facts (title, seed file,
    claims, figure captions), its wall-time estimates per scale, the parts it needs
    first, and the runner ``(out, scale, executor) -> PartReport``."""

    name: str
    title: str
    seed: str
    claims: tuple[Claim, ...]
    captions: dict[str, str]
    # Single-core wall-time estimates (s) on the 2-core reference machine, per scale.
    estimates_s: Mapping[str, float] = dataclasses.field(default_factory=dict)
    needs: tuple[str, ...] = ()
    runner: PartRunner | None = None
    # Rows beyond the fixed-key claims, made from the same results (Fig. 11 ranges,
    # findings, one row per arm...).
    extra_rows: Callable[[dict[str, Any]], Sequence[Row]] | None = None
    # The part's resolved configuration at a scale (every knob, nested configs resolved):
    # hashed with the name, the scale and the parts it needs to decide whether a finished
    # part may be reused, so a changed default reruns it.
    configure: Callable[[str], Any] | None = None

    def rows(self, results: dict[str, Any]) -> list[Row]:
        """The part's ours-vs-paper rows from its study results: the claims, then the
        extra rows. The report, summary.md, the docs pages and the README use this."""
        extra = list(self.extra_rows(results)) if self.extra_rows is not None else []
        return [*rows(results, self.claims), *extra]

    def report(
        self,
        results: dict[str, Any],
        figure_dir: Path,
        *,
        wall_s: float,
        sample_sizes: str,
        config: dict[str, Any],
    ) -> PartReport:
        """The part's report from the study's results and its figure folder."""
        return PartReport(
            name=self.name,
            title=self.title,
            seed=self.seed,
            sample_sizes=sample_sizes,
            wall_s=wall_s,
            rows=self.rows(results),
            figures=figures(figure_dir, self.captions),
            config=config,
            results=flat(self.name, results),
            source=results,
        )


def rows_markdown(rows: Sequence[Row], *, part: str | None = None) -> str:
    """Ours-vs-paper rows as a Markdown table (with a part column when ``part`` is given):
    summary.md, the docs pages and the README all render rows with this."""
    head = ["quantity", "paper", "ours", "mark"]
    lines = []
    if part is not None:
        head = ["part", *head]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for r in rows:
        cells = [r.quantity, r.paper, r.ours, MARKS[r.verdict]]
        if part is not None:
            cells = [part, *cells]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"

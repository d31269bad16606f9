"""The reproduce parts' claim marks: every rule on hand-picked values."""

import math
from pathlib import Path

from neuromanip.claims import Claim, figures, flat, number, range_row, rows, verdict


def test_goal_rules_meet_or_miss() -> None:
    at_most = Claim("k", "q", "≤ 1", 1.0, "at_most")
    assert verdict(1.0, at_most) == "meets" and verdict(1.01, at_most) == "misses"
    at_least = Claim("k", "q", "≥ 200", 200.0, "at_least")
    assert verdict(200.0, at_least) == "meets" and verdict(199.0, at_least) == "misses"


def test_near_beats_in_the_good_direction_only() -> None:
    up = Claim("k", "q", "0.975", 0.975, "near", tol=0.01)
    assert verdict(0.97, up) == "meets"
    assert verdict(0.99, up) == "beats" and verdict(0.5, up) == "misses"
    down = Claim("k", "q", "0.0003", 0.0003, "near", tol=0.01, higher_is_better=False)
    assert verdict(0.0, down) == "meets" and verdict(0.2, down) == "misses"
    lower = Claim("k", "q", "5", 5.0, "lower")
    assert verdict(1.0, lower) == "beats" and verdict(6.0, lower) == "misses"


def test_missing_and_info_values_are_not_marked() -> None:
    claim = Claim("k", "q", "1", 1.0, "at_most")
    assert verdict(None, claim) == "n/a"
    assert verdict(0.0, Claim("k", "q", "not stated")) == "n/a"
    assert number({"k": math.nan}, "k") is None and number({"k": True}, "k") is None
    (row,) = rows({}, [claim])
    assert (row.ours, row.verdict) == ("not measured", "n/a")
    (row,) = rows({"k": 0.5}, [Claim("k", "q", "≤ 1 s", 1.0, "at_most", fmt="{:.2f} s")])
    assert (row.ours, row.verdict) == ("0.50 s", "meets")


def test_figures_and_flat_results(tmp_path: Path) -> None:
    (tmp_path / "a.png").write_bytes(b"png")
    found = figures(tmp_path, {"a": "first", "b": "absent"})
    assert [(f.png.name, f.caption) for f in found] == [("a.png", "first")]
    merged = flat("sma", {"x": 1.5, "paper_x": 2.0, "table": [1, 2], "ok": True})
    assert merged == {"sma_x": 1.5, "sma_ok": True}


def test_range_row_meets_only_inside_the_papers_range() -> None:
    paper = {"min_deg": 47, "max_deg": 52}
    inside = range_row("desired 50", paper, 49.6, 50.4)
    assert (inside.paper, inside.ours, inside.verdict) == ("47…52", "49.6…50.4", "meets")
    assert range_row("desired 50", paper, 46.9, 50.0).verdict == "misses"
    assert range_row("desired 15", None, 14.0, 16.0).paper == "—"


def test_a_claim_measured_over_seeds_is_marked_on_its_mean_with_its_interval() -> None:
    claim = Claim("rate", "q", "0.975", 0.975, "near", tol=0.025)
    seeds = {
        "rate": 0.99,  # the first seed alone meets the paper
        "rate_mean": 0.90,
        "rate_ci95_low": 0.85,
        "rate_ci95_high": 0.95,
        "rate_seeds": 5,
    }
    (row,) = rows(seeds, [claim])
    assert (row.ours, row.verdict) == ("0.900 [0.850, 0.950] (5 seeds)", "misses")
    (one,) = rows({**seeds, "rate_seeds": 1}, [claim])
    assert (one.ours, one.verdict) == ("0.990", "meets")

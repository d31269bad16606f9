"""The docs and the README say what their results files say: every generated table,
figure list and benchmark block renders to exactly what the page holds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from neuromanip.docs_render import BLOCK, pages, render, render_text
from neuromanip.errors import UserError

ROOT = Path(__file__).resolve().parents[1]


def test_every_generated_block_matches_its_results() -> None:
    stale = render(ROOT, check=True)
    assert not stale, (
        f"stale generated blocks in {[str(p.relative_to(ROOT)) for p in stale]}: "
        "run `python -m neuromanip.docs_render` (make docs) after publishing results"
    )


def test_every_study_page_has_its_table_and_figures() -> None:
    for name in ("reach", "prune", "project", "grasp", "sma", "camera", "tele"):
        text = (ROOT / "docs" / "studies" / f"{name}.md").read_text()
        assert f"<!-- neuromanip:rows {name} -->" in text
        assert f"<!-- neuromanip:figures {name} -->" in text


def test_a_hand_edit_inside_a_block_is_caught(tmp_path: Path) -> None:
    page = ROOT / "README.md"
    text = page.read_text()
    match = next(BLOCK.finditer(text), None)
    if match is None:
        pytest.skip("the README has no generated block")
    body = match["body"]
    edited = text.replace(body, body.replace("|", "| 99.9 |", 1), 1)
    assert render_text(edited, page, ROOT) == render_text(text, page, ROOT) != edited


def test_the_readme_is_short() -> None:
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200
    assert ROOT / "README.md" in pages(ROOT)


def test_an_inline_number_is_rendered_from_its_results() -> None:
    """A prose number between ``nm:value`` marks comes from the results file (a published
    part or a benchmark); a hand edit is caught; an unknown key is refused in one line."""
    page = ROOT / "docs" / "studies" / "grasp.md"
    record = json.loads((ROOT / "docs" / "results" / "grasp" / "results.json").read_text())
    wanted = format(record["source"]["paper_optimum_rate_after_15_mean"], ".3f")
    text = "x <!-- nm:value grasp paper_optimum_rate_after_15_mean .3f -->0.999<!-- /nm --> y"
    fresh = render_text(text, page, ROOT)
    assert (
        fresh
        == f"x <!-- nm:value grasp paper_optimum_rate_after_15_mean .3f -->{wanted}<!-- /nm --> y"
    )
    bench = json.loads(
        (ROOT / "benchmarks" / "results" / "prune_retraining_refit.json").read_text()
    )
    nets = bench["designs"]["refit"]["networks"]
    key = "designs.refit.networks.1.neurons_per_layer"
    text = f"sizes <!-- nm:value bench:prune_retraining_refit {key} -->"
    assert render_text(text + "<!-- /nm -->", page, ROOT) == (
        text + "[" + " ".join(str(v) for v in nets[1]["neurons_per_layer"]) + "]<!-- /nm -->"
    )
    with pytest.raises(UserError, match=r"docs/results/grasp has no 'no_such_key'"):
        render_text("x <!-- nm:value grasp no_such_key -->1<!-- /nm -->", page, ROOT)


def test_an_inline_number_may_not_open_a_line() -> None:
    """Markdown reads a comment that opens a line as an HTML block and drops the rest
    of the paragraph, so the renderer refuses it, naming the page and line."""
    page = ROOT / "docs" / "studies" / "grasp.md"
    text = "text\n  <!-- nm:value grasp paper_optimum_rate_after_15_mean .3f -->1<!-- /nm -->\n"
    with pytest.raises(UserError, match=r"grasp\.md line 2: an nm:value mark opens the line"):
        render_text(text, page, ROOT)

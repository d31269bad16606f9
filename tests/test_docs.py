"""The docs and the README say what their results files say: every generated table,
figure list and benchmark block renders to exactly what the page holds."""

from __future__ import annotations

from pathlib import Path

import pytest

from neuromanip.docs_render import BLOCK, pages, render, render_text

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

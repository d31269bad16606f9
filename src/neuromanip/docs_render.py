"""Render the generated blocks of the docs pages and the README from results files.

A page marks a generated block with an HTML comment pair::

    <!-- neuromanip:rows sma -->          the ours-vs-paper table of a published part
    <!-- neuromanip:rows sma 0,1 -->      only those rows (the README's headline)
    <!-- neuromanip:figures sma -->       the part's figures with their captions
    <!-- neuromanip:bench camera_speed --> a benchmark's numbers and its command
    ...                                   (replaced on every render)
    <!-- /neuromanip -->

and a number inside prose with an inline pair (the format spec is Python's, optional)::

    <!-- nm:value grasp paper_optimum_rate_after_15 .3f -->0.830<!-- /nm -->
    <!-- nm:value bench:prune_wide_w256 readings.layer.steps.2.passed_again -->3/3<!-- /nm -->

Tables come from ``docs/results/<part>/results.json`` (written by ``neuromanip reproduce
--publish``) through ``StudyPart.rows``, the code that makes the HTML report's rows, and
``claims.rows_markdown``, the code that writes summary.md. ``python -m
neuromanip.docs_render`` rewrites the blocks; ``--check`` lists the blocks that differ
from what the results give (the test suite runs it), so a number typed by hand into a
generated block, or a results file changed without rendering, fails.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path
from typing import Any

from neuromanip.claims import Row, rows_markdown
from neuromanip.errors import UserError
from neuromanip.publish import load_published
from neuromanip.reproduce import load_part

BLOCK = re.compile(
    r"(<!-- neuromanip:(?P<kind>rows|figures|bench) (?P<args>[^>]*?) -->\n)(?P<body>.*?)"
    r"(<!-- /neuromanip -->)",
    re.S,
)


INLINE = re.compile(
    r"<!-- nm:value (?P<source>[\w:]+) (?P<key>[^\s>]+)(?: (?P<spec>[^\s>]+))? -->"
    r"(?P<body>[^<]*)<!-- /nm -->"
)


def _relative(target: Path, page: Path) -> str:
    return Path(os.path.relpath(target, page.parent)).as_posix()


def _provenance_line(record: dict[str, Any]) -> str:
    return (
        f"*From `{record['command']}` ({record['scale']} scale, neuromanip "
        f"{record['neuromanip_version']}, {record['written_utc']}, {record['machine']}; "
        f"configuration hash `{record['config_hash']}`). {record['sample_sizes']}.*\n"
    )


def rows_block(results_dir: Path, name: str, pick: list[int] | None) -> str:
    """The Markdown table of a published part's rows (``pick``: row indices)."""
    record = load_published(results_dir, name)
    rows: list[Row] = load_part(name).rows(record["source"])
    if pick is not None:
        rows = [rows[i] for i in pick if i < len(rows)]
    return rows_markdown(rows) + "\n" + _provenance_line(record)


def figures_block(results_dir: Path, name: str, page: Path, stems: list[str] | None) -> str:
    """Image links of a published part's figures, each with its caption."""
    record = load_published(results_dir, name)
    out = []
    for figure in record["figures"]:
        if stems is not None and Path(figure["file"]).stem not in stems:
            continue
        link = _relative(results_dir / name / figure["file"], page)
        out.append(f"![{figure['caption']}]({link})\n\n*{figure['caption']}*\n")
    return "\n".join(out) if out else "*No figures published for this part.*\n"


def _scalar_rows(value: Any, prefix: str = "") -> list[tuple[str, str]]:
    if isinstance(value, dict):
        out: list[tuple[str, str]] = []
        for k, v in value.items():
            out.extend(_scalar_rows(v, f"{prefix}{k}."))
        return out
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return [(prefix[:-1], str(value))]
    if isinstance(value, int | float):
        return [(prefix[:-1], f"{value:.4g}")]
    if _is_vector(value):  # a short vector (per-layer sizes): one row
        return [(prefix[:-1], _cell(value))]
    return []


def _documented_command(bench_root: Path, name: str) -> str:
    """The command in the docstring of the benchmark script that wrote ``name``.json (the
    script whose name begins the results file's name)."""
    scripts = sorted(bench_root.glob("*.py"), key=lambda p: -len(p.stem))
    for script in scripts:
        if name.startswith(script.stem):
            for line in script.read_text(encoding="utf-8").splitlines():
                if line.strip().startswith("python benchmarks/"):
                    return line.strip()
            return f"python benchmarks/{script.name}"
    return f"benchmarks/results/{name}.json"


def _is_vector(value: Any) -> bool:
    return (
        isinstance(value, list)
        and 0 < len(value) <= 12
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    )


def _is_cell(value: Any) -> bool:
    return not isinstance(value, dict | list) or _is_vector(value)


def _cell(value: Any) -> str:
    if _is_vector(value):
        return "[" + " ".join(f"{v:.4g}" for v in value) + "]"
    text = f"{value:.4g}" if isinstance(value, float) else str(value)
    return text.replace("|", "/")


def _grid(value: Any) -> list[tuple[str, dict[str, Any]]] | None:
    """``value`` as table rows (name, columns) where it is a dict or list of flat dicts."""
    if isinstance(value, dict) and value:
        items = list(value.items())
    elif isinstance(value, list) and value:
        items = [(str(i), v) for i, v in enumerate(value)]
    else:
        return None
    if not all(isinstance(v, dict) for _, v in items):
        return None
    # Cells: scalars and short vectors; nested records (per-network lists) stay in the file.
    cells = [(name, {c: x for c, x in v.items() if _is_cell(x)}) for name, v in items]
    return cells if all(cols for _, cols in cells) else None


def _grid_table(title: str, items: list[tuple[str, dict[str, Any]]]) -> list[str]:
    columns = list(dict.fromkeys(c for _, v in items for c in v))
    lines = ["", f"**{title}**", "", f"| {title} | " + " | ".join(columns) + " |"]
    lines.append("|---" * (len(columns) + 1) + "|")
    for name, cols in items:
        cells = [_cell(cols[c]) if c in cols else "" for c in columns]
        lines.append(f"| {_cell(name)} | " + " | ".join(cells) + " |")
    return lines


def _nested_grids(key: str, value: Any) -> list[tuple[str, list[tuple[str, dict[str, Any]]]]]:
    """The per-record tables inside a grid's records (``designs.refit.networks``: one line
    per network), titled ``<key> <record>: <field>``."""
    records = value.items() if isinstance(value, dict) else enumerate(value)
    out = []
    for name, record in records:
        for field, inner in record.items():
            if not _is_cell(inner) and (grid := _grid(inner)) is not None:
                out.append((f"{key} {name}: {field}", grid))
    return out


def bench_block(bench_dir: Path, name: str) -> str:
    """A benchmark's numbers and its command: a table per list or dict of flat records
    (``rows``, ``designs``: one line each) and per list of records inside them (a design's
    ``networks``), every other scalar as quantity and value."""
    path = bench_dir / f"{name}.json"
    data = json.loads(path.read_text())
    if data.get("command"):
        lines = [f"`{data['command']}`"]
    else:
        lines = [
            f"`{_documented_command(bench_dir.parent, name)}` (the script's documented "
            "command; the options of this run are the numbers below)"
        ]
    grids = {k: g for k, v in data.items() if k != "command" and (g := _grid(v)) is not None}
    for key, items in grids.items():
        lines += _grid_table(key, items)
        for title, inner in _nested_grids(key, data[key]):
            lines += _grid_table(title, inner)
    rest = {k: v for k, v in data.items() if k != "command" and k not in grids}
    lines += ["", "| quantity | value |", "|---|---|"]
    for key, value in _scalar_rows(rest):
        lines.append(f"| {key} | {value.replace('|', '/')} |")
    return "\n".join(lines) + "\n"


def _lookup(data: Any, key: str, where: str) -> Any:
    """``data`` at the dotted ``key`` (a list's items by index); a flat key that itself
    holds dots is found first."""
    if isinstance(data, dict) and key in data:
        return data[key]
    for part in key.split("."):
        try:
            data = data[int(part)] if isinstance(data, list) else data[part]
        except (KeyError, IndexError, ValueError, TypeError):
            raise UserError(f"docs: {where} has no {key!r} (at {part!r})") from None
    return data


def inline_value(results_dir: Path, bench_dir: Path, source: str, key: str, spec: str) -> str:
    """One number of a published part (``source`` = its name) or of a benchmark results
    file (``source`` = ``bench:<name>``), formatted with ``spec``."""
    if source.startswith("bench:"):
        name = source.removeprefix("bench:")
        data = json.loads((bench_dir / f"{name}.json").read_text())
        where = f"benchmarks/results/{name}.json"
    else:
        data = load_published(results_dir, source)["source"]
        where = f"docs/results/{source}"
    value = _lookup(data, key, where)
    if isinstance(value, list):
        return _cell(value)
    try:
        return format(value, spec)
    except (TypeError, ValueError):
        problem = f"{key!r} = {value!r} does not take format {spec!r}"
        raise UserError(f"docs: {where} {problem}") from None


LINE_START = re.compile(r"^[ \t]*<!-- nm:value", re.M)


def render_text(text: str, page: Path, root: Path) -> str:
    """``text`` with every generated block rendered afresh. An inline number may not
    open a line: Markdown reads a comment there as the start of an HTML block and drops
    the rest of the paragraph."""
    if (opening := LINE_START.search(text)) is not None:
        line = text.count("\n", 0, opening.start()) + 1
        raise UserError(
            f"docs: {page.name} line {line}: an nm:value mark opens the line; put text "
            "before it on the same line"
        )
    results_dir = root / "docs" / "results"
    bench_dir = root / "benchmarks" / "results"

    def block(match: re.Match[str]) -> str:
        kind, args = match["kind"], match["args"].split()
        name = args[0]
        rest = args[1].split(",") if len(args) > 1 else None
        if kind == "rows":
            body = rows_block(results_dir, name, [int(i) for i in rest] if rest else None)
        elif kind == "figures":
            body = figures_block(results_dir, name, page, rest)
        else:
            body = bench_block(bench_dir, name)
        return f"{match.group(1)}{body}{match.group(5)}"

    def value(match: re.Match[str]) -> str:
        body = inline_value(
            results_dir, bench_dir, match["source"], match["key"], match["spec"] or ""
        )
        whole = match.group(0)
        return whole[: match.start("body") - match.start()] + body + "<!-- /nm -->"

    return INLINE.sub(value, BLOCK.sub(block, text))


def pages(root: Path) -> list[Path]:
    """The README and every docs page."""
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def render(root: Path, *, check: bool) -> list[Path]:
    """Render every page under ``root``; with ``check``, change nothing and return the
    pages whose generated blocks differ from what the results give."""
    stale = []
    for page in pages(root):
        text = page.read_text(encoding="utf-8")
        fresh = render_text(text, page, root)
        if fresh != text:
            stale.append(page)
            if not check:
                page.write_text(fresh, encoding="utf-8")
    return stale


def main(argv: list[str] | None = None) -> int:
    """``python -m neuromanip.docs_render [--check] [--root DIR]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fail on stale blocks")
    parser.add_argument("--root", type=Path, default=Path.cwd())
    args = parser.parse_args(argv)
    try:
        stale = render(args.root, check=args.check)
    except UserError as exc:  # a page's mistake: one line, nothing written past it
        print(f"docs_render: {exc}", file=sys.stderr)
        return 2
    for page in stale:
        print(f"{'stale' if args.check else 'rendered'}: {page}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())

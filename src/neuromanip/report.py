"""One self-contained HTML page for a reproduce run: figures embedded, no network needed.

For every part: its figures with captions, a table of the paper's numbers beside ours
with a mark (meets, beats, misses, n/a), the resolved configuration and the wall time;
at the top the software versions and a summary.
"""

from __future__ import annotations

import base64
import html
import json
import platform
from collections.abc import Sequence
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

from neuromanip.claims import MARKS, PartReport, Row, rows_markdown
from neuromanip.runs import atomic_write_bytes, to_jsonable

PACKAGES = ("neuromanip", "torch", "numpy", "scipy", "gymnasium", "mujoco", "matplotlib")


def software_versions() -> dict[str, str]:
    """Python, platform and the versions of the packages the studies use."""
    versions = {"python": platform.python_version(), "platform": platform.platform()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def _table(rows: Sequence[Row]) -> str:
    head = "<tr><th>quantity</th><th>paper</th><th>ours</th><th></th></tr>"
    body = "".join(
        f'<tr class="{r.verdict}"><td>{html.escape(r.quantity)}</td>'
        f"<td>{html.escape(r.paper)}</td><td>{html.escape(r.ours)}</td>"
        f"<td>{MARKS[r.verdict]}</td></tr>"
        for r in rows
    )
    return f"<table>{head}{body}</table>"


STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222}
h1{margin-bottom:0}table{border-collapse:collapse;margin:1em 0}
td,th{border:1px solid #ccc;padding:4px 8px;text-align:left}
tr.meets td:last-child,tr.beats td:last-child{color:#1a7f37}
tr.misses td:last-child{color:#c62828}
figure{display:inline-block;margin:0.5em;max-width:520px;vertical-align:top}
figure img{max-width:100%;border:1px solid #ddd}figcaption{font-size:0.9em}
pre{background:#f6f6f6;padding:0.5em;overflow:auto;font-size:0.8em}
"""

CHECK_SCRIPT = """
window.addEventListener('load', () => {
  const imgs = Array.from(document.images);
  const ok = imgs.every(i => i.complete && i.naturalWidth > 0);
  document.body.dataset.images = imgs.length;
  document.body.dataset.imagesOk = ok ? 'yes' : 'no';
});
"""


def render_report(parts: Sequence[PartReport], *, scale: str, total_wall_s: float) -> str:
    """The report page as an HTML string."""
    versions = software_versions()
    summary = "".join(
        f"<tr><td><a href='#{p.name}'>{html.escape(p.title)}</a></td>"
        f"<td>{sum(r.verdict in ('meets', 'beats') for r in p.rows)}</td>"
        f"<td>{sum(r.verdict == 'misses' for r in p.rows)}</td><td>{p.wall_s:.0f}</td></tr>"
        for p in parts
    )
    sections = []
    for p in parts:
        figures = "".join(
            f"<figure>{_img(f.png)}<figcaption>{html.escape(f.caption)}</figcaption></figure>"
            for f in p.figures
        )
        config = html.escape(json.dumps(to_jsonable(p.config), indent=2, sort_keys=True))
        sections.append(
            f"<section id='{p.name}'><h2>{html.escape(p.title)}</h2>"
            f"<p>Seed <code>{html.escape(p.seed)}</code>. Sample sizes: "
            f"{html.escape(p.sample_sizes)}. Wall time {p.wall_s:.0f} s.</p>"
            f"{_table(p.rows)}<div class='figures'>{figures}</div>"
            f"<details><summary>resolved configuration</summary><pre>{config}</pre>"
            "</details></section>"
        )
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    version_rows = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in versions.items()
    )
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<title>neuromanip reproduce report</title>"
        f"<style>{STYLE}</style><script>{CHECK_SCRIPT}</script></head><body>"
        f"<h1>neuromanip — reproduce report</h1><p>Scale <b>{html.escape(scale)}</b>, "
        f"written {stamp}, total wall time {total_wall_s:.0f} s.</p>"
        "<table><tr><th>part</th><th>meets/beats</th><th>misses</th><th>wall s</th></tr>"
        f"{summary}</table>{''.join(sections)}"
        "<section id='software'><h2>Software</h2><table>"
        f"{version_rows}</table></section></body></html>"
    )


def render_summary_markdown(parts: Sequence[PartReport], *, scale: str, total_wall_s: float) -> str:
    """The ours-vs-paper rows of every part as one Markdown table (for READMEs, issues)."""
    tables = [rows_markdown(p.rows, part=p.name).splitlines() for p in parts]
    body = tables[0] if tables else rows_markdown([], part="").splitlines()
    for t in tables[1:]:
        body.extend(t[2:])
    lines = [f"Scale {scale}, total wall time {total_wall_s:.0f} s.", "", *body]
    return "\n".join(lines) + "\n"


def write_report(
    path: str | Path, parts: Sequence[PartReport], *, scale: str, total_wall_s: float
) -> None:
    """Write the report page atomically."""
    page = render_report(parts, scale=scale, total_wall_s=total_wall_s)
    atomic_write_bytes(path, page.encode("utf-8"))
    summary = render_summary_markdown(parts, scale=scale, total_wall_s=total_wall_s)
    atomic_write_bytes(Path(path).with_name("summary.md"), summary.encode("utf-8"))

"""Keep a reproduce run's results for the docs: ``docs/results/<part>/``.

``neuromanip reproduce --scale S --out DIR --publish docs/results`` (or ``publish(DIR,
docs/results)`` after a run) writes, for every finished part of DIR, the study results
its ours-vs-paper rows are made from (``PartReport.source``) with where they came from —
the exact command line, the part's configuration hash, the scale, the package version,
the date and the machine — and copies the part's figures beside them. The docs pages and
the README render their tables and figures from these files (``neuromanip.docs_render``),
so no number in them is typed by hand.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from neuromanip.errors import UserError
from neuromanip.runs import atomic_write_json

PUBLISHED = "results.json"
PROVENANCE = "provenance.json"


def cpu_model() -> str:
    """The CPU's model name (what decides whether numbers repeat bit for bit)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def provenance(command: str, scale: str) -> dict[str, Any]:
    """Where a run's numbers come from: command, scale, version, date, machine."""
    return {
        "command": command,
        "scale": scale,
        "neuromanip_version": metadata.version("neuromanip"),
        "written_utc": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {cpu_model()}",
        "python": platform.python_version(),
    }


def publish(run_dir: str | Path, dest: str | Path) -> list[str]:
    """Write ``dest/<part>/results.json`` and ``dest/<part>/figures/`` for every finished
    part of the reproduce run in ``run_dir``; returns the parts published."""
    run, out = Path(run_dir), Path(dest)
    prov_file = run / PROVENANCE
    if not prov_file.is_file():
        raise UserError(f"--publish: {str(run)!r} holds no finished reproduce run")
    prov = json.loads(prov_file.read_text())
    done = []
    for name, digest in prov.get("parts", {}).items():
        part_file = run / name / "part.json"
        if not part_file.is_file():
            continue
        saved = json.loads(part_file.read_text())
        report = saved["report"]
        folder = out / name
        figures = []
        for figure in report["figures"]:
            png = Path(figure["png"])
            if not png.is_file():
                continue
            target = folder / "figures" / png.name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(png, target)
            figures.append({"file": f"figures/{png.name}", "caption": figure["caption"]})
        record = {
            "part": name,
            **{k: v for k, v in prov.items() if k != "parts"},
            "config_hash": digest,
            "config": report["config"],
            "sample_sizes": report["sample_sizes"],
            "wall_s": report["wall_s"],
            "figures": figures,
            "source": report.get("source", {}),
        }
        atomic_write_json(folder / PUBLISHED, record)
        done.append(name)
    return done


def load_published(dest: str | Path, name: str) -> dict[str, Any]:
    """The published record of part ``name`` (``UserError`` when there is none)."""
    path = Path(dest) / name / PUBLISHED
    if not path.is_file():
        raise UserError(f"docs: no published results for {name!r} at {str(path)!r}")
    return dict(json.loads(path.read_text()))

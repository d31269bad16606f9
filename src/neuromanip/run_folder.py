"""The one run folder every study writes: claim, phases, metrics, results.

``RunFolder(out, config, resume=..., force=...)`` claims ``out`` for a run of ``config``:

* a new folder gets ``config.json`` (the resolved configuration), written atomically;
* an existing run is taken only with ``resume`` and the same configuration; a different
  configuration is refused with one line naming the fields that differ;
* a finished run (one with ``results.json``) is never overwritten without ``force``;
  with ``resume`` and the same configuration it is reused.

Phases are cached one JSON file each (``phases/<name>.json``), so an interrupted run
resumes at its first unfinished phase; ``metrics.jsonl`` takes one record a line; and
``write_results`` is the one place results are written, with NaN and infinities as
``null`` (JSON has no NaN).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from neuromanip.config import to_jsonable
from neuromanip.errors import UserError
from neuromanip.runs import append_jsonl, atomic_write_json, read_jsonl

CONFIG_FILE = "config.json"
RESULTS_FILE = "results.json"
METRICS_FILE = "metrics.jsonl"
PHASES_DIR = "phases"

Progress = Callable[[str], None]
"""A study's progress sink: one human-readable line per call."""


def finite(value: Any) -> Any:
    """``value`` as plain JSON with every NaN or infinite float replaced by ``None``."""
    value = to_jsonable(value)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [finite(v) for v in value]
    return value


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out if out or not prefix else {prefix[:-1]: {}}
    return {prefix[:-1]: value}


_NO_DEFAULT = object()


def _defaults_of(config: Any) -> Any:
    """The default of every dataclass field inside ``config`` (JSON form), nested like
    ``to_jsonable(config)``; fields without a default are left out."""
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        out: dict[str, Any] = {}
        for f in dataclasses.fields(config):
            value = getattr(config, f.name)
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                out[f.name] = _defaults_of(value)
            elif f.default is not dataclasses.MISSING:
                out[f.name] = to_jsonable(f.default)
            elif f.default_factory is not dataclasses.MISSING:
                out[f.name] = to_jsonable(f.default_factory())
        return out
    if isinstance(config, Mapping):
        return {str(k): _defaults_of(v) for k, v in config.items()}
    return None


def config_differences(saved: Any, config: Any) -> list[str]:
    """The fields in which a saved config (JSON) differs from ``config`` (dataclasses,
    or mappings of them), less those the saved one predates while ``config`` keeps them
    at their default: a knob added since is no difference."""
    wanted = json.loads(json.dumps(to_jsonable(config), sort_keys=True))
    defaults = _flatten(json.loads(json.dumps(_defaults_of(config))))
    there, now = _flatten(saved), _flatten(wanted)
    return [
        n
        for n in differing_fields(saved, wanted)
        if n in there or n not in now or defaults.get(n, _NO_DEFAULT) != now[n]
    ]


def differing_fields(saved: Any, wanted: Any) -> list[str]:
    """The dotted names of the fields whose values differ between two JSON configs."""
    a, b = _flatten(saved), _flatten(wanted)
    return sorted(k for k in set(a) | set(b) if a.get(k, "<absent>") != b.get(k, "<absent>"))


def describe_fields(names: list[str], saved: Any, wanted: Any, most: int = 4) -> str:
    """``names`` with their values in ``saved`` (there) and ``wanted`` (now), at most
    ``most`` of them."""
    a, b = _flatten(saved), _flatten(wanted)
    shown = [f"{n} ({a.get(n, 'absent')!r} there, {b.get(n, 'absent')!r} now)" for n in names]
    more = f" and {len(names) - most} more" if len(names) > most else ""
    return ", ".join(shown[:most]) + more


class RunFolder:
    """A claimed run folder: ``path``, whether it ``resumed``, phases, metrics, results."""

    def __init__(
        self,
        out: str | Path,
        config: Any,
        *,
        resume: bool = False,
        force: bool = False,
        what: str = "run",
        config_name: str = CONFIG_FILE,
    ) -> None:
        self.path = Path(out)
        self.what = what
        self.config_json: dict[str, Any] = json.loads(
            json.dumps(to_jsonable(config), sort_keys=True)
        )
        self._config = config
        self.resumed = self._claim(resume=resume, force=force, config_name=config_name)

    def _claim(self, *, resume: bool, force: bool, config_name: str) -> bool:
        folder = self.path
        if folder.exists() and not folder.is_dir():
            raise UserError(f"--out: {str(folder)!r} exists and is not a folder")
        config_file = folder / config_name
        if config_file.exists() and force:
            self._clear()
        elif config_file.exists():
            finished = (folder / RESULTS_FILE).exists()
            if not resume:
                state = f"a finished {self.what}" if finished else f"an unfinished {self.what}"
                hint = "--force to overwrite it" if finished else "--resume to continue it"
                raise UserError(
                    f"--out: {str(folder)!r} already holds {state}; pass {hint} or choose "
                    "another folder (nothing was overwritten)"
                )
            try:
                saved = json.loads(config_file.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise UserError(f"--out: {str(config_file)!r} is unreadable ({exc})") from None
            names = config_differences(saved, self._config)
            if names:
                raise UserError(
                    f"--resume: the {self.what} in {str(folder)!r} differs in "
                    f"{describe_fields(names, saved, self.config_json)}; use the same options "
                    "or another --out"
                )
            return True
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_json(config_file, self.config_json)
        return False

    def _clear(self) -> None:
        """Remove what a previous run wrote (only inside a folder that holds a run)."""
        for child in self.path.iterdir():
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child)
            else:
                child.unlink()

    # -- files -----------------------------------------------------------------------
    def file(self, name: str) -> Path:
        """``path / name`` (its parent folder created)."""
        target = self.path / name
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    @property
    def figures(self) -> Path:
        """The figures folder (created)."""
        folder = self.path / "figures"
        folder.mkdir(parents=True, exist_ok=True)
        return folder

    # -- phases ----------------------------------------------------------------------
    def phase_file(self, name: str) -> Path:
        """Where phase ``name`` keeps its JSON result."""
        return self.path / PHASES_DIR / f"{name}.json"

    def has_phase(self, name: str) -> bool:
        """True when phase ``name`` has finished (its result is on disk)."""
        return self.phase_file(name).exists()

    def load_phase(self, name: str) -> dict[str, Any]:
        """The saved result of a finished phase."""
        return dict(json.loads(self.phase_file(name).read_text()))

    def save_phase(self, name: str, result: Mapping[str, Any]) -> dict[str, Any]:
        """Write phase ``name``'s result (NaN as null), atomically; returns what was written."""
        clean = finite(result)
        atomic_write_json(self.phase_file(name), clean)
        return dict(clean)

    def phase(self, name: str, compute: Callable[[], Mapping[str, Any]]) -> dict[str, Any]:
        """Phase ``name``'s result: loaded when finished before, else computed and saved."""
        if self.has_phase(name):
            return self.load_phase(name)
        return self.save_phase(name, compute())

    # -- metrics and results ---------------------------------------------------------
    def metric(self, record: Mapping[str, Any]) -> None:
        """Append one record to ``metrics.jsonl`` (NaN as null)."""
        append_jsonl(self.path / METRICS_FILE, finite(dict(record)))

    def metrics(self) -> list[dict[str, Any]]:
        """The metrics records written so far."""
        return read_jsonl(self.path / METRICS_FILE)

    @property
    def finished(self) -> bool:
        """True when the results have been written."""
        return (self.path / RESULTS_FILE).exists()

    def results(self) -> dict[str, Any]:
        """The written results."""
        return dict(json.loads((self.path / RESULTS_FILE).read_text()))

    def write_results(self, results: Mapping[str, Any]) -> dict[str, Any]:
        """Write ``results.json`` (NaN and infinities as null), atomically; returns what
        was written, so callers hand on exactly the file's numbers."""
        clean = finite(dict(results))
        atomic_write_json(self.path / RESULTS_FILE, clean)
        return dict(clean)

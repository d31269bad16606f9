"""Compare two ``reproduce --scale smoke`` folders: every number of every results.json.

``python tests/smoke_compare.py BEFORE AFTER`` prints each differing key (timings and
other wall-clock measurements excepted) and exits 1 when any differ. The test
``test_smoke_snapshot.py`` runs the same comparison against the committed snapshot.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path
from typing import Any

# Keys measured on the wall clock (or from it): they differ between any two runs.
TIMED = re.compile(
    r"(wall|_s$|_s_|seconds|per_s|_hz|latency|_ms|fps|speed|throughput|elapsed|real_time|"
    r"steps_per|per_second|duration|time)"
)

# The tele loop runs against the wall clock (states arrive when they arrive), and the
# load average is the machine's: neither repeats between two runs on one machine.
REAL_TIME = re.compile(r"(^tele/|^results\.json:tele_|load_average)")


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """Nested JSON as dotted keys."""
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(flatten(v, f"{prefix}{k}."))
        return out
    if isinstance(value, list):
        out = {}
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}{i}."))
        return out
    return {prefix[:-1]: value}


def results_of(folder: Path) -> dict[str, Any]:
    """Every results.json below ``folder``, flattened, keyed by relative path."""
    out = {}
    for path in sorted(folder.rglob("results.json")):
        rel = path.relative_to(folder).as_posix()
        for key, value in flatten(json.loads(path.read_text())).items():
            out[f"{rel}:{key}"] = value
    return out


def same(a: Any, b: Any, rel: float) -> bool:
    """Equal, with floats within ``rel`` (NaN and None count as the same missing value)."""
    if a is None or b is None or (isinstance(a, float) and math.isnan(a)):
        missing = {None} if a is None else set()
        return (a is None or (isinstance(a, float) and math.isnan(a))) == (
            b is None or (isinstance(b, float) and math.isnan(b))
        ) or bool(missing and b is None)
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        return math.isclose(a, b, rel_tol=rel, abs_tol=1e-12)
    return bool(a == b)


def differences(before: dict[str, Any], after: dict[str, Any], rel: float = 1e-9) -> list[str]:
    """The keys (timings excepted) whose values differ, are missing or are new."""
    out = []
    for key in sorted(set(before) | set(after)):
        if TIMED.search(key.split(":", 1)[1]) or REAL_TIME.search(key):
            continue
        if key not in after:
            out.append(f"missing after: {key} = {before[key]!r}")
        elif key not in before:
            out.append(f"new after: {key} = {after[key]!r}")
        elif not same(before[key], after[key], rel):
            out.append(f"differs: {key}: {before[key]!r} -> {after[key]!r}")
    return out


if __name__ == "__main__":
    diffs = differences(results_of(Path(sys.argv[1])), results_of(Path(sys.argv[2])))
    print("\n".join(diffs) or "same numbers")
    sys.exit(1 if diffs else 0)

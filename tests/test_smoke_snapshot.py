"""The reshaped study layer gives the numbers the old one gave.

``tests/data/smoke_snapshot`` holds every results.json of ``neuromanip reproduce --scale
smoke`` run on main before the studies became packages (3f7884a). Simulation and
training are deterministic on one machine, not across CPUs (floating point differs), so
the comparison is exact (relative 1e-9) on the kind of machine that made the snapshot and
is skipped elsewhere; wall-clock measurements and the real-time tele loop are excepted.
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

import numpy as np
import pytest
import torch

from neuromanip.cli import main
from smoke_compare import differences, results_of

SNAPSHOT = Path(__file__).parent / "data" / "smoke_snapshot"


def _cpu_model() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor()


@pytest.mark.slow
def test_smoke_results_are_the_snapshot(tmp_path: Path) -> None:
    made = json.loads((SNAPSHOT / "MACHINE.json").read_text())
    here = {"cpu_model": _cpu_model(), "numpy": np.__version__, "torch": torch.__version__}
    if any(made[k] != v for k, v in here.items()):
        pytest.skip(f"snapshot made on {made}, this machine is {here}")
    with pytest.raises(SystemExit) as done:
        main(["reproduce", "--scale", "smoke", "--out", str(tmp_path / "run")])
    assert done.value.code in (0, None)
    diffs = differences(results_of(SNAPSHOT), results_of(tmp_path / "run"))
    assert not diffs, "\n".join(diffs[:40])

"""`neuromanip reproduce`: report page (checked in headless Chromium), resume, executors,
and the smoke-scale numbers against the snapshot taken before the study layer was
reshaped."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
from matplotlib.image import imread
from typer.testing import CliRunner

from neuromanip.cli import app
from neuromanip.executors import LocalExecutor, RayExecutor, make_executor
from neuromanip.publish import cpu_model
from neuromanip.reproduce import PARTS, _critical_path_s, parse_only, reproduce
from neuromanip.runs import load_checkpoint
from neuromanip.studies.reach import part as reach_part
from smoke_compare import differences, results_of

SNAPSHOT = Path(__file__).parent / "data" / "smoke_snapshot"

CHROMIUM = shutil.which("chromium")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("rep")
    result = CliRunner().invoke(
        app, ["reproduce", "--scale", "smoke", "--out", str(out), "--workers", "1"]
    )
    assert result.exit_code == 0, result.output
    return out


SMOKE_PARTS = parse_only(None, "smoke")


def figure_count(out: Path) -> int:
    """Figures the parts' saved reports list (each must be embedded in the page)."""
    saved = [json.loads((out / n / "part.json").read_text()) for n in SMOKE_PARTS]
    return sum(len(s["report"]["figures"]) for s in saved)


def test_smoke_numbers_are_the_snapshot(smoke_run: Path) -> None:
    """Every results.json number of the smoke run equals the one written before the
    studies became packages (tests/data/smoke_snapshot, main 3f7884a), wall-clock
    measurements and the real-time tele loop excepted. Simulation and training are
    deterministic on one machine, not across CPUs, so the exact comparison runs on the
    kind of machine that made the snapshot and is skipped elsewhere."""
    made = json.loads((SNAPSHOT / "MACHINE.json").read_text())
    here = {"cpu_model": cpu_model(), "numpy": np.__version__, "torch": torch.__version__}
    if any(made[k] != v for k, v in here.items()):
        pytest.skip(f"snapshot made with {made}; here {here}")
    diffs = differences(results_of(SNAPSHOT), results_of(smoke_run))
    assert not diffs, "\n".join(diffs[:40])


def test_every_part_has_a_smoke_scale() -> None:
    assert list(PARTS) == SMOKE_PARTS


def test_report_and_merged_results_are_written(smoke_run: Path) -> None:
    page = (smoke_run / "report.html").read_text()
    for name in [*SMOKE_PARTS, "software"]:
        assert f"<section id='{name}'>" in page
    assert figure_count(smoke_run) >= 2 * len(SMOKE_PARTS)  # every part shows figures
    assert page.count("data:image/png;base64,") == figure_count(smoke_run)
    assert "http://" not in page and "https://" not in page  # self-contained
    merged = json.loads((smoke_run / "results.json").read_text())
    assert {"reach_n2_validated_fraction", "reach_n3_wall_s", "total_wall_s"} <= set(merged)
    assert {f"{name}_wall_s" for name in SMOKE_PARTS} <= set(merged)
    saved = [json.loads((smoke_run / n / "part.json").read_text()) for n in SMOKE_PARTS]
    table = [ln for ln in (smoke_run / "summary.md").read_text().splitlines() if ln[:2] == "| "]
    assert len(table) == 1 + sum(len(s["report"]["rows"]) for s in saved)  # header + rows


def test_rerun_reuses_the_finished_part(smoke_run: Path) -> None:
    log: list[str] = []
    reproduce(smoke_run, scale="smoke", only=None, executor=LocalExecutor(1), log=log.append)
    assert [f"{name}: reused finished part" for name in SMOKE_PARTS] == log[1:]


def test_bad_options_are_one_line(tmp_path: Path) -> None:
    runner = CliRunner()
    for args, message in (
        (["--scale", "huge"], "Invalid value for '--scale': Value error, 'huge' is not one of"),
        (["--only", "reach,dance"], "--only: 'dance'"),
        (["--executor", "slurm"], "--executor: 'slurm'"),
    ):
        result = runner.invoke(app, ["reproduce", "--out", str(tmp_path), *args])
        assert result.exit_code == 2 and message in result.output, result.output
        assert "Traceback" not in result.output
        assert len([line for line in result.output.splitlines() if message in line]) == 1


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_report_renders_in_headless_chromium(smoke_run: Path, tmp_path: Path) -> None:
    url = (smoke_run / "report.html").as_uri()
    profile = ["--user-data-dir=" + str(tmp_path / "profile")]
    dom = subprocess.run(
        [CHROMIUM, *FLAGS, *profile, "--virtual-time-budget=3000", "--dump-dom", url],
        capture_output=True,
        text=True,
        timeout=120,
    ).stdout
    assert 'data-images-ok="yes"' in dom
    assert f'data-images="{figure_count(smoke_run)}"' in dom
    for section in [*SMOKE_PARTS, "software"]:
        assert f'id="{section}"' in dom
    shot = tmp_path / "shot.png"
    subprocess.run(
        [CHROMIUM, *FLAGS, *profile, "--window-size=1200,2000", f"--screenshot={shot}", url],
        capture_output=True,
        timeout=120,
    )
    pixels = imread(shot)[..., :3]
    assert pixels.std() > 0.05  # not blank: text, tables and figures drew
    dark = (pixels.mean(axis=-1) < 0.5).mean()
    assert 0.005 < dark < 0.5


def test_local_and_ray_executors_give_identical_results(tmp_path: Path) -> None:
    smoke = reach_part.SCALES["smoke"]
    pieces = [
        {
            "n_joints": n,
            "width": smoke["width"],
            "networks": 1,
            "seed": 3,
            "out_dir": str(tmp_path / name / f"n{n}"),
            "transfer_episodes": 0,
            "arm_overrides": smoke["arm"],
            "dqn_overrides": smoke["dqn"],
        }
        for name in ("local", "ray")
        for n in (2, 3)
    ]
    local = LocalExecutor(2).map(reach_part.train_piece, pieces[:2])
    ray_executor = make_executor("ray", workers=2)
    assert isinstance(ray_executor, RayExecutor)
    try:
        remote = ray_executor.map(reach_part.train_piece, pieces[2:])
    finally:
        ray_executor.close()
    for a, b in zip(local, remote, strict=True):
        a.pop("wall_s"), b.pop("wall_s")
        assert a == b
    for n in (2, 3):
        wa, _ = load_checkpoint(tmp_path / "local" / f"n{n}" / "policies" / "net0.safetensors")
        wb, _ = load_checkpoint(tmp_path / "ray" / f"n{n}" / "policies" / "net0.safetensors")
        assert wa.keys() == wb.keys()
        assert all(torch.equal(wa[k], wb[k]) for k in wa)


def test_critical_path_priorities_follow_the_parts_that_wait() -> None:
    est = {n: PARTS[n].estimates_s["quick"] for n in PARTS}
    tail = _critical_path_s(list(PARTS), "quick")
    # prune and project wait on reach: reach's priority is its own estimate plus the longer.
    assert tail["reach"] == est["reach"] + max(est["prune"], est["project"])
    assert tail["prune"] == est["prune"] and tail["grasp"] == est["grasp"]
    assert max(tail, key=tail.__getitem__) == "reach"
    assert _critical_path_s(["grasp", "sma"], "quick") == {"grasp": est["grasp"], "sma": est["sma"]}


def test_reuse_is_decided_by_the_resolved_configuration(tmp_path: Path) -> None:
    """A finished part is reused only under the same resolved configuration: nested
    defaults (here DQNConfig's) are part of the digest, a part's digest covers the parts
    it needs, and a part.json saved under the old name-and-scale digest is rerun."""
    from neuromanip.config import config_hash
    from neuromanip.reproduce import _load_part, part_digest

    assert all(part.configure is not None for part in PARTS.values())
    reach = PARTS["reach"].configure("smoke")  # type: ignore[misc]
    assert reach["arms"]["2"]["dqn"]["confirm_pass"] is True
    assert reach["arms"]["2"]["dqn"]["device"] == "cpu"
    assert PARTS["prune"].configure("smoke")["prune"]["refit"] is True  # type: ignore[misc]
    assert part_digest("reach", "smoke") != part_digest("reach", "quick")
    old = config_hash({"part": "reach", "scale": "smoke"})
    assert part_digest("reach", "smoke") != old
    stale = tmp_path / "part.json"
    stale.write_text(json.dumps({"hash": old, "report": {}}))
    assert _load_part(stale, part_digest("reach", "smoke")) is None

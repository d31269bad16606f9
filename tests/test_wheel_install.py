"""The package installs and runs without the source tree: the wheel is built from a copy
of the checkout, installed into a fresh virtual environment (its dependencies resolved by
pip from the wheel's metadata, torch held at the build the tests run on, which pip takes
from a local wheel directory (``PIP_FIND_LINKS``) where there is one), and
``neuromanip reproduce --scale smoke`` runs from it in a folder outside the checkout.
The wheel carries ``py.typed`` and the MJCF assets, its version is the one in
``neuromanip/__init__.py`` (the only place it is written), ``import neuromanip`` loads
nothing heavy, and each extra (``viewer``, ``ray``, ``sb3``) resolves on top of the
installed package without replacing any package of the numerical stack it installed
(``pip install --dry-run``; another version of a small helper, such as ``[viewer]``'s viser
holding rich < 15 and websockets < 17, is reported as a warning).

Slow (minutes: pip installs the dependencies, then the smoke run) and it needs the package
index the machine uses for ``pip install`` (or a local one)."""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import tomllib
import warnings
import zipfile
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
EXTRAS = ("viewer", "ray", "sb3")
HEAVY = ("torch", "numpy", "scipy", "matplotlib", "mujoco", "gymnasium", "numba", "cv2")
# what the numbers depend on: an extra must not change their versions
STACK = {
    "torch", "numpy", "scipy", "mujoco", "gymnasium", "numba", "llvmlite", "matplotlib",
    "opencv-python-headless", "safetensors", "neuromanip",
}  # fmt: skip


def source_version() -> str:
    """``__version__`` as written in ``src/neuromanip/__init__.py`` (read, not imported)."""
    tree = ast.parse((REPO / "src" / "neuromanip" / "__init__.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__version__" for t in node.targets
        ):
            assert isinstance(node.value, ast.Constant)
            return str(node.value.value)
    raise AssertionError("no __version__ in src/neuromanip/__init__.py")


def clean_env(**extra: str) -> dict[str, str]:
    """This environment without anything that would put the checkout or the test venv on
    the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(PYTHONNOUSERSITE="1", PYTHONDONTWRITEBYTECODE="1", **extra)
    return env


def sh(*args: str | Path, cwd: Path, timeout_s: float, **extra: str) -> str:
    """Run a command; its output, or a failure showing the end of it."""
    done = subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env=clean_env(**extra),
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )
    assert done.returncode == 0, f"{args}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


def copy_checkout(dest: Path) -> Path:
    """The files a fresh clone of this working tree would have (tracked and not ignored)."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        check=True,
    ).stdout.split(b"\0")
    for name in filter(None, (n.decode() for n in listed)):
        source = REPO / name
        if source.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)
    return dest


def test_pyproject_takes_its_version_from_the_package() -> None:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    dynamic = project["tool"]["setuptools"]["dynamic"]["version"]
    assert dynamic == {"attr": "neuromanip.__version__"}
    assert (REPO / "src" / "neuromanip" / "py.typed").is_file()
    assert set(EXTRAS) <= set(project["project"]["optional-dependencies"])
    import neuromanip

    assert neuromanip.__version__ == source_version()


@pytest.mark.slow
def test_wheel_installs_and_reproduces_outside_the_checkout(tmp_path: Path) -> None:
    import torch

    from neuromanip.reproduce import parse_only

    version = source_version()
    # ---------------------------------------------------------------- build
    source = copy_checkout(tmp_path / "checkout")
    wheels = tmp_path / "wheels"
    pip = (sys.executable, "-m", "pip")
    sh(*pip, "wheel", "--no-deps", "-q", "-w", wheels, source, cwd=tmp_path, timeout_s=600)
    (wheel,) = wheels.glob("neuromanip-*.whl")
    assert wheel.name == f"neuromanip-{version}-py3-none-any.whl"
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        info = f"neuromanip-{version}.dist-info"
        metadata = archive.read(f"{info}/METADATA").decode()
        entry_points = archive.read(f"{info}/entry_points.txt").decode()
    assert "neuromanip/py.typed" in names
    assert any(n.startswith("neuromanip/sim/assets/") and n.endswith(".xml") for n in names)
    assert not any(n.startswith(("tests/", "benchmarks/", "docs/")) for n in names)
    assert f"\nVersion: {version}\n" in metadata
    for extra in EXTRAS:
        assert f"\nProvides-Extra: {extra}\n" in metadata
    assert "neuromanip = neuromanip.cli:main" in entry_points
    # ---------------------------------------------------------------- install
    venv = tmp_path / "venv"
    base_python = getattr(sys, "_base_executable", sys.executable)
    sh(base_python, "-m", "venv", venv, cwd=tmp_path, timeout_s=300)
    python, neuromanip_cmd = venv / "bin" / "python", venv / "bin" / "neuromanip"
    constraints = tmp_path / "constraints.txt"
    constraints.write_text(f"torch=={torch.__version__}\n")  # the build tested here
    try:
        sh(python, "-m", "pip", "install", "-q", "-c", constraints, wheel,
           cwd=tmp_path, timeout_s=1800)  # fmt: skip
        probe = (
            "import importlib.metadata as m, json, sys, neuromanip; "
            "print(json.dumps({'file': neuromanip.__file__, 'version': neuromanip.__version__,"
            " 'dist': m.version('neuromanip'), 'path': sys.path,"
            f" 'heavy': [n for n in {HEAVY!r} if n in sys.modules]}}))"
        )
        seen = json.loads(sh(python, "-c", probe, cwd=tmp_path, timeout_s=120))
        assert Path(seen["file"]).is_relative_to(venv), seen["file"]
        assert not any(p and Path(p).resolve().is_relative_to(REPO) for p in seen["path"])
        assert seen["version"] == seen["dist"] == version
        assert seen["heavy"] == []  # import neuromanip stays light
        # ------------------------------------------------------------ run from it
        out = tmp_path / "smoke"
        sh(neuromanip_cmd, "reproduce", "--scale", "smoke", "--out", out,
           cwd=tmp_path, timeout_s=1800, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))  # fmt: skip
        results = json.loads((out / "results.json").read_text())
        html = (out / "report.html").read_text()
        assert results["scale"] == "smoke" and "<html" in html[:1000].lower()
        for part in parse_only(None, "smoke"):  # every part ran and is in the report
            assert (out / part / "part.json").is_file(), part
            assert f"{part}_wall_s" in results, part
        # ------------------------------------------------------------ the extras
        installed = {
            d["name"].lower()
            for d in json.loads(
                sh(python, "-m", "pip", "list", "--format", "json", cwd=tmp_path, timeout_s=120)
            )
        }
        for extra in EXTRAS:
            report = tmp_path / f"{extra}.json"
            sh(python, "-m", "pip", "install", "-q", "--dry-run", "--report", report,
               "-c", constraints, f"{wheel}[{extra}]", cwd=tmp_path, timeout_s=900)  # fmt: skip
            planned: list[dict[str, Any]] = json.loads(report.read_text())["install"]
            names = {p["metadata"]["name"].lower() for p in planned}
            replaced = (names & installed) - {"neuromanip"}  # the wheel itself is there
            assert not replaced & STACK, f"[{extra}] would replace {sorted(replaced & STACK)}"
            assert names - installed, f"[{extra}] installs nothing"
            if replaced:
                message = f"[{extra}] installs other versions of {sorted(replaced)}"
                warnings.warn(message, stacklevel=1)
    finally:
        shutil.rmtree(venv, ignore_errors=True)  # ~2 GB

"""The public API a user can find: every package names its objects in ``__all__`` and
every name listed imports; the command line starts without the heavy libraries."""

from __future__ import annotations

import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import neuromanip

ROOT = Path(neuromanip.__file__).parent
PACKAGES = sorted(
    ".".join(("neuromanip", *p.parent.relative_to(ROOT).parts)) for p in ROOT.rglob("__init__.py")
)
HEAVY = ("torch", "scipy", "matplotlib", "mujoco", "numba", "cv2", "gymnasium", "viser")


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_lists_names_that_import(package: str) -> None:
    module = importlib.import_module(package)
    names = getattr(module, "__all__", None)
    assert names, f"{package} has no __all__"
    for name in names:
        assert getattr(module, name) is not None, f"{package}.{name}"


@pytest.mark.parametrize(
    ("package", "expected"),
    [
        ("neuromanip.envs", {"ReachPlanarEnv", "ReachPlanarMuJoCoEnv", "GraspEnv"}),
        ("neuromanip.rl", {"save_policy", "load_policy"}),
        (
            "neuromanip.studies",
            {"reach", "prune", "project", "grasp", "sma", "camera", "tele", "SMAStudyConfig"},
        ),
    ],
)
def test_the_named_objects_are_public(package: str, expected: set[str]) -> None:
    assert expected <= set(importlib.import_module(package).__all__)


STUDY_CONFIGS = {
    "reach": "ReachStudyConfig",
    "prune": "PruneConfig",
    "project": "ProjectConfig",
    "grasp": "GraspStudyConfig",
    "sma": "SMAStudyConfig",
    "camera": "CameraStudyConfig",
    "tele": "TeleStudyConfig",
}


@pytest.mark.parametrize("name", list(STUDY_CONFIGS))
def test_every_study_has_the_one_shape(name: str) -> None:
    """A config with the three scales, ``run(config, out, *, resume, progress)``, claims,
    and a part declaration that reproduce can run at every scale."""
    study = importlib.import_module(f"neuromanip.studies.{name}")
    config_cls = getattr(study, STUDY_CONFIGS[name])
    for scale in ("smoke", "quick", "paper"):
        assert isinstance(getattr(config_cls, scale)(), config_cls)
    params = inspect.signature(study.run).parameters
    assert list(params)[:2] == ["config", "out"]
    assert params["resume"].kind is inspect.Parameter.KEYWORD_ONLY
    assert params["resume"].default is False
    assert params["progress"].kind is inspect.Parameter.KEYWORD_ONLY
    assert params["progress"].default is None
    part = importlib.import_module(f"neuromanip.studies.{name}.part").PART
    assert part.name == name and part.runner is not None
    assert set(part.estimates_s) == {"smoke", "quick", "paper"}
    assert importlib.import_module(f"neuromanip.studies.{name}.claims").CLAIMS is not None


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys; print(' '.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(out.stdout.split())


def test_importing_the_package_loads_nothing_heavy() -> None:
    loaded = _modules_after("import neuromanip")
    assert not {m for m in loaded if m.split(".")[0] in HEAVY}


@pytest.mark.parametrize(
    "argv",
    [["--help"], ["sma", "--help"], ["grasp", "--help"], ["reach", "train", "--help"],
     ["reproduce", "--help"], ["camera", "--help"], ["tele", "--help"]],
)  # fmt: skip
def test_help_loads_no_heavy_library(argv: list[str]) -> None:
    code = (
        "import sys\nfrom neuromanip.cli import main\n"
        f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass"
    )
    loaded = _modules_after(code)
    heavy = sorted({m.split(".")[0] for m in loaded} & set(HEAVY))
    assert not heavy, f"neuromanip {' '.join(argv)} imported {heavy}"


@pytest.mark.parametrize(
    "imports",
    ["import neuromanip", "import gymnasium, neuromanip", "import neuromanip.envs",
     "import neuromanip.envs.reach", "from neuromanip.envs import GraspEnv"],
)  # fmt: skip
def test_envs_are_registered_whatever_is_imported_first(imports: str) -> None:
    loaded = _modules_after(
        f"{imports}\nimport gymnasium as gym\n"
        "assert 'neuromanip/ReachPlanar-v0' in gym.registry\n"
        "assert 'neuromanip/Grasp-v0' in gym.registry\n"
        "gym.make('neuromanip/ReachPlanar-v0').reset(seed=0)"
    )
    assert "neuromanip.envs.reach" in loaded

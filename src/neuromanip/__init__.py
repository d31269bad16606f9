"""neuromanip: neural-network learning and control of robot hands and arms.

Importing the package registers its Gymnasium environments (``neuromanip/…`` ids): at
once when Gymnasium is already imported, else the moment it is (so the ``neuromanip``
command, which never needs Gymnasium for ``--help``, starts without its 0.3 s). The
subpackages load on first use: ``neuromanip.envs``, ``sim``, ``nets``, ``rl``,
``analysis``, ``control``, ``vision``, ``tele``, ``studies``.
"""

from types import ModuleType

import lazy_loader as lazy

from neuromanip._after_import import after_import

__version__ = "0.1.0"  # the one place the version is written (pyproject.toml reads it)


def _register_envs(_gymnasium: ModuleType) -> None:
    from neuromanip.envs.registry import register_envs

    register_envs()


after_import("gymnasium", _register_envs)

__getattr__, __dir__, _lazy_all = lazy.attach(
    __name__,
    submodules=["analysis", "control", "envs", "nets", "rl", "sim", "studies", "tele", "vision"],
)
__all__ = ["__version__", *_lazy_all]

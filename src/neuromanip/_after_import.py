"""Run a function once a module has been imported (a post-import hook).

``import neuromanip`` registers the Gymnasium environments, but importing Gymnasium costs
about 0.3 s and every ``neuromanip`` command (``--help`` too) imports the package first.
So the registration waits for Gymnasium: if it is already imported it runs at once,
otherwise a finder on ``sys.meta_path`` runs it right after Gymnasium's own import ends,
before ``import gymnasium`` returns to its caller. wrapt's
``register_post_import_hook`` does the same but imports asyncio on the way (+90 ms
measured on the CLI's start), hence these few lines.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any

__all__ = ["after_import"]


class _Finder:
    """A ``sys.meta_path`` finder (duck-typed: ``importlib.abc`` alone costs 50 ms to
    import) that finds nothing itself; it wraps the real loader of one module to call
    the hook after it."""

    def __init__(self, name: str, hook: Callable[[ModuleType], None]) -> None:
        self.name = name
        self.hook = hook

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        """The module's own spec with a loader that calls the hook after executing it."""
        if fullname != self.name:
            return None
        sys.meta_path.remove(self)  # once; and so the real finders answer below
        spec = importlib.util.find_spec(fullname)  # the finders after this one
        if spec is None or spec.loader is None:
            return spec
        loader: Any = spec.loader
        exec_module = loader.exec_module
        hook = self.hook

        def exec_then_hook(module: ModuleType) -> None:
            exec_module(module)
            hook(module)

        loader.exec_module = exec_then_hook
        return spec


def after_import(name: str, hook: Callable[[ModuleType], None]) -> None:
    """Call ``hook(module)`` once the top-level module ``name`` is imported (at once when
    it already is)."""
    if name in sys.modules:
        hook(sys.modules[name])
        return
    sys.meta_path.insert(0, _Finder(name, hook))

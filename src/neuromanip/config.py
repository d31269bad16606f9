"""Typed, frozen configuration dataclasses: documented fields, checked overrides, scales.

Every component's configuration is a frozen dataclass whose fields are declared with
``knob(default, "help text with unit", range=(low, high), choices=(...))``. The field
declares its own check: ``Knobs.__post_init__`` (or ``check_knobs(self)``) enforces every
declared range and choice (and the values of a ``Literal[...]`` annotation) with one
line naming the field, the value and what is allowed; the CLI reads the same help text,
so ``--help`` explains every knob and lists what it allows, and ``with_overrides``
rejects unknown names by listing the valid ones.

A study's configuration offers the three named scales of ``Scale`` as constructors
(``Config.smoke()``, ``.quick()``, ``.paper()``); ``at_scale`` picks one by name.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import typing
from collections.abc import Iterable, Mapping
from pathlib import PurePath
from typing import Any, Literal, TypeVar

from neuromanip.errors import UserError

T = TypeVar("T")

Scale = Literal["smoke", "quick", "paper"]
SCALES: tuple[str, ...] = typing.get_args(Scale)
"""smoke: seconds, every code path, not a result; quick: minutes on 2 cores; paper: the
papers' sizes."""


def knob(
    default: Any,
    doc: str,
    *,
    range: tuple[float, float] | None = None,
    choices: Iterable[Any] | None = None,
) -> Any:
    """A dataclass field with a default, a one-line help text (with its unit) and,
    optionally, its allowed ``range`` (inclusive; every element of a tuple value) or
    ``choices``; ``check_knobs`` enforces them."""
    if isinstance(default, list | dict | set):
        raise TypeError("use a tuple or a frozen value as a knob default")
    metadata: dict[str, Any] = {"doc": doc}
    if range is not None:
        metadata["range"] = (range[0], range[1])
    if choices is not None:
        metadata["choices"] = tuple(choices)
    return dataclasses.field(default=default, metadata=metadata)


@functools.cache
def _literal_choices(cls: type) -> dict[str, tuple[Any, ...]]:
    """Per field of ``cls`` annotated ``Literal[...]``, its allowed values."""
    try:
        hints = typing.get_type_hints(cls)
    except (NameError, TypeError):
        return {}
    out = {}
    for name, hint in hints.items():
        if typing.get_origin(hint) is Literal:
            out[name] = typing.get_args(hint)
    return out


def allowed(
    cls: type, field: dataclasses.Field[Any]
) -> tuple[tuple[float, float] | None, tuple[Any, ...] | None]:
    """The declared range and choices of ``field`` of config class ``cls``."""
    choices = field.metadata.get("choices") or _literal_choices(cls).get(field.name)
    return field.metadata.get("range"), choices


def check_knobs(config: Any) -> None:
    """Raise ``UserError`` for the first field of ``config`` outside its declared range or
    choices (``None`` passes where the field's default is ``None``)."""
    cls = type(config)
    owner = cls.__name__
    for field in dataclasses.fields(config):
        bounds, choices = allowed(cls, field)
        if bounds is None and choices is None:
            continue
        value = getattr(config, field.name)
        if value is None and field.default is None:
            continue
        if choices is not None:
            check_choice(owner, field.name, value, choices)
        if bounds is not None:
            values = value if isinstance(value, tuple | list) else (value,)
            for v in values:
                check_range(owner, field.name, v, bounds[0], bounds[1])


class Knobs:
    """Base of a config dataclass whose fields declare their checks with ``knob``.

    ``__post_init__`` runs ``check_knobs`` and then ``check()``, where a class states the
    rules that tie several fields together (a subclass that needs its own
    ``__post_init__`` calls ``super().__post_init__()``).
    """

    def __post_init__(self) -> None:
        check_knobs(self)
        self.check()

    def check(self) -> None:
        """Rules across fields (none by default); raise ``UserError``."""


def doc_of(cls: type, name: str) -> str:
    """The help text of field ``name`` of config class ``cls``, with what it allows."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            text = str(f.metadata.get("doc", ""))
            bounds, choices = allowed(cls, f)
            if choices is not None:
                text += f" (one of: {', '.join(str(c) for c in choices)})"
            elif bounds is not None:
                text += f" (range {bounds[0]:g}..{bounds[1]:g})"
            return text
    raise KeyError(name)


def with_overrides(config: T, **overrides: Any) -> T:
    """Return a copy of ``config`` with ``overrides``; unknown names raise ``UserError``."""
    names = [f.name for f in dataclasses.fields(config)]  # type: ignore[arg-type]
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise UserError(
            f"{type(config).__name__}: unknown option(s) {', '.join(unknown)}; "
            f"valid options are {', '.join(names)}"
        )
    return dataclasses.replace(config, **overrides)  # type: ignore[type-var]


def at_scale(cls: type[T], scale: str, **overrides: Any) -> T:
    """``cls.smoke()``, ``cls.quick()`` or ``cls.paper()`` by name, with ``overrides``."""
    check_choice("--scale", "scale", scale, SCALES)
    config: T = getattr(cls, scale)()
    return with_overrides(config, **overrides) if overrides else config


def config_hash(config: Any) -> str:
    """A short stable hash of a config's JSON form (used to reuse finished runs)."""
    text = json.dumps(to_jsonable(config), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def to_jsonable(value: Any) -> Any:
    """Convert dataclasses, paths, tuples and numpy/torch scalars to plain JSON values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, PurePath):
        return str(value)
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", 1) == 0:
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def check_range(owner: str, name: str, value: float, low: float, high: float) -> None:
    """Raise ``UserError`` unless ``low <= value <= high``."""
    if not (low <= value <= high):
        raise UserError(f"{owner}: {name}={value!r} is outside the allowed range [{low}, {high}]")


def check_choice(owner: str, name: str, value: Any, allowed: Iterable[Any]) -> None:
    """Raise ``UserError`` unless ``value`` is one of ``allowed`` (owner, field, value, allowed)."""
    allowed = tuple(allowed)
    if value not in allowed:
        listed = ", ".join(repr(a) for a in allowed)
        raise UserError(f"{owner}: {name}={value!r} is not allowed; choose one of {listed}")

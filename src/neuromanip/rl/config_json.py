"""Config dataclasses back from their JSON form (a checkpoint's metadata, a run folder's
``config.json``): JSON lists become tuples and nested configs their dataclasses again."""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from neuromanip.errors import UserError

T = TypeVar("T")


def _tuples(value: Any) -> Any:
    """JSON lists (at any depth) as tuples, the form frozen configs hold."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    return value


def _default(field: dataclasses.Field[Any]) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return None


def config_from_json(cls: type[T], data: Any, *, source: str) -> T:
    """``cls(**data)`` with nested configs and tuples restored; ``UserError`` naming
    ``source`` for a missing table, an unknown field or a value ``cls`` refuses."""
    if not isinstance(data, dict):
        raise UserError(f"{source}: holds no {cls.__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise UserError(f"{source}: unknown {cls.__name__} field(s) {', '.join(unknown)}")
    values: dict[str, Any] = {}
    for name, value in data.items():
        default = _default(fields[name])
        if dataclasses.is_dataclass(default) and isinstance(value, dict):
            values[name] = config_from_json(type(default), value, source=source)
        else:
            values[name] = _tuples(value)
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise UserError(f"{source}: {cls.__name__} refused ({exc})") from None

"""What every ``neuromanip`` command shares: one-line user errors, ``--set`` overrides,
the scale option and a progress printer. Imports nothing heavy."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import StrEnum
from typing import Any

import typer

from neuromanip.config import with_overrides
from neuromanip.errors import UserError


class ScaleChoice(StrEnum):
    """The one scale vocabulary of every study command and of ``reproduce``."""

    smoke = "smoke"
    quick = "quick"
    paper = "paper"


SCALE_HELP = "smoke (seconds, not a result), quick (minutes) or paper (the paper's sizes)"


def command_app(**options: Any) -> typer.Typer:
    """A command module's Typer app, set up as every ``neuromanip`` command is: plain
    click help and errors (no rich panels: a usage error is one ``Error:`` line, and the
    help draws without loading rich's renderer), no completion install, no pretty
    tracebacks."""
    return typer.Typer(
        add_completion=False, pretty_exceptions_enable=False, rich_markup_mode=None, **options
    )


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn ``UserError`` into one line on stderr and exit status 2."""
    try:
        yield
    except UserError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def parse_sets(pairs: list[str], *configs: Any) -> list[Any]:
    """Apply ``KEY=VALUE`` overrides to whichever config has field KEY."""
    out = list(configs)
    valid = [f.name for c in configs for f in dataclasses.fields(c)]
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep:
            raise UserError(f"--set: {pair!r} is not KEY=VALUE")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        for i, config in enumerate(out):
            if key in {f.name for f in dataclasses.fields(config)}:
                out[i] = with_overrides(config, **{key: value})
                break
        else:
            raise UserError(f"--set: unknown key {key!r}; valid keys are {', '.join(valid)}")
    return out


def progress_printer(quiet: bool) -> Callable[[str], None] | None:
    """A study's progress sink printing to stderr, or None with ``quiet``."""
    if quiet:
        return None
    return lambda message: typer.echo(message, err=True)

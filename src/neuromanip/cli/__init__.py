"""The ``neuromanip`` command.

A lazy command group: ``neuromanip --help`` lists the commands from the table below
without importing any of them, and a command's module (and with it its study, torch,
SciPy or matplotlib) is imported only when that command runs or shows its help. User
mistakes (``UserError``) are printed as one line naming the option, the value and what
is allowed, with exit status 2 and no traceback.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup

__all__ = ["COMMANDS", "LazyGroup", "app", "main"]

#: command name -> (module defining ``app``, one-line help shown by ``neuromanip --help``)
COMMANDS: dict[str, tuple[str, str]] = {
    "reach": (
        "neuromanip.cli.reach",
        "Reaching studies (Feldotto et al. 2022): train, prune, project.",
    ),
    "grasp": (
        "neuromanip.cli.grasp",
        "Grasp learning (Matsuoka 1995): hand, hardness and slip networks, RPN.",
    ),
    "sma": (
        "neuromanip.cli.sma",
        "SMA hand (seed 002): PWM control by a generalised network, SVD reduction.",
    ),
    "camera": ("neuromanip.cli.camera", "Colour-marker camera feedback of the SMA hand."),
    "tele": (
        "neuromanip.cli.tele",
        "Telemanipulation of the SMA hand: slave server, browser viewer, scenarios.",
    ),
    "reproduce": (
        "neuromanip.cli.reproduce",
        "Run every study, write DIR/report.html and DIR/results.json (resumable).",
    ),
}


class LazyGroup(TyperGroup):
    """The top-level group: subcommands are imported on first use; its own help is drawn
    from ``COMMANDS`` without importing any of them."""

    def list_commands(self, ctx: Any) -> list[str]:
        """Every command name, without importing any."""
        return list(COMMANDS)

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        """Import the command's module and hand back its command."""
        if cmd_name not in COMMANDS:
            return None
        module = importlib.import_module(COMMANDS[cmd_name][0])
        command = typer.main.get_command(module.app)
        command.name = cmd_name
        return command

    def format_help(self, ctx: Any, formatter: Any) -> None:
        """The help page, listing the commands from ``COMMANDS`` (one-line stubs)."""
        stubs = [
            TyperCommand(name=n, help=text, short_help=text) for n, (_, text) in COMMANDS.items()
        ]
        shadow = TyperGroup(
            name=self.name, help=self.help, commands=stubs, rich_markup_mode=self.rich_markup_mode
        )
        shadow.format_help(ctx, formatter)


# Plain (click) help and errors rather than rich panels: a usage error is then one
# "Error: ..." line naming the option, the value and what is allowed, and the help
# draws in a fraction of the time.
app = typer.Typer(
    cls=LazyGroup,
    rich_markup_mode=None,
    help="Neural-network learning and control of robot hands and arms.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root() -> None:
    """Neural-network learning and control of robot hands and arms."""


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``neuromanip`` console script."""
    app(args=argv if argv is not None else sys.argv[1:], prog_name="neuromanip")

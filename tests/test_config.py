"""Validation declared on the field: ranges, choices, Literal annotations, help text."""

from __future__ import annotations

import dataclasses
from typing import Literal

import pytest

from neuromanip.config import SCALES, Knobs, at_scale, check_range, doc_of, knob, with_overrides
from neuromanip.errors import UserError


@dataclasses.dataclass(frozen=True)
class Demo(Knobs):
    rate: float = knob(0.5, "learning rate", range=(0.0, 1.0))
    widths: tuple[int, ...] = knob((8, 8), "hidden widths", range=(1, 64))
    mode: Literal["fast", "slow"] = knob("fast", "how to run")
    colour: str = knob("red", "marker colour", choices=("red", "green"))
    cap: float | None = knob(None, "optional cap (s)", range=(0.0, 10.0))
    low: float = knob(0.1, "lower bound")
    high: float = knob(0.2, "upper bound")

    def check(self) -> None:
        check_range("Demo", "low", self.low, 0.0, self.high)

    @classmethod
    def smoke(cls) -> Demo:
        return cls(rate=0.1)

    @classmethod
    def quick(cls) -> Demo:
        return cls(rate=0.2)

    @classmethod
    def paper(cls) -> Demo:
        return cls(rate=0.3)


def test_defaults_pass() -> None:
    assert Demo().rate == 0.5


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"rate": 1.5}, "Demo: rate=1.5 is outside the allowed range [0.0, 1.0]"),
        ({"widths": (8, 0)}, "Demo: widths=0 is outside the allowed range [1, 64]"),
        ({"mode": "medium"}, "Demo: mode='medium' is not allowed; choose one of 'fast', 'slow'"),
        ({"colour": "blue"}, "Demo: colour='blue' is not allowed; choose one of 'red', 'green'"),
        ({"cap": 11.0}, "Demo: cap=11.0 is outside the allowed range [0.0, 10.0]"),
        ({"low": 0.3}, "Demo: low=0.3 is outside the allowed range [0.0, 0.2]"),
    ],
)
def test_each_declared_rule_gives_one_line(overrides: dict[str, object], message: str) -> None:
    with pytest.raises(UserError) as err:
        Demo(**overrides)  # type: ignore[arg-type]
    assert str(err.value) == message


def test_overrides_check_and_unknown_names_list_the_valid_ones() -> None:
    assert with_overrides(Demo(), cap=2.0).cap == 2.0
    with pytest.raises(UserError, match="unknown option"):
        with_overrides(Demo(), nope=1)
    with pytest.raises(UserError, match="outside the allowed range"):
        with_overrides(Demo(), rate=-1.0)


def test_help_text_names_what_is_allowed() -> None:
    assert doc_of(Demo, "rate") == "learning rate (range 0..1)"
    assert doc_of(Demo, "mode") == "how to run (one of: fast, slow)"
    assert doc_of(Demo, "colour") == "marker colour (one of: red, green)"
    assert doc_of(Demo, "low") == "lower bound"


def test_scales_are_named_constructors() -> None:
    assert SCALES == ("smoke", "quick", "paper")
    assert [at_scale(Demo, s).rate for s in SCALES] == [0.1, 0.2, 0.3]
    assert at_scale(Demo, "quick", cap=1.0).cap == 1.0
    with pytest.raises(UserError, match="scale='huge' is not allowed"):
        at_scale(Demo, "huge")

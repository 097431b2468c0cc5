"""Numbers at run time: a PF, releaser, drive or SBM value that becomes NaN or infinite (an
overflow, ``inf - inf`` of two ``hypot`` overflows) stops the run naming it and its tick; an
infinite percept nobody turns into a non-finite value does not."""

from __future__ import annotations

import math
from typing import Any

import pytest

from ethobt.base.errors import NonFiniteValue
from ethobt.engine.interpreter import Interpreter
from tests.conftest import make_task

BIG = 1.7e308  # hypot(BIG, BIG) and BIG * 10 overflow to inf


class Ramp:
    """A world whose percepts ``p.x`` and ``p.y`` are 1.0 until tick 3 and ``late`` and
    ``-late`` from then on (so that an infinite ``late`` makes their sum NaN)."""

    primitives: dict[str, object] = {}

    def __init__(self, late: float) -> None:
        self.late, self.ticks = late, 0

    def percepts(self) -> dict[str, float | bool]:
        late = self.ticks >= 3
        return {"p.x": self.late if late else 1.0, "p.y": -self.late if late else 1.0}

    def reset(self, seed: int | None = None, start: str | None = None) -> dict[str, Any]:
        self.ticks = 0
        return self.percepts()

    def act(self, primitive: str) -> dict[str, Any]:
        self.ticks += 1
        return self.percepts()

    def close(self) -> None:
        pass


def _run(pf: str, late: float, drive: str | None = None) -> None:
    extra: dict[str, Any] = {}
    dbms = [{"name": "a", "pf": "on", "ap": "noop"}, {"name": "b", "pf": "f", "ap": "noop"}]
    sbm: dict[str, Any] = {"dbms": dbms}
    if drive is not None:
        extra["internal_states"] = {"hunger": {"value": drive}}
        sbm["drives"] = ["hunger"]
    task = make_task({"s": sbm}, {"on": "1", "f": pf}, **extra)
    Interpreter(task).run(Ramp(late), max_steps=6)  # type: ignore[arg-type]


CASES = [
    ("a PF that overflows", "p.x * 10", BIG, "expression 'f' became inf at tick 3"),
    ("a PF that overflows below", "-p.x * 10", BIG, "expression 'f' became -inf at tick 3"),
    ("hypot overflows", "hypot(p.x, p.x)", BIG, "expression 'f' became inf at tick 3"),
    ("inf - inf of two hypots", "hypot(p.x, p.x) - hypot(p.x, p.x)", BIG,
     "expression 'f' became nan at tick 3"),
    ("a PF of an infinite percept", "p.x", math.inf, "expression 'f' became inf at tick 3"),
    ("a NaN percept", "min(p.x, 1)", math.nan, "percept 'p.x' became nan at tick 3"),
]


@pytest.mark.parametrize(("pf", "late", "message"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_a_non_finite_value_stops_the_run_naming_it_and_its_tick(
    pf: str, late: float, message: str
) -> None:
    with pytest.raises(NonFiniteValue) as caught:
        _run(pf, late)
    assert str(caught.value) == f"{message}; the run is stopped"


@pytest.mark.parametrize(("drive", "value"), [("hypot(p.x, p.x)", "inf"),
                                              ("hypot(p.x, p.x) - hypot(p.x, p.x)", "nan")])
def test_a_drive_that_becomes_non_finite_stops_the_run(drive: str, value: str) -> None:
    with pytest.raises(NonFiniteValue, match=f"internal state 'hunger' became {value} at tick 3"):
        _run("1", BIG, drive=drive)


@pytest.mark.parametrize(("pf", "late"), [("min(p.x, 1)", math.inf), ("p.x", BIG),
                                          ("p.x", -BIG)])
def test_finite_values_and_an_infinite_percept_kept_finite_run_on(pf: str, late: float) -> None:
    _run(pf, late)  # min() keeps the PF finite (the percepts' sum is inf - inf: no error)

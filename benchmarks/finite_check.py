"""The cost of the tick loop's finite check (docs/errors.md *Finite numbers*, issue 24).

On one real tick of ``tasks/pbig_charging.yaml`` (kinematic world, its percept vector) the
script times the check ``Interpreter.run`` makes every tick (``math.isfinite`` of the sum of
the drives, the PF/releaser values and the SBM values; ``math.isnan`` of the percepts' sum)
against its peer measured in the same run, the NaN-only check it replaced (one
``math.isnan`` of percepts + drives + SBM values, the percepts summed through the mapping's
``values()``), and the drives + evaluation of the same tick for scale. Best of 7 repeats.
Target: the new check costs no more than the old one (MET or MISSED).

Run: ``python benchmarks/finite_check.py``
"""

from __future__ import annotations

import math
import sys
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ethobt.sims  # noqa: E402
from ethobt.dsl.loading import load_task  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.nan import percept_total  # noqa: E402

OLD = "math.isnan(sum(percepts.values()) + sum(levels.values()) + sum(ev.sbm_values))"
NEW = (
    "total = sum(levels.values()) + sum(ev.sbm_values) + ev.signal_total()\n"
    "not math.isfinite(total) or math.isnan(percept_total(percepts))"
)
TICK = "interp.evaluate(percepts, interp.drives.values(percepts))"


def best_us(stmt: str, names: dict[str, object], number: int) -> float:
    return min(timeit.repeat(stmt, globals=names, number=number, repeat=7)) / number * 1e6


def main() -> None:
    loaded = load_task(ROOT / "tasks" / "pbig_charging.yaml")
    interp = Interpreter(loaded.task)
    spec = loaded.task.world
    world = ethobt.sims.make_world(
        spec.backend, primitives=loaded.task.primitive_table(), seed=0, **spec.params
    )
    percepts = world.reset(seed=0)
    levels = interp.drives.values(percepts)
    ev = interp.evaluate(percepts, levels)
    names = {"math": math, "percepts": percepts, "levels": levels, "ev": ev,
             "interp": interp, "percept_total": percept_total}
    old, new = best_us(OLD, names, 100_000), best_us(NEW, names, 100_000)
    tick = best_us(TICK, names, 10_000)
    print(f"{len(percepts)} percepts, {len(ev.signals)} signals ({type(percepts).__name__})")
    print(f"NaN-only check (before): {old:.2f} us; finite check (now): {new:.2f} us; "
          f"drives + evaluation of the tick: {tick:.1f} us")
    print(f"new / old = {new / old:.2f}: {'MET' if new <= old else 'MISSED'}")


if __name__ == "__main__":
    main()

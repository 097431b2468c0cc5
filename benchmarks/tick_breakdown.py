"""Where the microseconds of one ethobt tick go, step by step (docs/performance.md, issue 16).

For a few synthetic tasks of :mod:`benchmarks.synthetic` (percepts as a
:class:`~ethobt.dsl.world.PerceptVector`, as the built-in worlds hand them over) the script
times the whole tick of :func:`benchmarks.ticking.ethobt_tick` and, alone on the same
percepts, each of its steps: the drive levels, the signals, eqs. (1)-(2), the rest of
``Evaluator.evaluate`` (eq. (5), both selections, the ``Evaluation``) and the AP step.
A small task is one generated function (``ethobt.engine.unrolled``): its steps are that function
and the reading of its inputs. Best of 7 repeats; the machine is shared, so read the
shares, not the last digit.

Run: ``python benchmarks/tick_breakdown.py``
"""

from __future__ import annotations

import sys
import tempfile
import timeit
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.synthetic import Kind, coinciding_stream, generate  # noqa: E402
from benchmarks.ticking import as_vectors, ethobt_tick  # noqa: E402
from ethobt import Interpreter, load_task  # noqa: E402
from ethobt.engine.motivation import dbm_values_array  # noqa: E402

TASKS: tuple[tuple[Kind, int, int], ...] = (
    ("chain", 1, 4), ("tree", 1, 40), ("chain", 10, 40), ("tree", 1, 400), ("chain", 10, 400),
    ("chain", 1, 4000), ("tree", 1, 4000),
)  # fmt: skip


def micros(fn: Callable[[], object], n: int) -> float:
    return min(timeit.repeat(fn, number=n, repeat=7)) / n * 1e6


def breakdown(kind: Kind, n_sbms: int, n_dbms: int, directory: Path) -> dict[str, float]:
    syn = generate(n_sbms, n_dbms, kind, seed=n_sbms + n_dbms)
    interp = Interpreter(load_task(syn.write(directory)).task)
    vector = as_vectors(syn, coinciding_stream(syn, 8, seed=1))[3]
    ev, tick = interp.evaluator, ethobt_tick(interp)
    levels = interp.drives.values(vector)
    bound = ev.bind(vector.layout)
    n = max(20, 20000 // n_dbms)
    out = {"tick": micros(lambda: tick(vector), n)}
    out["drive levels"] = micros(lambda: interp.drives.values(vector), n)
    evaluate = micros(lambda: ev.evaluate(vector, levels), n)
    if ev._unrolled is not None:
        fn, values, fns = ev._unrolled, vector.as_list(), bound.fns
        out["read slots"] = micros(lambda: bound.raw(vector), n)
        out["generated function"] = micros(lambda: fn(bound.raw(vector), values, levels, fns), n)
        out["evaluate, rest"] = evaluate - out["generated function"]
    else:
        signals = bound.batch.array(vector)
        out["signals"] = micros(lambda: bound.batch.array(vector), n)
        union = ev._union
        graph = union.graph if union is not None else ev.sbms[0].graph
        crisp = union.crisp if union is not None else ev._gathers[0].crisp
        out["eqs. (1)-(2)"] = micros(lambda: dbm_values_array(graph, signals, signals, crisp), n)
        out["evaluate, rest"] = evaluate - out["signals"] - out["eqs. (1)-(2)"]
    chosen = ev.evaluate(vector, levels)
    ap = interp.patterns[interp.sbms[chosen.sbm].dbm_aps[chosen.dbm or 0]]
    out["AP step"] = micros(lambda: ap.step(vector), n)
    return out


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for kind, n_sbms, n_dbms in TASKS:
            parts = breakdown(kind, n_sbms, n_dbms, Path(tmp))
            shown = ", ".join(f"{k} {v:.2f}" for k, v in parts.items())
            print(f"{kind} {n_sbms}x{n_dbms}: {shown} (µs)")


if __name__ == "__main__":
    main()

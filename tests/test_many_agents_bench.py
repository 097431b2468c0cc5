"""benchmarks/many_agents.py in quick mode: it runs and agrees (a smoke test, nothing timed).

The benchmark modules are imported inside the tests, and the registry of world kinds is put
back after each: ``benchmarks/synthetic.py`` registers its world when imported.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from ethobt import Interpreter, load_task
from ethobt.dsl import registry
from ethobt.dsl.world import PerceptLayout


@pytest.fixture(autouse=True)
def _registry_put_back() -> Iterator[None]:
    kinds = dict(registry.WORLDS._kinds)
    yield
    registry.WORLDS._kinds.clear()
    registry.WORLDS._kinds.update(kinds)


def _bench() -> ModuleType:
    """The benchmark module, with the synthetic world registered (again) for this test."""
    from benchmarks import many_agents, synthetic

    registry.register_world(synthetic.SYNTHETIC_WORLD)
    return many_agents


@pytest.mark.parametrize("kind", ["chain", "tree"])
def test_the_benchmarks_batch_tick_selects_what_the_single_tick_selects(
    kind: str, tmp_path: Path
) -> None:
    bench = _bench()
    from benchmarks.synthetic import coinciding_stream, generate
    from benchmarks.ticking import ethobt_tick

    syn = generate(1, 40, kind, seed=3)  # type: ignore[arg-type]
    interp = Interpreter(load_task(syn.write(tmp_path)).task)
    layout = PerceptLayout(f"x{k}" for k in range(40))
    stream = coinciding_stream(syn, 50, seed=4)
    sets = np.array([[p[n] for n in layout.names] for p in stream])
    names = list(interp.patterns)
    got = [names[a] for a in bench.Batch(interp, layout, sets, 50).tick()]
    single = ethobt_tick(Interpreter(interp.task))
    assert got == [single(p) for p in stream]


def test_pbig_charging_agents_run_with_the_world_and_are_counted() -> None:
    rate, ticks = _bench().pbig_rate(6, 10)
    assert ticks == 60 and rate > 0


def test_without_btcpp_the_benchmark_says_it_skipped(capsys: pytest.CaptureFixture[str]) -> None:
    assert _bench().main(["--quick"]) == 0
    assert "skipped" in capsys.readouterr().out


@pytest.mark.skipif("ETHOBT_BTCPP_PREFIX" not in os.environ, reason="no BT.CPP prefix given")
def test_the_quick_run_against_btcpp_and_py_trees_agrees_and_prints_targets(
    capsys: pytest.CaptureFixture[str],
) -> None:
    pytest.importorskip("py_trees")
    assert _bench().main(["--quick", "--btcpp-prefix", os.environ["ETHOBT_BTCPP_PREFIX"]]) == 0
    out = capsys.readouterr().out
    assert "pbig_charging agents at 100 Hz" in out and "ethobt / BT.CPP" in out


def test_a_part_of_the_benchmark_marks_the_targets_it_did_not_measure() -> None:
    rows = [{"kind": "tree", "dbms": 4000, "n": n, "ethobt": 30.0, "btcpp": 2.0} for n in (100,)]
    got = {what: (met, numbers) for what, met, numbers in _bench().targets(rows, None, None)}
    assert got["ethobt batched / BT.CPP agent-ticks/s >= 1 at N = 100, 4,000 DBMs"][0] is True
    measured = [what for what, (met, _) in got.items() if met is not None]
    assert len(got) == 10 and len(measured) == 1  # the other nine, pbig and RSS among them: '-'

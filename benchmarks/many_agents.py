"""Agent-ticks per second of many agents of one task: ethobt batched against BT.CPP and py_trees
ticking one tree per agent in a loop (issue 26).

For the synthetic chains and in-trees of 4, 40, 400 and 4,000 DBMs (one SBM) of
:mod:`benchmarks.synthetic` and N = 1, 100, 1,000 and 10,000 agents: ethobt evaluates
eqs. (1)-(5) for all N agents in one call (:class:`~ethobt.engine.batch.BatchEvaluator`) and
steps every agent's action pattern (:func:`~ethobt.engine.batch_patterns.step_patterns`);
BehaviorTree.CPP (the harness of ``benchmarks/btcpp/``, command ``many``) and py_trees tick
N trees one after another, agent k on percept set k mod 8. Selections are checked first,
on 100 sets as a batch of 100 agents, against the single interpreter, BT.CPP and py_trees.
Then ``tasks/pbig_charging.yaml`` with the batched kinematic world
(:class:`~ethobt.engine.batch_run.BatchRunner`): agent-ticks per second with the world
stepping too, hence agents at 100 Hz on one core (by the CPU time of a fresh child process,
best of the rounds; the wall rate and the load are printed beside it). The run's
:class:`~ethobt.engine.batch_results.BatchResults` give each agent's steps and success as
arrays; the per-agent ``RunResult`` objects are made when first read, and the time to make
all of them is printed beside, not counted in the 100 Hz figure. Then the peak RSS of
10,000 such agents, their results made (in another child process). See docs/scaling.md.

Run: ``python benchmarks/many_agents.py --btcpp-prefix DIR`` (``--quick``: a smoke run of
seconds, not timed; ``--pbig-only``: the pbig_charging figures alone, e.g. under
``taskset -c 0``; ``--no-pbig``, ``--sizes`` and ``--agents``: one part of the run, the
other targets marked ``-``). Exit status 0 after the MET/MISSED lines; 2 when BT.CPP is
unusable or the systems disagree.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from rich.console import Console

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.synthetic import SyntheticTask, coinciding_stream, generate  # noqa: E402
from benchmarks.tick_vs_btcpp import (  # noqa: E402
    Harness,
    Unavailable,
    build_harness,
    tree_xml,
    write_percepts,
)
from benchmarks.ticking import Target, best_of_rounds, ethobt_tick, print_targets  # noqa: E402
from ethobt import Interpreter, load_task  # noqa: E402
from ethobt.base.fileio import write_atomic  # noqa: E402
from ethobt.dsl.world import PerceptLayout, PerceptVector  # noqa: E402
from ethobt.engine.batch import BatchEvaluator  # noqa: E402
from ethobt.engine.batch_patterns import BatchPatterns, step_patterns  # noqa: E402
from ethobt.engine.batch_run import BatchRunner  # noqa: E402
from ethobt.engine.patterns import build_patterns  # noqa: E402
from ethobt.sims.kinematic_batch import BatchKinematicWorld  # noqa: E402

PBIG = ROOT / "tasks" / "pbig_charging.yaml"
#: tree nodes the peers may hold at once (copies beyond are reused, which favours them)
NODE_BUDGET = 2_000_000
PY_TREES_NODES = 200_000  # py_trees nodes are Python objects of about 1 kB each
TIMING_SETS = 8


class Batch:
    """One ethobt tick of N agents: eqs. (1)-(5) for all, then each agent's AP steps."""

    def __init__(self, interp: Interpreter, layout: PerceptLayout, sets: np.ndarray, n: int):
        self.columns = sets[np.arange(n) % len(sets)].T.copy()
        self.rows = lambda k: PerceptVector(layout, self.columns[:, k].tolist())
        self.evaluator = BatchEvaluator(interp.evaluator, layout)
        task = interp.task
        names = tuple(task.primitive_table())
        self.patterns = BatchPatterns(
            interp.patterns, lambda: build_patterns(task, interp.encoders, Path(".")),
            layout, names, n,
        )  # fmt: skip
        self.interp = interp
        self.ap = {a: i for i, a in enumerate(interp.patterns)}
        sbm = interp.sbms[0]
        self.dbm_ap = np.array([self.ap[a] for a in sbm.dbm_aps] + [-1])  # -1 (no DBM) last
        self.active = np.full(n, -2)
        self.n = n

    def tick(self) -> np.ndarray:
        """The AP index each agent ran (-1: none)."""
        ev = self.evaluator.evaluate(self.columns, {}, self.rows)
        ap = self.dbm_ap[ev.dbm]
        prim, ran = np.full(self.n, -1), np.full(self.n, -1)
        step_patterns(self.patterns, ap, np.ones(self.n, bool), self.active, self.columns,
                      self.rows, prim, ran)  # fmt: skip
        self.active = ran
        return ran

    def seconds_per_agent_tick(self, budget: float) -> float:
        start, ticks = time.perf_counter(), 0
        while True:
            self.tick()
            ticks += 1
            elapsed = time.perf_counter() - start
            if elapsed >= budget:
                return elapsed / (ticks * self.n)


def pytrees_timer(syn: SyntheticTask, stream: Sequence[dict[str, float]], n: int) -> Callable:
    """Seconds per agent-tick of N py_trees trees ticked in a loop (copies up to the budget)."""
    from benchmarks.tick_vs_py_trees import Blackboard, build_py_trees

    copies = max(1, min(n, PY_TREES_NODES // (3 * syn.n_dbms + 2)))
    boards = [Blackboard() for _ in range(copies)]
    roots = [build_py_trees(syn, b) for b in boards]

    def timer(budget: float) -> float:
        start, k, done = time.perf_counter(), 0, 0
        while True:
            for _ in range(10):
                board = boards[k % copies]
                board.percepts = stream[k % TIMING_SETS]
                roots[k % copies].tick_once()
                k = (k + 1) % n
            done += 10
            elapsed = time.perf_counter() - start
            if elapsed >= budget:
                return elapsed / done

    return timer


def measure(kind: str, size: int, exe: Path, tmp: Path, args: argparse.Namespace) -> list[dict]:
    """Agreement on 100 sets, then agent-ticks/s of each system for every N."""
    from benchmarks.tick_vs_py_trees import Blackboard, build_py_trees, pytrees_tick

    syn = generate(1, size, kind, seed=1 + size)  # type: ignore[arg-type]
    interp = Interpreter(load_task(syn.write(tmp)).task)
    layout = PerceptLayout(f"x{k}" for k in range(size))
    checked = coinciding_stream(syn, 100, seed=1)
    sets = np.array([[p[name] for name in layout.names] for p in checked])
    tree, percepts = tmp / f"{syn.name}.xml", tmp / f"{syn.name}.bin"
    write_atomic(tree, tree_xml(syn))
    write_percepts(percepts, syn, checked)
    harness = Harness(exe, tree, percepts)
    try:
        single = ethobt_tick(Interpreter(interp.task))
        board = Blackboard()
        theirs, py = harness.selections(), pytrees_tick(build_py_trees(syn, board), board)
        names = list(interp.patterns)
        batched = [None if a < 0 else names[a] for a in Batch(interp, layout, sets, 100).tick()]
        for t, p in enumerate(checked):
            want = [single(p), theirs[t], py(p)]
            if batched[t] != want[0] or len(set(want)) != 1:
                raise Unavailable(f"{syn.name}: set {t}: batch {batched[t]}, single/BT.CPP/"
                                  f"py_trees {want}")  # fmt: skip
        rows = []
        for n in args.agents:
            batch = Batch(interp, layout, sets[:TIMING_SETS], n)
            harness.ask(f"trees {max(1, min(n, NODE_BUDGET // (3 * size + 2)))}")
            py_timer = pytrees_timer(syn, checked[:TIMING_SETS], n)
            ours, btcpp, pyt, one = best_of_rounds(
                args.rounds, _timers(batch, harness, py_timer, n, args.budget)
            )
            rates = {
                "ethobt": 1 / ours,
                "btcpp": 1 / btcpp,
                "py_trees": 1 / pyt,
                "btcpp_one": 1 / one,
            }
            rows.append({"kind": kind, "dbms": size, "n": n, **rates})
    finally:
        harness.close()
    return rows


def _timers(
    batch: Batch, harness: Harness, py_timer: Callable[[float], float], n: int, budget: float
) -> list[Callable[[], float]]:
    """Seconds per agent-tick of one round of ethobt, BT.CPP (a tree per agent), py_trees and
    BT.CPP ticking one tree for every agent (its best case: one tree's nodes stay in cache)."""
    return [
        lambda: batch.seconds_per_agent_tick(budget),
        lambda: float(harness.ask(f"many {n} 0 {TIMING_SETS} {budget}")),
        lambda: py_timer(budget),
        lambda: float(harness.ask(f"many {n} 0 {TIMING_SETS} {budget} one")),
    ]


def _line(r: dict) -> str:
    return (
        f"{r['kind']} {r['dbms']:>5} DBMs N={r['n']:>6}: ethobt {r['ethobt']:>12,.0f}  BT.CPP "
        f"{r['btcpp']:>12,.0f}  py_trees {r['py_trees']:>10,.0f} agent-ticks/s, ethobt / BT.CPP "
        f"{r['ethobt'] / r['btcpp']:.2f}, ethobt / py_trees {r['ethobt'] / r['py_trees']:.1f}; "
        f"BT.CPP one tree for all {r['btcpp_one']:,.0f}, ethobt / that "
        f"{r['ethobt'] / r['btcpp_one']:.2f}"
    )


def pbig_timed(n: int, steps: int) -> tuple[float, float, int, float]:
    """Wall and CPU seconds of one run of N pbig_charging agents (world included), their
    agent-ticks, and the CPU seconds of making every agent's ``RunResult`` after it. The CPU
    seconds are this process's alone: on a shared machine they are one core's work, where
    the wall time is also the share it was given."""
    loaded = load_task(PBIG)
    world = BatchKinematicWorld(loaded.task.primitive_table(), loaded.world_params)
    runner = BatchRunner(Interpreter(loaded.task, PBIG.parent), world, PBIG.parent)
    starts = ["left", "right", "low_battery", "docked"]
    wall, cpu = time.perf_counter(), time.process_time()
    results = runner.run(list(range(n)), [starts[k % 4] for k in range(n)], steps)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    made = time.process_time()
    assert sum(r.steps for r in results) == int(results.steps.sum())  # every result made
    return wall, cpu, int(results.steps.sum()), time.process_time() - made


def pbig_rate(n: int, steps: int) -> tuple[float, int]:
    """Agent-ticks per second (wall) of N pbig_charging agents, world included, and their ticks."""
    wall, _, ticks, _ = pbig_timed(n, steps)
    return ticks / wall, ticks


def _high_water() -> int:
    """This process's peak RSS in bytes: ``VmHWM`` (ru_maxrss would include the forked parent's
    peak, which Linux carries across exec)."""
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def peak_rss(n: int, steps: int) -> int:
    """Peak RSS in bytes of a fresh process running N pbig_charging agents."""
    done = subprocess.run(
        [sys.executable, __file__, "--rss-probe", str(n), "--pbig-steps", str(steps)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return int(done.stdout.split()[-1])


def pbig_rounds(n: int, steps: int, rounds: int) -> tuple[float, float, int, float]:
    """The round of least CPU time of ``rounds`` runs of N pbig_charging agents, in a fresh
    process: (wall seconds, CPU seconds, agent-ticks, CPU seconds to make the results).
    Fresh, as a swarm's own process would be, and not after this one's 4,000-DBM batches have
    grown its heap."""
    done = subprocess.run(
        [sys.executable, __file__, "--pbig-probe", str(n), "--pbig-steps", str(steps),
         "--rounds", str(rounds)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    wall, cpu, ticks, made = done.stdout.split()[-4:]
    return float(wall), float(cpu), int(ticks), float(made)


def targets(rows: list[dict], agents_100hz: float | None, rss: int | None) -> list[Target]:
    """MET or MISSED per target of issue 26 (``None``: not measured in this run)."""
    out: list[Target] = []
    for n, want in ((10_000, 10.0), (100, 1.0)):
        for size in (4, 40, 400, 4000):
            at = [r for r in rows if r["n"] == n and r["dbms"] == size]
            what = f"ethobt batched / BT.CPP agent-ticks/s >= {want:g} at N = {n:,}, {size:,} DBMs"
            if not at:
                out.append((what, None, "not measured"))
                continue
            worst = min(at, key=lambda r: r["ethobt"] / r["btcpp"])
            ratio = worst["ethobt"] / worst["btcpp"]
            out.append((what, ratio >= want, f"lowest {ratio:.2f} ({worst['kind']})"))
    what = "pbig_charging agents at 100 Hz on one core (CPU time), world included >= 10,000"
    if agents_100hz is None or rss is None:
        out.append((what, None, "not measured"))
        out.append(("peak RSS of 10,000 pbig_charging agents <= 1 GB", None, "not measured"))
        return out
    out.append((what, agents_100hz >= 10_000, f"{agents_100hz:,.0f}"))
    out.append(("peak RSS of 10,000 pbig_charging agents <= 1 GB", rss <= 2**30,
                f"{rss / 2**20:,.0f} MiB"))  # fmt: skip
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--btcpp-prefix", type=Path, help="where BT.CPP 4.x is installed")
    parser.add_argument("--budget", type=float, default=0.2, help="seconds per timing round")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds, best kept")
    parser.add_argument("--agents", type=int, nargs="+", default=[1, 100, 1000, 10_000])
    parser.add_argument("--sizes", type=int, nargs="+", default=[4, 40, 400, 4000])
    parser.add_argument("--pbig-agents", type=int, default=10_000)
    parser.add_argument("--pbig-steps", type=int, default=200, help="ticks per pbig episode")
    parser.add_argument("--quick", action="store_true", help="a smoke run (seconds), not timed")
    parser.add_argument("--pbig-only", action="store_true", help="only the pbig_charging figures")
    parser.add_argument("--no-pbig", action="store_true",
                        help="leave the pbig_charging figures out (to run the benchmark in parts)")
    parser.add_argument("--rss-probe", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--pbig-probe", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.pbig_probe is not None:
        best = min((pbig_timed(args.pbig_probe, args.pbig_steps) for _ in range(args.rounds)),
                   key=lambda r: r[1])  # fmt: skip
        print(*best)
        return 0
    if args.rss_probe is not None:
        pbig_rate(args.rss_probe, args.pbig_steps)
        print(_high_water())
        return 0
    if args.quick:
        args.budget, args.rounds, args.agents, args.sizes = 0.01, 1, [1, 20], [4, 40]
        args.pbig_agents, args.pbig_steps = 20, 20
    console = Console(width=200)
    if args.btcpp_prefix is None and not args.pbig_only:
        console.print("many_agents: skipped, no --btcpp-prefix given (docs/performance.md)")
        return 0
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        if args.pbig_only:
            args.sizes = []
        try:
            exe = build_harness(args.btcpp_prefix, Path(tmp) / "build") if args.sizes else Path()
            for kind in ("chain", "tree"):
                for size in args.sizes:
                    rows += measure(kind, size, exe, Path(tmp), args)
                    for r in rows[-len(args.agents) :]:
                        console.print(_line(r), highlight=False)
        except Unavailable as exc:
            console.print(f"many_agents: {exc}", highlight=False)
            return 2
    if args.no_pbig:
        print_targets(console, targets(rows, None, None))
    else:
        wall, cpu, ticks, made = pbig_rounds(args.pbig_agents, args.pbig_steps, args.rounds)
        console.print(f"pbig_charging, {args.pbig_agents:,} agents, batched kinematic world: "
                      f"{ticks:,} agent-ticks; best of {args.rounds} by CPU time: "
                      f"{ticks / cpu:,.0f} agent-ticks per CPU second ({cpu / ticks * 1e6:.2f} us "
                      f"each), {ticks / wall:,.0f} per wall second; then making all "
                      f"{args.pbig_agents:,} RunResults {made:.3f} CPU s (with them "
                      f"{ticks / (cpu + made) / 100:,.0f} agents at 100 Hz); load "
                      f"{os.getloadavg()[0]:.1f}", highlight=False)  # fmt: skip
        rss = peak_rss(args.pbig_agents if args.quick else 10_000, args.pbig_steps)
        print_targets(console, targets(rows, ticks / cpu / 100.0, rss))
    console.print(
        f"python {sys.version.split()[0]}, numpy {np.__version__}; best of {args.rounds} "
        f"interleaved rounds of {args.budget} s; BT.CPP holds at most {NODE_BUDGET:,} tree "
        f"nodes, py_trees {PY_TREES_NODES:,} (copies reused beyond)",
        highlight=False,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

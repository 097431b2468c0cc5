"""Analogues of Table 3, Fig. 13 and Table 4 of the ASM paper, written to docs/reproduction-asm.md.

    python benchmarks/asm_tables.py [--seeds 20] [--out docs/reproduction-asm.md]

Table 3 / Fig. 13: for every method (SPRL, Q-learning, Dyna-Q), seed and start configuration
of Fig. 12, the move-to-box, turn and push APs of ``tasks/pbig_learn.yaml`` are each learned
from scratch in 10 trials from that start (a turn or push trial starts where the hand-coded
APs before it leave the robot); then the whole task runs once with the three learned policies
and the primitives each AP took are counted. Table 4: the DBM sequence of the PBIG SBM of
``tasks/pbig_charging_learn.yaml`` is learned (Sec. 5.5) and the APs run per episode counted.
The kinematic world runs with the task files' motion and sensor noise, so seeds differ.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ethobt.interpreter import Interpreter  # noqa: E402
from ethobt.learning import learn_ap  # noqa: E402
from ethobt.learning.episodes import Episode, run_dbm_episode  # noqa: E402
from ethobt.learning.runner import make_learner  # noqa: E402
from ethobt.loading import LoadedTask, load_task  # noqa: E402
from ethobt.plots import plot_curves  # noqa: E402
from ethobt.spec import PolicyPattern  # noqa: E402
from ethobt.world import Primitive  # noqa: E402
from sims.kinematic import KinematicWorld  # noqa: E402

METHODS = ("sprl", "q", "dyna")
NAMES = {"hand": "hand-coded", "sprl": "SPRL", "q": "Q-learning", "dyna": "Dyna-Q"}
APS = ("move_to_box", "turn", "push")
STARTS = ("left", "right")
TRIALS = 10
MAX_ATTEMPTS = 200  # episodes allowed to collect the 10 successful trials of one AP
PAPER_T3 = {
    "hand": (24, 20, 11, 55),
    "sprl": (32, 20, 17, 65),
    "q": (31, 24, 18, 70),
    "dyna": (None, None, None, None),
}
PAPER_T4 = (45, 12, 8, 7, 7)
TEMPLATE = """{table3}

{attempts}

{fig13}

{table4}

AP episode {ap_ms:.1f} ms, DBM episode {dbm_ms:.1f} ms, wall {wall:.0f} s
"""


def world(loaded: LoadedTask) -> KinematicWorld:
    prims = {n: Primitive(p.forward, p.turn) for n, p in loaded.task.primitives.items()}
    return KinematicWorld(prims, **loaded.task.world.params)  # type: ignore[arg-type]


def evaluate(loaded: LoadedTask, policies: dict[str, Any], seed: int, start: str) -> Any:
    """One greedy run of the whole task with ``policies`` in place of the hand-coded APs."""
    aps = dict(loaded.task.action_patterns)
    aps.update({ap: PolicyPattern.model_validate(body) for ap, body in policies.items()})
    task = loaded.task.model_copy(update={"action_patterns": aps})
    return Interpreter(task).run(world(loaded), seed=seed, start=start)


def mean_sd(values: Sequence[float]) -> str:
    if not values:
        return "–"
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.fmean(values):.1f} ± {sd:.1f}"


def table3_and_fig13(seeds: int, bar: Progress, docs: Path) -> dict[str, Any]:
    """Learn the three APs per method, seed and start; evaluate; plot the Fig. 13 analogue."""
    loaded = load_task(ROOT / "tasks" / "pbig_learn.yaml")
    job = bar.add_task("Table 3 / Fig. 13", total=len(METHODS) * seeds * len(STARTS))
    kinds = ("hand", *METHODS)
    per_ap: dict[str, dict[str, list[float]]] = {m: {a: [] for a in APS} for m in kinds}
    combined: dict[str, list[float]] = {m: [] for m in kinds}
    combined_ok: dict[str, list[bool]] = {m: [] for m in kinds}
    attempts: dict[str, dict[str, list[int]]] = {m: {a: [] for a in APS} for m in METHODS}
    curves: dict[str, dict[str, list[list[float]]]] = {s: {m: [] for m in METHODS} for s in STARTS}
    hand_steps: dict[str, list[float]] = {s: [] for s in STARTS}
    seconds: list[float] = []
    for seed in range(seeds):
        for start in STARTS:
            result = evaluate(loaded, {}, seed * 1000 + 999, start)
            combined_ok["hand"].append(result.success)
            if result.success:
                counts = result.primitives_per_ap()
                for ap in APS:
                    per_ap["hand"][ap].append(counts.get(ap, 0))
                combined["hand"].append(sum(counts.get(ap, 0) for ap in APS))
                hand_steps[start].append(sum(counts.get(ap, 0) for ap in APS))
    for method in METHODS:
        for seed in range(seeds):
            for start in STARTS:
                policies: dict[str, Any] = {}
                trials: list[list[int]] = []
                for ap in APS:
                    run = learn_ap(
                        loaded,
                        world(loaded),
                        ap,
                        method=method,
                        seed=seed,
                        start=start,
                        episodes=MAX_ATTEMPTS,
                        successes=TRIALS,
                    )
                    if run.edits:
                        policies[ap] = run.edits[0].value
                    seconds += [e.seconds for e in run.episodes]
                    attempts[method][ap].append(len(run.episodes))
                    trials.append([e.steps for e in run.episodes if e.success])
                    if ap in policies:
                        alone = evaluate(loaded, {ap: policies[ap]}, seed * 1000 + 999, start)
                        if alone.success:
                            per_ap[method][ap].append(alone.primitives_per_ap().get(ap, 0))
                if all(len(t) == TRIALS for t in trials):
                    curves[start][method].append([float(sum(c)) for c in zip(*trials, strict=True)])
                result = evaluate(loaded, policies, seed * 1000 + 999, start)
                combined_ok[method].append(result.success)
                if result.success:
                    counts = result.primitives_per_ap()
                    combined[method].append(sum(counts.get(ap, 0) for ap in APS))
                bar.advance(job)
    for start in STARTS:
        hand = statistics.fmean(hand_steps[start])
        done = {m: curves[start][m] for m in METHODS if curves[start][m]}
        plot_curves(
            {
                **{NAMES[m]: _column_means(c) for m, c in done.items()},
                "hand-coded": [hand] * TRIALS,
            },
            docs / f"reproduction-asm-fig13-{start}.png",
            xlabel="successful trial",
            ylabel="primitives: move-to-box + turn + push",
            title=f"Fig. 13 analogue, start '{start}' (mean ± sd over seeds)",
            spread={NAMES[m]: _column_sds(c) for m, c in done.items()},
        )
    return {
        "per_ap": per_ap,
        "combined": combined,
        "combined_ok": combined_ok,
        "attempts": attempts,
        "curves": curves,
        "hand_steps": hand_steps,
        "seconds": seconds,
        "runs": seeds * len(STARTS),
    }


def table3_text(r: dict[str, Any]) -> str:
    kinds = ("hand", *METHODS)
    rows = [
        "| AP | " + " | ".join(NAMES[m] for m in kinds) + " | paper: hand / SPRL / Q |",
        "|---|" + "---|" * (len(kinds) + 1),
    ]
    for i, ap in enumerate(APS):
        cells = [f"{mean_sd(r['per_ap'][m][ap])} ({len(r['per_ap'][m][ap])})" for m in kinds]
        paper = " / ".join(str(PAPER_T3[m][i]) for m in ("hand", "sprl", "q"))
        rows.append(f"| {ap.replace('_', '-')} | " + " | ".join(cells) + f" | {paper} |")
    sums = [
        f"{sum(statistics.fmean(r['per_ap'][m][ap]) for ap in APS if r['per_ap'][m][ap]):.1f}"
        for m in kinds
    ]
    rows.append("| total (sum of the rows) | " + " | ".join(sums) + " | 55 / 65 / 70 |")
    cells = [
        f"{mean_sd(r['combined'][m])} ({sum(r['combined_ok'][m])}/{len(r['combined_ok'][m])})"
        for m in kinds
    ]
    rows.append("| all three learned, one run | " + " | ".join(cells) + " | – |")
    return "\n".join(rows)


def attempts_text(r: dict[str, Any]) -> str:
    rows = ["| AP | " + " | ".join(NAMES[m] for m in METHODS) + " |", "|---|---|---|---|"]
    for ap in APS:
        cells = [mean_sd(r["attempts"][m][ap]) for m in METHODS]
        rows.append(f"| {ap.replace('_', '-')} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def fig13_text(r: dict[str, Any]) -> str:
    head = "| start | method (runs) | " + " | ".join(map(str, range(1, TRIALS + 1))) + " |"
    rows = [head, "|---|---|" + "---|" * TRIALS]
    for start in STARTS:
        hand = statistics.fmean(r["hand_steps"][start])
        rows.append(f"| {start} | hand-coded | " + " | ".join([f"{hand:.0f}"] * TRIALS) + " |")
        for m in METHODS:
            c = r["curves"][start][m]
            if c:
                vals = " | ".join(f"{v:.0f}" for v in _column_means(c))
                rows.append(f"| {start} | {NAMES[m]} ({len(c)}) | {vals} |")
    return "\n".join(rows)


def _column_means(rows: list[list[float]]) -> list[float]:
    return [statistics.fmean(col) for col in zip(*rows, strict=True)]


def _column_sds(rows: list[list[float]]) -> list[float]:
    return [statistics.stdev(col) if len(col) > 1 else 0.0 for col in zip(*rows, strict=True)]


def table4(seeds: int, bar: Progress) -> dict[str, Any]:
    """DBM-sequence learning of the PBIG SBM (Sec. 5.5): APs run per episode."""
    loaded = load_task(ROOT / "tasks" / "pbig_charging_learn.yaml")
    spec = loaded.task.sbms["pbig"]
    assert spec.learn is not None and spec.goal is not None
    interp = Interpreter(loaded.task)
    job = bar.add_task("Table 4", total=len(METHODS) * seeds)
    episodes: dict[str, list[list[Episode]]] = {m: [] for m in METHODS}
    for method in METHODS:
        for seed in range(seeds):
            learner = make_learner(method, list(spec.learn.aps), loaded.task.learning, seed)
            row = [
                run_dbm_episode(
                    interp,
                    world(loaded),
                    learner,
                    pfs=list(spec.learn.pfs),
                    goal=spec.goal,
                    seed=seed * 1000 + k,
                    start=STARTS[k % 2],
                    max_steps=loaded.task.learning.max_steps,
                    ap_max_steps=loaded.task.learning.ap_max_steps,
                )
                for k in range(TRIALS)
            ]
            episodes[method].append(row)
            bar.advance(job)
    return {
        "episodes": episodes,
        "seconds": [e.seconds for m in METHODS for r in episodes[m] for e in r],
    }


def table4_text(r: dict[str, Any]) -> str:
    head = "| method | " + " | ".join(f"ep. {k}" for k in range(1, 6)) + " | ep. 10 |"
    rows = [head + " goal reached, ep. 1–10 | ep. 8–10 all reached |", "|---|" + "---|" * 8]
    rows.append("| paper (SPRL) | " + " | ".join(map(str, PAPER_T4)) + " | – | – | – |")
    for m in METHODS:
        runs = r["episodes"][m]
        cols = [[row[k].steps for row in runs] for k in range(TRIALS)]
        cells = [mean_sd(cols[k]) for k in (*range(5), TRIALS - 1)]
        reached = sum(e.success for row in runs for e in row)
        last3 = sum(all(e.success for e in row[-3:]) for row in runs)
        rows.append(
            f"| {NAMES[m]} | "
            + " | ".join(cells)
            + f" | {reached}/{len(runs) * TRIALS} | {last3}/{len(runs)} |"
        )
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "reproduction-asm.md")
    args = parser.parse_args()
    clock = time.perf_counter()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*columns, TimeElapsedColumn()) as bar:
        t3 = table3_and_fig13(args.seeds, bar, args.out.parent)
        t4 = table4(args.seeds, bar)
    wall = time.perf_counter() - clock
    numbers = {
        "seeds": args.seeds,
        "table3": table3_text(t3),
        "attempts": attempts_text(t3),
        "fig13": fig13_text(t3),
        "table4": table4_text(t4),
        "ap_ms": 1000 * statistics.fmean(t3["seconds"]),
        "dbm_ms": 1000 * statistics.fmean(t4["seconds"]),
        "wall": wall,
    }
    args.out.write_text(TEMPLATE.format(**numbers), encoding="utf-8")
    print(f"wrote {args.out} ({wall:.0f} s)")


if __name__ == "__main__":
    main()

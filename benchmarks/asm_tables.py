"""Tables 3, 4 and Fig. 13 of the ASM paper on the paper's protocol -> docs/reproduction-asm.md.

    python benchmarks/asm_tables.py [--first-seed 0] [--seeds 100] [--ap AP ...] [--sbm pbig]
        [--protocol paper|successes] [--method sprl|q|dyna ...] [--json FILE]
        [--backend local|ray|inline] [--address ADDR] [--jobs 2] [--store results/asm_tables]
        [--out docs/reproduction-asm.md]

Table 3 / Fig. 13 (Sec. 5.4): for every method (SPRL, Q-learning, Dyna-Q), seed and Fig. 12
start, move-to-box, turn and push of ``tasks/pbig_learn.yaml`` are each learned from scratch
in exactly 10 trials from that start, successful or not, as the paper counts them; a second
protocol learns until 10 trials succeeded (at most 200), as the first wave did. The learned AP
then runs greedily in the otherwise hand-coded task; every run is averaged, a failed one
counted at the task's step bound. Table 4 (Sec. 5.5): the DBM sequence of the PBIG SBM of
``tasks/pbig_charging_learn.yaml`` is learned for 10 episodes, alone and with the (learned)
charging SBM competing; APs run per episode, and how many episodes hit the time bound.

Every (protocol, method, seed, start) of Table 3 and (setting, method, seed) of Table 4 is one
shard of ``ethobt.scale.shards.run_shards`` (docs/scaling.md): local processes by default, a Ray
cluster with ``--backend ray``; a shard whose process dies is rerun, and a killed run resumes
from the shards stored under ``--store``. The tables are the same on every backend.

A slice: ``--first-seed N --seeds K``; ``--ap`` (Table 3 for these APs only; the whole-task
row needs all three), ``--sbm pbig`` (Table 4), ``--protocol`` and ``--method`` restrict the
jobs; a filtered run prints its tables and targets but writes no page. ``--json FILE`` writes
one record per run (benchmarks/slices.py): a learned AP run greedily once (``ap``), the three
together (``ap: "all"``), a hand-coded run (``method: "hand"``), a Table 4 learner (``sbm``).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ethobt.sims  # noqa: E402
from benchmarks import sharding, slices  # noqa: E402
from benchmarks.asm_views import (  # noqa: E402
    APS,
    METHODS,
    NAMES,
    STARTS,
    TRIALS,
    records3,
    records4,
    table3_text,
    table4_text,
    targets,
    verdicts,
    within_text,
)
from benchmarks.stats import mean_ci, mean_text  # noqa: E402
from ethobt.base.fileio import write_atomic  # noqa: E402
from ethobt.dsl.loading import LoadedTask, load_task  # noqa: E402
from ethobt.dsl.world import World  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.kinds.policy import PolicyPattern  # noqa: E402
from ethobt.engine.observers import Observer, RunResult  # noqa: E402
from ethobt.engine.settings import RunSettings  # noqa: E402
from ethobt.learning import Protocol, batched, learn_ap, learn_sbm, save  # noqa: E402
from ethobt.learning.episodes import SequenceExplorer, run_dbm_episode  # noqa: E402
from ethobt.learning.runner import alone, make_learner  # noqa: E402
from ethobt.views.plots import plot_curves  # noqa: E402

#: Neither protocol runs ``learn_ap``'s greedy check of its final policy: the tables read a
#: learned AP's episodes and policy, and run the policy themselves (``run_with``).
PROTOCOLS = {
    "paper": (
        "10 trials, successful or not (the paper's count)",
        Protocol(rule=False, check=False),
        TRIALS,
    ),
    "successes": (
        "until 10 successful trials, at most 200",
        Protocol(rule=False, successes=TRIALS, check=False),
        200,
    ),
}
LEARN_TASK = ROOT / "tasks" / "pbig_learn.yaml"
DBM_TASK = ROOT / "tasks" / "pbig_charging_learn.yaml"


def world(loaded: LoadedTask, seed: int = 0) -> World:
    """The task's world; in a batched shard, one whose episodes join the batch."""
    spec = loaded.task.world
    made = ethobt.sims.make_world(
        spec.backend, primitives=loaded.task.primitive_table(), seed=seed, **spec.params
    )
    return batched.batchable(made, RunSettings.resolve(loaded.task)) if batched.in_batch() else made


def run_with(
    loaded: LoadedTask,
    policies: dict[str, Any],
    seed: int,
    start: str,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """One greedy run of the whole task with ``policies`` in place of the hand-coded APs."""
    aps = dict(loaded.task.action_patterns)
    aps.update({ap: PolicyPattern.model_validate(body) for ap, body in policies.items()})
    task = loaded.task.model_copy(update={"action_patterns": aps})
    own = {ap: p for ap, p in Interpreter(task).patterns.items() if ap in policies}
    return batched.run_episode(
        Interpreter(loaded.task),
        world(loaded),
        seed=seed,
        start=start,
        patterns=own,
        observers=observers,
    )


def counted(result: RunResult, bound: int) -> dict[str, int]:
    """Primitives per AP and in all, a failed run counted at the step bound."""
    per_ap = result.primitives_per_ap()
    out = {ap: per_ap.get(ap, 0) if result.success else bound for ap in APS}
    out["total"] = result.steps if result.success else bound
    return out


def evaluation_seed(seed: int) -> int:
    """The world seed of the greedy run after learning with ``seed`` (one no trial used)."""
    return seed * 1000 + 999


def table3_job(job: tuple[str, str, int, str, str]) -> dict[str, Any]:
    """Learn the APs (``+``-joined), one at a time, for one (protocol, method, seed, start)."""
    protocol, method, seed, start, learned = job
    loaded = load_task(LEARN_TASK)
    bound, evaluation = loaded.task.world.max_steps, evaluation_seed(seed)
    if method == "hand":
        result = run_with(loaded, {}, evaluation, start)
        return {
            "job": job,
            "alone": counted(result, bound),
            "ok": {ap: result.success for ap in APS},
            "steps": result.steps,
        }
    _, rule, budget = PROTOCOLS[protocol]
    empty = {"policy": {"state": "fig11", "table": {}}}  # nothing learned: the AP cannot act
    policies, trials, attempts, successes, alone, ok, raw = {}, {}, {}, {}, {}, {}, {}
    for ap in learned.split("+"):
        run = learn_ap(
            loaded,
            world(loaded, seed),
            ap,
            method=method,
            episodes=budget,
            seed=seed,
            start=start,
            protocol=rule,
        )
        policies[ap] = run.edits[0].value if run.edits else empty
        trials[ap] = [e.steps for e in run.episodes if protocol == "paper" or e.success]
        attempts[ap] = len(run.episodes)
        successes[ap] = sum(e.success for e in run.episodes)
        result = run_with(loaded, {ap: policies[ap]}, evaluation, start)
        alone[ap], ok[ap] = counted(result, bound)[ap], result.success
        raw[ap] = result.primitives_per_ap().get(ap, 0)
    out = {
        "job": job,
        "alone": alone,
        "ok": ok,
        "raw": raw,
        "trials": trials,
        "attempts": attempts,
        "successes": successes,
    }
    if set(policies) == set(APS):
        together = run_with(loaded, policies, evaluation, start)
        out |= {
            "together": counted(together, bound)["total"],
            "together_ok": together.success,
            "together_steps": together.steps,
        }
    return out


def table4_job(job: tuple[str, str, int]) -> dict[str, Any]:
    """10 DBM-sequence episodes of the PBIG SBM, alone or with charging (learned) competing."""
    setting, method, seed = job
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / DBM_TASK.name
        shutil.copy(DBM_TASK, path)
        if setting == "compete":
            loaded = load_task(path)
            save(loaded, learn_sbm(loaded, world(loaded, seed), "charging", seed=seed))
        loaded = load_task(path)
    spec = loaded.task.sbms["pbig"]
    assert spec.learn is not None and spec.goal is not None
    task = loaded.task if setting == "compete" else alone(loaded.task, "pbig")
    interp = Interpreter(task)
    learner = make_learner(method, list(spec.learn.aps), loaded.task.learning, seed)
    explorer = SequenceExplorer(interp, learner, "pbig", spec.learn.pfs, task.learning.ap_max_steps)
    w = world(loaded, seed)
    episodes = [
        run_dbm_episode(
            interp,
            w,
            explorer,
            goal=spec.goal,
            seed=seed * 1000 + k,
            start=STARTS[k % 2],
            max_steps=task.learning.max_steps,
        )
        for k in range(TRIALS)
    ]
    return {
        "job": job,
        "steps": [e.steps for e in episodes],
        "ok": [e.success for e in episodes],
        "cut": [e.reason == "max_steps" for e in episodes],
    }


def table_job(tagged: tuple[str, Any]) -> dict[str, Any]:
    """A job of Table 3 (``"t3"``) or Table 4 (``"t4"``): the batched run maps both at once."""
    table, job = tagged
    return table3_job(job) if table == "t3" else table4_job(job)


def fig13(rows: list[dict[str, Any]], hand: list[dict[str, Any]], docs: Path) -> str:
    """Per-trial primitives of the three learning APs (paper protocol), one PNG per start."""
    lines = [
        "| start | method | " + " | ".join(map(str, range(1, TRIALS + 1))) + " |",
        "|---|---|" + "---|" * TRIALS,
    ]
    for start in STARTS:
        curves, spread = {}, {}
        base = [r["alone"]["total"] for r in hand if r["job"][3] == start]
        for m in METHODS:
            mine = [r for r in rows if r["job"][1] == m and r["job"][3] == start]
            cols = [[sum(r["trials"][ap][k] for ap in APS) for r in mine] for k in range(TRIALS)]
            curves[NAMES[m]] = [mean_ci(c)[0] for c in cols]
            spread[NAMES[m]] = [mean_ci(c)[1] for c in cols]
            lines.append(f"| {start} | {NAMES[m]} | " + " | ".join(map(mean_text, cols)) + " |")
        curves["hand-coded (whole task)"] = [mean_ci(base)[0]] * TRIALS
        plot_curves(
            curves,
            docs / f"reproduction-asm-fig13-{start}.png",
            xlabel="trial",
            ylabel="primitives: move-to-box + turn + push",
            title=f"Fig. 13 analogue, start '{start}' (mean, 95 % CI)",
            spread=spread,
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    slices.add_options(parser, 100)
    parser.add_argument("--ap", action="append", choices=APS, help="Table 3 for this AP only")
    parser.add_argument("--sbm", action="append", choices=("pbig",), help="Table 4 only")
    parser.add_argument("--protocol", action="append", choices=tuple(PROTOCOLS))
    parser.add_argument("--method", action="append", choices=METHODS)
    sharding.add_options(parser, "asm_tables")
    sharding.add_batch_options(parser)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "reproduction-asm.md")
    args = parser.parse_args()
    clock = time.perf_counter()
    seeds = slices.seed_range(args)
    full = not (args.ap or args.sbm or args.protocol or args.method)
    aps = [ap for ap in APS if ap in (args.ap or APS)] if args.ap or not args.sbm else []
    protocols = args.protocol or list(PROTOCOLS)
    methods = [m for m in METHODS if m in (args.method or METHODS)]
    learned = "+".join(aps)
    jobs3 = [("hand", "hand", s, st, "") for s in seeds for st in STARTS] + [
        (p, m, s, st, learned) for p in protocols for m in methods for s in seeds for st in STARTS
    ]
    jobs4 = [(setting, m, s) for setting in ("alone", "compete") for m in methods for s in seeds]
    jobs3, jobs4 = jobs3 if aps else [], jobs4 if args.sbm or not args.ap else []

    def run(batch: bool) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        with sharding.Shards(args, sharding.digest(LEARN_TASK, DBM_TASK)) as shards:
            if batch:  # both tables' jobs in one batch
                tagged = [("t3", j) for j in jobs3] + [("t4", j) for j in jobs4]
                got = shards.map("Tables 3 and 4", "t34", table_job, tagged, True)
                return got[: len(jobs3)], got[len(jobs3) :]
            t3 = shards.map("Table 3 / Fig. 13", "t3", table3_job, jobs3) if jobs3 else []
            t4 = shards.map("Table 4", "t4", table4_job, jobs4) if jobs4 else []
        return t3, t4

    def output(got: tuple[list[dict[str, Any]], list[dict[str, Any]]]) -> str:
        t3, t4 = got
        texts = [table3_text(t3, p) for p in protocols] if t3 else []
        return repr((records3(t3) + records4(t4), texts, table4_text(t4) if t4 else ""))

    t3, t4 = sharding.by_mode(args, run, output, 10.0, "asm_tables one at a time / batched")
    slices.write_records(args.json, records3(t3) + records4(t4))
    print(f"{slices.seeds_text(seeds)}, {time.perf_counter() - clock:.0f} s")
    for protocol in protocols if t3 else ():
        print(f"\nTable 3, protocol '{protocol}'\n{table3_text(t3, protocol)}")
    if t3 and "paper" in protocols:
        print(f"\n{targets(t3)}")
    if t4:
        print(f"\nTable 4\n{table4_text(t4)}")
    if not full:
        return
    hand = [r for r in t3 if r["job"][0] == "hand"]
    text = TEMPLATE.format(
        seeds=args.seeds,
        first=seeds.start,
        last=seeds.stop - 1,
        wall=time.perf_counter() - clock,
        table3_paper=table3_text(t3, "paper"),
        table3_successes=table3_text(t3, "successes"),
        targets=targets(t3),
        fig13=fig13([r for r in t3 if r["job"][0] == "paper"], hand, args.out.parent),
        table4=table4_text(t4),
        verdicts=verdicts(t3, t4),
        within=within_text(t3, t4),
    )
    write_atomic(args.out, text)
    print(f"wrote {args.out} ({time.perf_counter() - clock:.0f} s)")


TEMPLATE = """# The ASM paper's learning results compared (Tables 3, 4 and Fig. 13)

Compared, not reproduced: a figure is "reproduced" only where the paper's number lies within
our 95 % interval. These are all such figures of this run (the paper's numbers come from one
real robot, ours from a simulated arena; an interval over few successful runs is wide, so a
match there says little):

{within}

Generated by `python benchmarks/asm_tables.py --first-seed {first} --seeds {seeds}` ({wall:.0f} s
on this shared 2-core machine). Seeds {first}–{last}; every mean has its 95 % confidence interval
(normal approximation), every rate its Wilson interval. Table 3 shows two views side by side:
the mean over the runs that reached the goal (with their count), and the mean over all runs
with a failed run counted at the task's step bound (300 primitives); the paper gives one number
and does not say which. The kinematic world runs with the task files' noise
(`motion_noise: 0.05`, `sensor_noise: 0.02`); the paper's numbers come from one real robot.
How learning works is in docs/learning.md; whether `ethobt learn` leaves a working task
(its stopping rule) is measured by `benchmarks/learn_reliability.py`.

## Table 3: primitives per action pattern

Each AP is learned from scratch from one Fig. 12 start, the other two hand-coded, then run
greedily once in the task (parentheses: runs that reached the goal). The last rows run the
three learned APs together.

### The paper's protocol: after 10 learning trials, successful or not

{table3_paper}

Against issue 23's targets (paper protocol; a rate is MET if it reaches the target):

```
{targets}
```

### The first wave's protocol: after 10 successful trials (at most 200 episodes)

{table3_successes}

## Fig. 13: primitives per trial (the paper's protocol)

The primitives the three learning APs took in the k-th trial (summed), against the hand-coded
whole task.

![Fig. 13 analogue, start left](reproduction-asm-fig13-left.png)
![Fig. 13 analogue, start right](reproduction-asm-fig13-right.png)

{fig13}

## Table 4: DBM-sequence learning (Sec. 5.5), APs per episode

Ten episodes per seed, starts alternating; the state is the set of active PFs (`box_unseen`,
`box_far`, `box_close`, `lined_up`), an action is an AP run until the state changes (at most
40 primitives). **The unit differs from the paper's caption**: our numbers count AP choices
(actions of the DBM-sequence learner) per episode, as the paper's text does; the paper's Table 4
caption counts steps "in case of move-to-box AP", which would be primitives. We cannot tell
which the paper's numbers are, so the row "paper" is set beside ours as given. "compete": the
charging SBM, learned first, takes over when the battery runs low, as in Sec. 5.5. "cut off":
first episodes that hit the 600-primitive time bound.

{table4}

## Fig. 16(b): the DBM trees after learning

Drawn from the YAML that `ethobt learn --sbm pbig`, then `--sbm charging`, wrote (seed 0;
`python benchmarks/learned_tree.py`). The paper's Fig. 16(b) has the same shape: one chain per
SBM from the root behaviour to the goal leaf.

![Fig. 16(b) analogue](reproduction-asm-fig16b.png)

## Where SPRL beats Q-learning and Dyna-Q, and where it does not

Lower is better; "lower" only where the 95 % intervals do not overlap.

{verdicts}
"""


if __name__ == "__main__":
    main()

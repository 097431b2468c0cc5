"""Does `ethobt learn` leave a task that works? Measured over many seeds, against targets.

    python benchmarks/learn_reliability.py [--first-seed 0] [--seeds 20] [--method-seeds 50]
        [--ap AP ...] [--sbm SBM ...] [--json FILE] [--jobs 2]
        [--backend local|ray|inline] [--store results/learn_reliability]

1. Both SBMs of ``tasks/pbig_charging_learn.yaml`` learned (``--sbm pbig``, then ``--sbm
   charging``, each alone), then the whole task run from each of the world's 4 starts.
2. The same in the paper's setting (Sec. 5.5): charging first (written with ``--force``: alone
   it cannot reach the task's goal, so it never "helps"), then pbig with ``--compete``.
2b. Both SBMs learned at once, every SBM competing, as in the paper (``--sbm pbig --sbm
   charging``), then every start; beside 1.
3. The three APs of ``tasks/pbig_learn.yaml`` learned one after the other (move_to_box, turn,
   push), each written only if the whole task then does better (as ``ethobt learn`` does without
   ``--force``), then the task run from every start with 3 world seeds the checks never used.
4. The README's learn example, through the real CLI, for seeds 0-9.
5. Wall time of one ``learn --sbm`` to its stopping rule, and episodes to the stopping rule of
   SPRL against Q-learning and Dyna-Q (APs move_to_box and turn), with 95 % intervals.

Every learn call uses the task file's settings (budget, check seeds) and the given seed for the
learner and the world; seeds are listed with each figure.

A slice: ``--first-seed N --seeds K`` (1-3; 5 takes ``--method-seeds`` seeds from N);
``--ap`` runs only 3 and 5, learning these APs (the others stay hand-coded); ``--sbm`` runs
only 1 and 2, learning these SBMs. ``--json FILE`` writes one record per learn call
(``trials``: episodes, ``succeeded``: the stopping rule was met, ``written``) and per final
greedy run (``method: null``, ``trials: 0``).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ethobt.sims  # noqa: E402
from benchmarks import sharding, slices  # noqa: E402
from benchmarks.stats import mean_text, rate_text  # noqa: E402
from ethobt.dsl import registry  # noqa: E402
from ethobt.dsl.loading import LoadedTask, load_task  # noqa: E402
from ethobt.dsl.world import World  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.settings import RunSettings  # noqa: E402
from ethobt.learning import batched, compare, learn_ap, learn_sbm, learn_sbms, save  # noqa: E402
from ethobt.learning.batch_lane import Request  # noqa: E402

TASKS = ROOT / "tasks"
TASK_FILES = ("pbig_charging_learn.yaml", "pbig_learn.yaml")
APS = ("move_to_box", "turn", "push")
SBMS = ("pbig", "charging")
RUN_SEEDS = (100, 101, 102)  # world seeds of the final runs: apart from the check seeds


def world(loaded: LoadedTask, seed: int) -> World:
    """The task's world; in a batched shard, one whose episodes join the batch."""
    spec = loaded.task.world
    made = ethobt.sims.make_world(
        spec.backend, primitives=loaded.task.primitive_table(), seed=seed, **spec.params
    )
    return batched.batchable(made, RunSettings.resolve(loaded.task)) if batched.in_batch() else made


def copy_task(name: str, folder: Path) -> Path:
    path = folder / name
    shutil.copy(TASKS / name, path)
    return path


def runs_from_every_start(path: Path, seeds: tuple[int, ...]) -> list[dict[str, Any]]:
    """The learned task run greedily from every start with every seed: one row per run."""
    loaded = load_task(path)
    w = world(loaded, 0)
    starts = list(registry.world(loaded.task.world.backend).starts)
    interp = Interpreter(loaded.task, path.parent)
    runs = [Request(interp, w, s, st) for st in starts for s in seeds]
    return [
        {"start": r.start, "seed": r.seed, "steps": result.steps, "ok": result.success}
        for r, result in zip(runs, batched.run_many(runs), strict=True)
    ]


def learn_and_keep(
    path: Path, learn: Callable[[LoadedTask, World], Any], seed: int, force: bool = False
) -> dict:
    """One learn call as the CLI makes it: written only if the whole task then does better
    (with ``force``, as ``--force`` does, whenever something was learned)."""
    loaded = load_task(path)
    w = world(loaded, seed)
    clock = time.perf_counter()
    run = learn(loaded, w)
    seconds = time.perf_counter() - clock
    written = False
    if run.edits and (force or compare(loaded, run, w).helps):
        save(loaded, run)
        written = True
    return {
        "method": run.learner.method,
        "episodes": len(run.episodes),
        "successes": sum(e.success for e in run.episodes),
        "primitives": sum(e.steps for e in run.episodes),
        "verified": run.verified,
        "written": written,
        "seconds": seconds,
    }


def both_sbms(job: tuple[int, bool, str]) -> dict:
    """The SBMs (``+``-joined) learned for one seed, alone or pbig with --compete; then the
    whole task from every start. Charging learned first is written with --force: alone it
    reaches no goal of the task (pbig is still unlearned), so it cannot help yet."""
    seed, compete, learned = job
    with tempfile.TemporaryDirectory() as folder:
        path = copy_task("pbig_charging_learn.yaml", Path(folder))
        order = ("charging", "pbig") if compete else ("pbig", "charging")
        order = tuple(sbm for sbm in order if sbm in learned.split("+"))
        calls = {
            sbm: learn_and_keep(
                path,
                lambda lo, w, sbm=sbm: learn_sbm(
                    lo, w, sbm, seed=seed, compete=compete and sbm == "pbig"
                ),
                seed,
                force=compete and sbm == "charging",
            )
            for sbm in order
        }
        rows = runs_from_every_start(path, (load_task(path).task.world.seed,))
    return {"seed": seed, "rows": rows, "calls": calls}


def at_once(seed: int) -> dict:
    """Both SBMs learned at once, every SBM competing (``--sbm pbig --sbm charging``), written
    as ``ethobt learn`` writes; then the whole task from every start."""
    with tempfile.TemporaryDirectory() as folder:
        path = copy_task("pbig_charging_learn.yaml", Path(folder))
        call = learn_and_keep(path, lambda lo, w: learn_sbms(lo, w, SBMS, seed=seed), seed)
        rows = runs_from_every_start(path, (load_task(path).task.world.seed,))
    return {"seed": seed, "rows": rows, "calls": {"+".join(SBMS): call}}


def three_aps(job: tuple[int, str]) -> dict:
    """The APs (``+``-joined) learned in turn for one seed, then every start, 3 world seeds."""
    seed, learned = job
    with tempfile.TemporaryDirectory() as folder:
        path = copy_task("pbig_learn.yaml", Path(folder))
        calls = {
            ap: learn_and_keep(path, lambda lo, w, ap=ap: learn_ap(lo, w, ap, seed=seed), seed)
            for ap in learned.split("+")
        }
        rows = runs_from_every_start(path, RUN_SEEDS)
    return {"seed": seed, "rows": rows, "calls": calls}


def rate(results: list[dict]) -> tuple[int, int]:
    """Final runs reaching the goal, and runs in all."""
    rows = [row for r in results for row in r["rows"]]
    return sum(row["ok"] for row in rows), len(rows)


def records(part: str, results: list[dict], target: str) -> list[dict[str, Any]]:
    """One record per learn call (``target`` is ``ap`` or ``sbm``) and per final greedy run."""
    out = []
    for r in results:
        for name, call in r["calls"].items():
            out.append(slices.record(
                part=part, method=call["method"], **{target: name}, seed=r["seed"], start="all",
                trials=call["episodes"], successes=call["successes"],
                primitives=call["primitives"], succeeded=call["verified"],
                written=call["written"], seconds=call["seconds"],
            ))
        for row in r["rows"]:
            out.append(slices.record(
                part=part, seed=r["seed"], world_seed=row["seed"], start=row["start"],
                trials=0, successes=0, primitives=row["steps"], succeeded=row["ok"],
                learned=sorted(r["calls"]),
            ))
    return out


def readme_example(seed: int) -> dict:
    """``ethobt learn tasks/pbig_learn.yaml --ap move_to_box``, then ``ethobt run`` it."""
    with tempfile.TemporaryDirectory() as folder:
        path = copy_task("pbig_learn.yaml", Path(folder))
        before = path.read_text()
        cmd = ["ethobt", "learn", str(path), "--ap", "move_to_box", "--seed", str(seed)]
        learned = subprocess.run(cmd, capture_output=True, text=True, check=False)
        changed = path.read_text() != before
        runs = [
            subprocess.run(
                ["ethobt", "run", str(path), "--start", start, "--quiet"],
                capture_output=True,
                text=True,
                check=False,
            ).returncode
            for start in ("left", "right", "low_battery", "docked")
        ]
    return {"seed": seed, "exit": learned.returncode, "changed": changed, "runs_ok": runs.count(0)}


def episodes_to_rule(job: tuple[str, str, int]) -> dict:
    method, ap, seed = job
    loaded = load_task(TASKS / "pbig_learn.yaml")
    run = learn_ap(loaded, world(loaded, seed), ap, method=method, seed=seed)
    return {
        "method": method,
        "ap": ap,
        "seed": seed,
        "episodes": len(run.episodes),
        "successes": sum(e.success for e in run.episodes),
        "primitives": sum(e.steps for e in run.episodes),
        "verified": run.verified,
    }


def method_records(rows: list[dict]) -> list[dict[str, Any]]:
    return [
        slices.record(
            part="5", method=r["method"], ap=r["ap"], seed=r["seed"], start="all",
            trials=r["episodes"], successes=r["successes"], primitives=r["primitives"],
            succeeded=r["verified"],
        )
        for r in rows
    ]


PARTS = {"alone": both_sbms, "compete": both_sbms, "together": at_once, "aps": three_aps,
         "readme": readme_example, "methods": episodes_to_rule}  # fmt: skip


def run_part(tagged: tuple[str, Any]) -> dict:
    """One job of part ``tagged[0]`` (the batched run maps every part's jobs at once)."""
    name, job = tagged
    return PARTS[name](job)


def all_records(got: dict[str, list[dict]], drop: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """Every part's records (without the fields in ``drop``, e.g. wall times)."""
    rows = (
        records("1", got["alone"], "sbm") + records("2", got["compete"], "sbm")
        + records("2b", got["together"], "sbm") + records("3", got["aps"], "ap")
        + method_records(got["methods"])
    )  # fmt: skip
    return [{k: v for k, v in r.items() if k not in drop} for r in rows]


def target(name: str, met: bool, text: str) -> None:
    print(f"{'MET   ' if met else 'MISSED'}  {name}: {text}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    slices.add_options(parser, 20)
    parser.add_argument("--method-seeds", type=int, default=50, help="seeds for SPRL vs Q")
    parser.add_argument("--ap", action="append", choices=APS, help="only 3 and 5, this AP")
    parser.add_argument("--sbm", action="append", choices=SBMS, help="only 1 and 2, this SBM")
    sharding.add_options(parser, "learn_reliability")
    sharding.add_batch_options(parser)
    args = parser.parse_args()
    seeds = slices.seed_range(args)
    method_seeds = range(seeds.start, seeds.start + args.method_seeds)
    aps = [ap for ap in APS if ap in (args.ap or APS)] if args.ap or not args.sbm else []
    sbms = [sbm for sbm in SBMS if sbm in (args.sbm or SBMS)] if args.sbm or not args.ap else []
    clock = time.perf_counter()
    files = sharding.digest(*(TASKS / name for name in TASK_FILES))
    learned = "+".join(sbms)
    full = not (args.ap or args.sbm)
    parts: dict[str, tuple[str, Callable[[Any], dict], list[Any]]] = {
        "alone": ("1. both SBMs", both_sbms, [(s, False, learned) for s in seeds] if sbms else []),
        "compete": ("2. --compete", both_sbms, [(s, True, learned) for s in seeds] if sbms else []),
        "together": ("2b. both at once", at_once, list(seeds) if sbms == list(SBMS) else []),
        "aps": ("3. three APs", three_aps, [(s, "+".join(aps)) for s in seeds] if aps else []),
        "readme": ("4. README example", readme_example, list(range(10)) if full else []),
        "methods": ("5. SPRL, Q, Dyna-Q", episodes_to_rule, [
            (m, ap, s) for ap in ("move_to_box", "turn") if ap in aps
            for m in ("sprl", "q", "dyna") for s in method_seeds
        ]),
    }  # fmt: skip

    def run(batch: bool) -> dict[str, list[dict]]:
        with sharding.Shards(args, files) as shards:
            if not batch:
                return {n: shards.map(w, n, fn, j) if j else [] for n, (w, fn, j) in parts.items()}
            tagged = [(n, job) for n, (_, _, jobs) in parts.items() for job in jobs]
            done = shards.map("1-5", "all", run_part, tagged, True) if tagged else []
            return {n: [r for (m, _), r in zip(tagged, done, strict=True) if m == n] for n in parts}

    def output(got: dict[str, list[dict]]) -> str:
        return repr(all_records(got, drop=("seconds",)))

    got = sharding.by_mode(args, run, output, 5.0, "learn_reliability one at a time / batched")
    alone, paper, together, three = got["alone"], got["compete"], got["together"], got["aps"]
    readme, methods = got["readme"], got["methods"]
    slices.write_records(args.json, all_records(got))
    print(
        f"{slices.seeds_text(seeds)} (1-3)" + (", 0-9 (4)" if readme else "")
        + (f", {slices.seeds_text(method_seeds)} (5)" if methods else "") + "; "
        f"{time.perf_counter() - clock:.0f} s on the {args.backend} backend\n"
    )
    if alone:
        report_sbms(alone, paper)
    if together:
        report_together(together, alone)
    if three:
        report_aps(three)
    if readme:
        good = [r for r in readme if r["exit"] == 0 and r["changed"] and r["runs_ok"] == 4]
        target(
            "4. README example changes the file and the result runs (seeds 0-9)",
            len(good) == 10,
            f"{len(good)}/10 (per seed: "
            + ", ".join(f"{r['seed']}:{'ok' if r in good else r}" for r in readme)
            + ")",
        )
    if methods:
        report_methods(methods)


def report_sbms(alone: list[dict], paper: list[dict]) -> None:
    ok, runs = rate(alone)
    target(
        f"1. {' and '.join(alone[0]['calls'])} learned, then run from each of 4 starts (>= 95 %)",
        ok >= 0.95 * runs,
        rate_text(ok, runs),
    )
    ok, runs = rate(paper)
    print(
        f"        2. the same in the paper's setting (charging, then pbig --compete): "
        f"{rate_text(ok, runs)}"
    )
    for label, rows in (("alone", alone), ("--compete", paper)):
        if "pbig" not in rows[0]["calls"]:
            continue
        eps = [r["calls"]["pbig"]["episodes"] for r in rows]
        rule = sum(r["calls"]["pbig"]["verified"] for r in rows)
        print(
            f"           pbig {label}: episodes to the stopping rule {mean_text(eps)} "
            f"(median {statistics.median(eps)}), rule met for {rule}/{len(rows)} seeds"
        )
    for sbm in alone[0]["calls"]:
        times = [r["calls"][sbm]["seconds"] for r in alone]
        print(
            f"        5. wall time of learn --sbm {sbm} to its stopping rule: "
            f"median {statistics.median(times):.2f} s, {min(times):.2f}-{max(times):.2f} s"
        )


def report_together(together: list[dict], alone: list[dict]) -> None:
    """Both SBMs at once beside one at a time: the task's runs, episodes and wall time."""
    ok, runs = rate(together)
    target(
        "2b. both SBMs learned at once (--sbm pbig --sbm charging), then run from each of 4 "
        "starts (>= 95 %)",
        ok >= 0.95 * runs,
        rate_text(ok, runs),
    )
    calls = [next(iter(r["calls"].values())) for r in together]
    eps = [c["episodes"] for c in calls]
    times = [c["seconds"] for c in calls]
    one = [sum(c["episodes"] for c in r["calls"].values()) for r in alone]
    one_t = [sum(c["seconds"] for c in r["calls"].values()) for r in alone]
    print(
        f"           at once: episodes {mean_text(eps)} (median {statistics.median(eps)}), "
        f"rule met {sum(c['verified'] for c in calls)}/{len(calls)}, written "
        f"{sum(c['written'] for c in calls)}/{len(calls)}, wall time median "
        f"{statistics.median(times):.2f} s; one at a time (1.): episodes {mean_text(one)} "
        f"(median {statistics.median(one)}), wall time median {statistics.median(one_t):.2f} s"
    )


def report_aps(three: list[dict]) -> None:
    """Figure 3 over the seeds where every AP asked for was learned (written), and apart from
    it how many seeds kept a hand-coded AP (the learned one refused)."""
    names = list(three[0]["calls"])
    learned = [r for r in three if all(c["written"] for c in r["calls"].values())]
    ok, runs = rate(learned)
    target(
        f"3. {len(names)} learned APs ({', '.join(names)}), whole task, over the "
        f"{len(learned)}/{len(three)} seeds where all were learned (>= 90 % of runs finish)",
        runs > 0 and ok >= 0.9 * runs,
        rate_text(ok, runs),
    )
    kept = len(three) - len(learned)
    ok, runs = rate([r for r in three if r not in learned])
    print(
        f"           {kept}/{len(three)} seeds kept a hand-coded AP"
        + (f"; their whole task: {rate_text(ok, runs)}" if kept else "")
    )
    for ap in names:
        written = sum(r["calls"][ap]["written"] for r in three)
        rule = sum(r["calls"][ap]["verified"] for r in three)
        n = len(three)
        print(f"           {ap}: stopping rule met {rule}/{n}, written {written}/{n}")


def report_methods(methods: list[dict]) -> None:
    budget = load_task(TASKS / "pbig_learn.yaml").task.learning.episodes
    for ap in dict.fromkeys(r["ap"] for r in methods):
        for method in ("sprl", "q", "dyna"):
            rows = [r for r in methods if r["method"] == method and r["ap"] == ap]
            eps = [r["episodes"] for r in rows]
            rule = sum(r["verified"] for r in rows)
            print(
                f"           {ap:11s} {method:4s}: episodes to the stopping rule "
                f"{mean_text(eps)} (median {statistics.median(eps)}), "
                f"rule met {rule}/{len(rows)} (budget {budget})"
            )


if __name__ == "__main__":
    main()

"""Does `ethobt learn` leave a task that works? Measured over many seeds, against targets.

    python benchmarks/learn_reliability.py [--seeds 20] [--method-seeds 50] [--jobs 2]
        [--backend local|ray|inline] [--store results/learn_reliability]

1. Both SBMs of ``tasks/pbig_charging_learn.yaml`` learned (``--sbm pbig``, then ``--sbm
   charging``, each alone), then the whole task run from each of the world's 4 starts.
2. The same in the paper's setting (Sec. 5.5): charging first, then pbig with ``--compete``.
3. The three APs of ``tasks/pbig_learn.yaml`` learned one after the other (move_to_box, turn,
   push), each written only if the whole task then does better (as ``ethobt learn`` does without
   ``--force``), then the task run from every start with 3 world seeds the checks never used.
4. The README's learn example, through the real CLI, for seeds 0-9.
5. Wall time of one ``learn --sbm`` to its stopping rule, and episodes to the stopping rule of
   SPRL against Q-learning and Dyna-Q (APs move_to_box and turn), with 95 % intervals.

Every learn call uses the task file's settings (budget, check seeds) and the given seed for the
learner and the world; seeds are listed with each figure.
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
from benchmarks import sharding  # noqa: E402
from benchmarks.stats import mean_text, rate_text  # noqa: E402
from ethobt.dsl import registry  # noqa: E402
from ethobt.dsl.loading import LoadedTask, load_task  # noqa: E402
from ethobt.dsl.world import World  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.learning import compare, learn_ap, learn_sbm, save  # noqa: E402

TASKS = ROOT / "tasks"
TASK_FILES = ("pbig_charging_learn.yaml", "pbig_learn.yaml")
APS = ("move_to_box", "turn", "push")
RUN_SEEDS = (100, 101, 102)  # world seeds of the final runs: apart from the check seeds


def world(loaded: LoadedTask, seed: int) -> World:
    spec = loaded.task.world
    return ethobt.sims.make_world(
        spec.backend, primitives=loaded.task.primitive_table(), seed=seed, **spec.params
    )


def copy_task(name: str, folder: Path) -> Path:
    path = folder / name
    shutil.copy(TASKS / name, path)
    return path


def runs_from_every_start(path: Path, seeds: tuple[int, ...]) -> tuple[int, int]:
    loaded = load_task(path)
    w = world(loaded, 0)
    starts = list(registry.world(loaded.task.world.backend).starts)
    interp = Interpreter(loaded.task, path.parent)
    ok = sum(interp.run(w, seed=s, start=st).success for st in starts for s in seeds)
    return ok, len(starts) * len(seeds)


def learn_and_keep(path: Path, learn: Callable[[LoadedTask, World], Any], seed: int) -> dict:
    """One learn call as the CLI makes it: written only if the whole task then does better."""
    loaded = load_task(path)
    w = world(loaded, seed)
    clock = time.perf_counter()
    run = learn(loaded, w)
    seconds = time.perf_counter() - clock
    written = False
    if run.edits and compare(loaded, run, w).helps:
        save(loaded, run)
        written = True
    return {
        "episodes": len(run.episodes),
        "verified": run.verified,
        "written": written,
        "seconds": seconds,
    }


def both_sbms(job: tuple[int, bool]) -> dict:
    """Both SBMs learned for one seed, alone or pbig with --compete; then every start."""
    seed, compete = job
    with tempfile.TemporaryDirectory() as folder:
        path = copy_task("pbig_charging_learn.yaml", Path(folder))
        order = ("charging", "pbig") if compete else ("pbig", "charging")
        calls = {
            sbm: learn_and_keep(
                path,
                lambda lo, w, sbm=sbm: learn_sbm(
                    lo, w, sbm, seed=seed, compete=compete and sbm == "pbig"
                ),
                seed,
            )
            for sbm in order
        }
        ok, runs = runs_from_every_start(path, (load_task(path).task.world.seed,))
    return {"seed": seed, "ok": ok, "runs": runs, "calls": calls}


def three_aps(seed: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        path = copy_task("pbig_learn.yaml", Path(folder))
        calls = {
            ap: learn_and_keep(path, lambda lo, w, ap=ap: learn_ap(lo, w, ap, seed=seed), seed)
            for ap in APS
        }
        ok, runs = runs_from_every_start(path, RUN_SEEDS)
    return {"seed": seed, "ok": ok, "runs": runs, "calls": calls}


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
        "verified": run.verified,
    }


def target(name: str, met: bool, text: str) -> None:
    print(f"{'MET   ' if met else 'MISSED'}  {name}: {text}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 for 1-3")
    parser.add_argument("--method-seeds", type=int, default=50, help="seeds for SPRL vs Q")
    sharding.add_options(parser, "learn_reliability")
    args = parser.parse_args()
    seeds = range(args.seeds)
    clock = time.perf_counter()
    files = sharding.digest(*(TASKS / name for name in TASK_FILES))
    with sharding.Shards(args, files) as shards:
        alone = shards.map("1. both SBMs", "alone", both_sbms, [(s, False) for s in seeds])
        paper = shards.map("2. --compete", "compete", both_sbms, [(s, True) for s in seeds])
        aps = shards.map("3. three APs", "aps", three_aps, list(seeds))
        readme = shards.map("4. README example", "readme", readme_example, list(range(10)))
        jobs = [
            (m, ap, s)
            for ap in ("move_to_box", "turn")
            for m in ("sprl", "q", "dyna")
            for s in range(args.method_seeds)
        ]
        methods = shards.map("5. SPRL, Q, Dyna-Q", "methods", episodes_to_rule, jobs)
    print(
        f"seeds 0-{args.seeds - 1} (1-3), 0-9 (4), 0-{args.method_seeds - 1} (5); "
        f"{time.perf_counter() - clock:.0f} s on the {args.backend} backend\n"
    )

    ok, runs = sum(r["ok"] for r in alone), sum(r["runs"] for r in alone)
    target(
        "1. both SBMs learned, then run from each of 4 starts (>= 95 %)",
        ok >= 0.95 * runs,
        rate_text(ok, runs),
    )
    ok, runs = sum(r["ok"] for r in paper), sum(r["runs"] for r in paper)
    print(
        f"        2. the same in the paper's setting (charging, then pbig --compete): "
        f"{rate_text(ok, runs)}"
    )
    for label, rows in (("alone", alone), ("--compete", paper)):
        eps = [r["calls"]["pbig"]["episodes"] for r in rows]
        rule = sum(r["calls"]["pbig"]["verified"] for r in rows)
        print(
            f"           pbig {label}: episodes to the stopping rule {mean_text(eps)} "
            f"(median {statistics.median(eps)}), rule met for {rule}/{len(rows)} seeds"
        )
    ok, runs = sum(r["ok"] for r in aps), sum(r["runs"] for r in aps)
    target(
        "3. three learned APs, whole task (>= 90 % of runs finish)",
        ok >= 0.9 * runs,
        rate_text(ok, runs),
    )
    for ap in APS:
        written = sum(r["calls"][ap]["written"] for r in aps)
        rule = sum(r["calls"][ap]["verified"] for r in aps)
        print(f"           {ap}: stopping rule met {rule}/{len(aps)}, written {written}/{len(aps)}")
    good = [r for r in readme if r["exit"] == 0 and r["changed"] and r["runs_ok"] == 4]
    target(
        "4. README example changes the file and the result runs (seeds 0-9)",
        len(good) == 10,
        f"{len(good)}/10 (per seed: "
        + ", ".join(f"{r['seed']}:{'ok' if r in good else r}" for r in readme)
        + ")",
    )
    for sbm in ("pbig", "charging"):
        times = [r["calls"][sbm]["seconds"] for r in alone]
        print(
            f"        5. wall time of learn --sbm {sbm} to its stopping rule: "
            f"median {statistics.median(times):.2f} s, {min(times):.2f}-{max(times):.2f} s"
        )
    budget = load_task(TASKS / "pbig_learn.yaml").task.learning.episodes
    for ap in ("move_to_box", "turn"):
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

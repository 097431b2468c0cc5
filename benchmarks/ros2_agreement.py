"""Primitives to the goal over ros2 (against ``ethobt ros2 sim``) and directly, per start and seed.

    python benchmarks/ros2_agreement.py [--seeds 0 1 2] [--rate 20] [--noise 0.05]

With motion and sensor noise on (so that the seed matters), each task of the issue runs from
each of its starts: once directly in the kinematic world (``--seed S``, noise in the task's
``world.params``), once over ros2 against a fresh sim node started with the same seed and
noise. Prints both counts and their difference; the lock-step contract (docs/ros2.md) says 0.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from ethobt.base.fileio import write_atomic

ROOT = Path(__file__).resolve().parent.parent
CASES = [("pbig", "left"), ("pbig", "right"), ("pbig_charging", "left"),
         ("pbig_charging", "right"), ("pbig_charging", "low_battery"),
         ("pbig_charging", "docked")]  # fmt: skip


def _ethobt(env: dict[str, str], *args: str) -> str:
    done = subprocess.run([sys.executable, "-m", "cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    return done.stdout + done.stderr


def _steps(out: str) -> str:
    found = re.search(r"(success|failure): .* after (\d+) primitives", out)
    return f"{found.group(2)}{'' if found.group(1) == 'success' else '!'}" if found else "?"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--noise", type=float, default=0.05)
    args = ap.parse_args()
    env = {**os.environ, "ROS_DOMAIN_ID": str(1 + os.getpid() % 100),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONPATH": str(ROOT)}  # fmt: skip
    noise = {"motion_noise": args.noise, "sensor_noise": args.noise / 2}
    flow = ", ".join(f"{k}: {v:g}" for k, v in noise.items())
    folder = Path(tempfile.mkdtemp())
    print(f"{args.rate:g} Hz, {flow}; load {os.getloadavg()[0]:.2f}")
    print(f"{'task':<14} {'start':<12} {'seed':>4} {'direct':>7} {'ros2':>7} {'diff':>5}")
    worst = 0
    for task, start in CASES:
        text = (ROOT / "tasks" / f"{task}_ros2.yaml").read_text()
        over = folder / f"{task}_ros2.yaml"
        write_atomic(over, text.replace("params: {rate: 10}", f"params: {{rate: {args.rate:g}}}"))
        direct = folder / f"{task}.yaml"
        plain = (ROOT / "tasks" / f"{task}.yaml").read_text()
        write_atomic(direct, plain.replace("max_steps:", f"params: {{{flow}}}, max_steps:"))
        for seed in args.seeds:
            a = _steps(_ethobt(env, "run", str(direct), "--start", start, "--seed", str(seed),
                               "--quiet"))  # fmt: skip
            sim = subprocess.Popen(
                [sys.executable, "-m", "cli", "ros2", "sim", "--start", start, "--seed",
                 str(seed), "--rate", f"{args.rate:g}",
                 *(f"--param={k}={v}" for k, v in noise.items())],
                cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True, start_new_session=True,
            )  # fmt: skip
            try:
                assert sim.stderr is not None and sim.stderr.readline().startswith("ethobt ros2")
                b = _steps(_ethobt(env, "run", str(over), "--quiet"))
            finally:
                os.killpg(sim.pid, signal.SIGTERM)
                sim.wait(timeout=30)
            diff = int(b.rstrip("!")) - int(a.rstrip("!")) if "?" not in a + b else None
            worst = max(worst, abs(diff)) if diff is not None else worst
            print(f"{task:<14} {start:<12} {seed:>4} {a:>7} {b:>7} {diff!s:>5}", flush=True)
    print(f"largest |difference|: {worst} primitives ('!': the goal was not reached)")


if __name__ == "__main__":
    main()

"""Soak: 10^6 ticks of tasks/pbig_charging.yaml in one run, printing RSS at every 10^5 ticks.

Twice: through ``Interpreter.run`` in this process, and through ``ethobt run --trace`` (a
gzip trace) in a child process whose RSS is read from /proc while the trace's temporary file
is decompressed as it grows to count its ticks. The PBIG goal is made non-terminal, so that one
run lasts all 10^6 ticks (the robot keeps pushing, searching and charging); the done-means of
issue 13 is RSS growth under 5 MB from 10^5 to 10^6 ticks.

    nice -n 10 python benchmarks/soak.py            # both, 10^6 ticks (minutes)
    nice -n 10 python benchmarks/soak.py --ticks 200000 --only interpreter
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ethobt.base.fileio import write_atomic  # noqa: E402
from ethobt.dsl.loading import load_task  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.observers import EachTick, TickRecord  # noqa: E402

TASK = ROOT / "tasks" / "pbig_charging.yaml"
EVERY = 100_000


def rss_mb(pid: int | str = "self") -> float:
    """Resident set size of a process in MB (from /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def endless_task_text() -> str:
    """The task with its PBIG SBM not terminal (reaching the goal no longer ends the run) and
    a hungrier battery, so that charging and PBIG keep taking turns for ever."""
    text = TASK.read_text(encoding="utf-8")
    marker, world = "  pbig:\n", "seed: 0, max_steps: 600}"
    assert marker in text and world in text
    text = text.replace(world, "seed: 0, max_steps: 600, params: {battery_drain: 0.01}}", 1)
    return text.replace(marker, marker + "    terminal: false\n", 1)


def through_interpreter(task_path: Path, ticks: int) -> list[tuple[int, float]]:
    import ethobt.sims

    loaded = load_task(task_path)
    world = ethobt.sims.make_world(
        "kinematic",
        primitives=loaded.task.primitive_table(),
        seed=0,
        start=None,
        **loaded.task.world.params,
    )
    samples: list[tuple[int, float]] = []

    def sample(record: TickRecord) -> None:
        if record.tick and record.tick % EVERY == 0:
            samples.append((record.tick, rss_mb()))
            print(f"interpreter  tick {record.tick:>9,}  RSS {samples[-1][1]:7.1f} MB", flush=True)

    interp = Interpreter(loaded.task, task_path.parent)
    result = interp.run(world, max_steps=ticks, observers=[EachTick(sample)])
    print(f"interpreter  run ended: {result.reason} after {result.steps:,} ticks", flush=True)
    samples.append((result.steps, rss_mb()))
    return samples


def through_cli(task_path: Path, ticks: int, out: Path) -> list[tuple[int, float]]:
    trace = out / "soak.jsonl.gz"
    cmd = [
        sys.executable,
        str(ROOT / "cli.py"),
        "run",
        str(task_path),
        "--quiet",
        "--max-steps",
        str(ticks),
        "--trace",
        str(trace),
    ]
    child = subprocess.Popen(cmd, env={**os.environ, "PYTHONPATH": str(ROOT)})
    inflate = zlib.decompressobj(16 + zlib.MAX_WBITS)
    lines, read, temp, handle = 0, 0, None, None
    samples: list[tuple[int, float]] = []
    next_mark = EVERY
    while child.poll() is None:
        time.sleep(0.2)
        if temp is None:
            temps = [p for p in out.iterdir() if p.name.startswith(".soak.jsonl.gz.")]
            if not temps:
                continue
            temp = temps[0]
            handle = temp.open("rb")
        assert handle is not None
        chunk = handle.read()
        read += len(chunk)
        lines += inflate.decompress(chunk).count(b"\n")
        tick = lines - 1  # the header line
        if tick >= next_mark:
            try:
                samples.append((tick, rss_mb(child.pid)))
            except (FileNotFoundError, RuntimeError):
                break
            print(f"ethobt run   tick ~{tick:>8,}  RSS {samples[-1][1]:7.1f} MB", flush=True)
            next_mark += EVERY
    if handle is not None:
        handle.close()
    child.wait()
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    size = trace.stat().st_size if trace.exists() else 0
    print(
        f"ethobt run   exit {child.returncode}; peak RSS {peak:.1f} MB over the whole run; "
        f"trace {size / 2**20:.1f} MiB gzip",
        flush=True,
    )
    return samples


def growth(name: str, samples: list[tuple[int, float]]) -> None:
    marks = [(t, r) for t, r in samples if t >= EVERY]
    if len(marks) >= 2:
        (t0, r0), (t1, r1) = marks[0], marks[-1]
        print(
            f"{name}: RSS {r0:.1f} MB at tick {t0:,} -> {r1:.1f} MB at tick {t1:,}: "
            f"growth {r1 - r0:+.1f} MB",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=1_000_000)
    parser.add_argument("--only", choices=["interpreter", "cli"])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        task_path = Path(tmp) / "pbig_charging_endless.yaml"
        write_atomic(task_path, endless_task_text())
        if args.only in (None, "interpreter"):
            growth("Interpreter.run", through_interpreter(task_path, args.ticks))
        if args.only in (None, "cli"):
            growth("ethobt run --trace", through_cli(task_path, args.ticks, Path(tmp)))


if __name__ == "__main__":
    main()

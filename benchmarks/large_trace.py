"""``plot`` and ``replay`` of a large trace part take time proportional to it (issue 24).

    python benchmarks/large_trace.py [--mb 100] [--out /tmp/large-trace]

Synthesises a part of about ``--mb`` MB from a real ``pbig_charging`` run (its tick lines
repeated, renumbered; the header's ``max_steps`` raised to fit) and one a tenth of its size,
then times ``ethobt plot`` and ``ethobt replay --no-serve`` on each in a fresh process under
``/usr/bin/time -v`` (wall and CPU time, peak RSS). MET when the large part costs at most 15
times the CPU of the small one (10 would be exactly proportional; start-up is a constant both
pay; CPU, not wall time, so that other load on the machine does not decide).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ethobt.base.fileio import open_atomic  # noqa: E402

TASK = ROOT / "tasks" / "pbig_charging.yaml"
ALLOWED_RATIO = 15.0


def synthesise(out: Path, megabytes: float, seed_trace: Path) -> int:
    """Write a part of about ``megabytes`` MB built from ``seed_trace``'s ticks; its ticks."""
    lines = seed_trace.read_text(encoding="utf-8").splitlines()
    header, ticks = json.loads(lines[0]), [json.loads(x) for x in lines[1:] if '"tick"' in x[:9]]
    per_tick = sum(len(x) + 1 for x in lines[1 : 1 + len(ticks)]) / len(ticks)
    count = int(megabytes * 1e6 / per_tick)
    header["max_steps"] = count
    with open_atomic(out) as raw:
        raw.write((json.dumps(header) + "\n").encode())
        for n in range(count):
            tick = ticks[n % len(ticks)]
            tick["tick"] = n
            raw.write((json.dumps(tick) + "\n").encode())
    return count


def measured(args: list[str]) -> tuple[float, float, int]:
    """(wall seconds, CPU seconds, peak RSS in kB) of one command in a fresh process."""
    done = subprocess.run(["/usr/bin/time", "-v", *args], capture_output=True, text=True,
                          check=False)  # fmt: skip
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed: {done.stderr[-2000:]}")
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", done.stderr)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    cpu = [float(x) for x in re.findall(r"(?:User|System) time \(seconds\): ([\d.]+)", done.stderr)]
    assert wall is not None and rss is not None and len(cpu) == 2
    hours, minutes, seconds = wall.groups()
    elapsed = int(hours or 0) * 3600 + int(minutes) * 60 + float(seconds)
    return elapsed, sum(cpu), int(rss.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mb", type=float, default=100.0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    work = args.out or Path(tempfile.mkdtemp(prefix="large-trace-"))
    work.mkdir(parents=True, exist_ok=True)
    ethobt = [sys.executable, "-m", "ethobt"]
    seed = work / "seed.jsonl"
    subprocess.run([*ethobt, "run", str(TASK), "--trace", str(seed), "--quiet"], check=False)
    results = {}
    for name, size in (("small", args.mb / 10), ("large", args.mb)):
        part = work / f"{name}.jsonl"
        ticks = synthesise(part, size, seed)
        mb = part.stat().st_size / 1e6
        for command in (["plot", str(part), "--out", str(work / f"plots-{name}")],
                        ["replay", str(part), "--no-serve"]):  # fmt: skip
            wall, cpu, rss = measured([*ethobt, *command])
            results[(name, command[0])] = cpu
            print(f"{command[0]:6s} {name:5s} part: {mb:6.1f} MB, {ticks:6d} ticks: {wall:6.2f} s "
                  f"wall, {cpu:6.2f} s CPU, peak RSS {rss / 1024:6.0f} MiB")  # fmt: skip
    for command in ("plot", "replay"):
        ratio = results[("large", command)] / results[("small", command)]
        verdict = "MET" if ratio <= ALLOWED_RATIO else "MISSED"
        print(f"{command}: CPU large / small = {ratio:.1f} (10x the data; at most "
              f"{ALLOWED_RATIO:.0f}) "
              f"{verdict}")  # fmt: skip


if __name__ == "__main__":
    main()

"""Wall time of ``ethobt validate tasks/pbig.yaml`` against importing its base libraries.

    python benchmarks/validate_time.py [--runs 7] [--ethobt PATH/TO/bin/ethobt]

Runs the two commands side by side, alternating, ``--runs`` times each, and prints each pair,
the medians, their ratio, and MET or MISSED against the target of issue 21: a ratio of at most
``TARGET`` (docs/performance.md). ``--ethobt`` measures another install (an
older checkout's venv); its ``python`` beside it runs the baseline.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASE = "import numpy, pydantic, yaml, ruamel.yaml"
#: the most ``ethobt validate`` may take, as a multiple of the base imports
TARGET = 1.6


def wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--ethobt", default=shutil.which("ethobt") or "ethobt")
    args = parser.parse_args()
    python = str(Path(args.ethobt).with_name("python")) if "/" in args.ethobt else sys.executable
    pairs = [
        (wall([args.ethobt, "validate", "tasks/pbig.yaml"]), wall([python, "-c", BASE]))
        for _ in range(args.runs)
    ]
    for validate, base in pairs:
        print(f"validate {validate:.3f} s   base imports {base:.3f} s")
    v, b = (statistics.median(column) for column in zip(*pairs, strict=True))
    print(f"median: validate {v:.3f} s, base imports {b:.3f} s, ratio {v / b:.2f}")
    verdict = "MET" if v / b <= TARGET else "MISSED"
    print(f"{verdict} validate <= {TARGET}x the base imports: ratio {v / b:.2f}")


if __name__ == "__main__":
    main()

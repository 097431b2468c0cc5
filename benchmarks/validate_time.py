"""Wall time of ``ethobt validate tasks/pbig.yaml`` against importing its base libraries.

    python benchmarks/validate_time.py [--runs 7] [--ethobt PATH/TO/bin/ethobt]

Runs three commands side by side, alternating, ``--runs`` times each: the command, the base
imports, and the floor (the base imports plus typer's app module and one pydantic model, which
every typer command validating with pydantic pays). Prints each row, the medians, the ratios
to the base imports, and MET or MISSED against the target of issue 21: ``validate`` at most
``TARGET`` times the base imports (docs/performance.md). ``--ethobt`` measures another install
(an older checkout's venv); its ``python`` beside it runs the other two.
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
FLOOR = BASE + "\nimport typer.main\nclass M(pydantic.BaseModel):\n    x: int = 0\nM(x=1)"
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
    rows = [
        (
            wall([args.ethobt, "validate", "tasks/pbig.yaml"]),
            wall([python, "-c", BASE]),
            wall([python, "-c", FLOOR]),
        )
        for _ in range(args.runs)
    ]
    for validate, base, floor in rows:
        print(f"validate {validate:.3f} s   base imports {base:.3f} s   floor {floor:.3f} s")
    v, b, f = (statistics.median(column) for column in zip(*rows, strict=True))
    print(f"median: validate {v:.3f} s, base imports {b:.3f} s, floor {f:.3f} s")
    print(f"ratio to the base imports: validate {v / b:.2f}, floor {f / b:.2f}")
    verdict = "MET" if v / b <= TARGET else "MISSED"
    print(f"{verdict} validate <= {TARGET}x the base imports: ratio {v / b:.2f}")


if __name__ == "__main__":
    main()

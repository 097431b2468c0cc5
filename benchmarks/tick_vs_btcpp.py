"""Interpreter ticks per second against BehaviorTree.CPP 4.x, the C++ reference (issue 16).

For chains and in-trees of 4, 40, 400 and 4,000 DBMs (1 SBM, and 10 SBMs from 40 on) of
:mod:`benchmarks.synthetic`, the script builds the C++ harness of ``benchmarks/btcpp/``
against the BT.CPP found under ``--btcpp-prefix``, writes each task's priority encoding as
BT.CPP XML (a ReactiveFallback over the SBMs, per SBM a ReactiveFallback over
``ReactiveSequence(Above x_k, Act k)`` from the goal end back: the py_trees encoding of
``tick_vs_py_trees.py``) and the percept sets as a binary file, checks that ethobt and
BT.CPP select the same action on every set, then times ethobt (percepts as a dict and as
a :class:`~ethobt.dsl.world.PerceptVector`) and BT.CPP in interleaved rounds of one run.

Run: ``python benchmarks/tick_vs_btcpp.py --btcpp-prefix DIR`` (DIR: where BT.CPP is
installed, docs/performance.md says how to build it). Exit status: 0 after the table (the
MET/MISSED lines say how the targets fared), also when ``--btcpp-prefix`` is not given
(the benchmark is then skipped, with a message); 2 when DIR holds no usable BT.CPP (the
harness does not configure or build) or the two systems disagree.
"""

from __future__ import annotations

import argparse
import shutil
import struct
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.synthetic import (  # noqa: E402
    SIZES,
    THRESHOLD,
    Kind,
    SyntheticTask,
    coinciding_stream,
    generate,
    random_stream,
)
from benchmarks.ticking import (  # noqa: E402
    Target,
    as_vectors,
    best_of_rounds,
    ethobt_tick,
    one_round,
    print_targets,
)
from ethobt import Interpreter, load_task  # noqa: E402
from ethobt.base.fileio import write_atomic  # noqa: E402

HARNESS = ROOT / "benchmarks" / "btcpp"
#: (DBMs, lowest ethobt ticks/s over BT.CPP ticks/s) of issue 16.
TARGETS = ((4, 0.2), (40, 0.2), (400, 1.0), (4000, 1.0))


class Unavailable(Exception):
    """The BT.CPP side cannot run; the message says why."""


# ---------------------------------------------------------------------------- BT.CPP side


def build_harness(prefix: Path, build: Path) -> Path:
    """Configure and build ``benchmarks/btcpp`` against the BT.CPP under ``prefix``."""
    if not prefix.is_dir():
        raise Unavailable(f"--btcpp-prefix {prefix}: no such directory")
    if shutil.which("cmake") is None:
        raise Unavailable("cmake is not installed (apt-get install cmake g++)")
    steps = [
        ("configuring", ["cmake", "-S", str(HARNESS), "-B", str(build),
                         "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_PREFIX_PATH={prefix.resolve()}"]),
        ("building", ["cmake", "--build", str(build)]),
    ]  # fmt: skip
    for what, step in steps:
        done = subprocess.run(step, capture_output=True, text=True)
        if done.returncode != 0:
            tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-8:])
            raise Unavailable(
                f"--btcpp-prefix {prefix}: no usable BehaviorTree.CPP 4.x there ({what} "
                f"benchmarks/btcpp against it failed):\n{tail}"
            )
    return build / "btcpp_tick"


def tree_xml(task: SyntheticTask) -> str:
    """The priority encoding of the task as a BT.CPP 4 tree."""
    lines = [
        '<root BTCPP_format="4" main_tree_to_execute="Main">',
        ' <BehaviorTree ID="Main">',
        '  <ReactiveFallback name="sbms">',
    ]
    for j in range(task.n_sbms):
        base = task.offset(j)
        lines.append(f"   <ReactiveFallback name={quoteattr(f's{j}')}>")
        for i in task.priority(j):
            k = base + i
            lines.append(
                f'    <ReactiveSequence name="d{k}"><Above name="pf{k}" slot="{k}"/>'
                f'<Act name="ap{k}" id="{k}"/></ReactiveSequence>'
            )
        lines.append("   </ReactiveFallback>")
    lines += ["  </ReactiveFallback>", " </BehaviorTree>", "</root>", ""]
    return "\n".join(lines)


def write_percepts(path: Path, task: SyntheticTask, stream: Sequence[dict[str, float]]) -> None:
    """int64 sets, int64 percepts, then every set's x_0 .. x_{n-1} as float64."""
    values = np.array([[p[f"x{k}"] for k in range(task.n_dbms)] for p in stream], dtype="<f8")
    write_atomic(path, struct.pack("<qq", *values.shape) + values.tobytes())


class Harness:
    """The running C++ harness for one task: ``check`` and ``time`` commands on its stdin."""

    def __init__(self, exe: Path, tree: Path, percepts: Path):
        self.proc = subprocess.Popen(
            [str(exe), str(tree), str(percepts), repr(THRESHOLD)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    def ask(self, command: str) -> str:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        answer = self.proc.stdout.readline()
        if not answer:
            raise Unavailable(f"the harness stopped on {command!r} (exit {self.proc.wait()})")
        return answer.strip()

    def selections(self) -> list[str | None]:
        return [None if k == "-1" else f"ap{k}" for k in self.ask("check").split()]

    def seconds_per_tick(self, first: int, count: int, budget: float) -> float:
        return float(self.ask(f"time {first} {count} {budget}"))

    def close(self) -> None:
        if self.proc.poll() is None:
            self.ask_quietly("quit")
            self.proc.wait()

    def ask_quietly(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.close()


# ---------------------------------------------------------------------------- one size


@dataclass
class Row:
    kind: Kind
    n_sbms: int
    n_dbms: int
    btcpp_s: float
    vector_s: float  # ethobt, percepts as a PerceptVector
    dict_s: float  # ethobt, percepts as a dict
    agree: float  # on the checked stream (1.0, or the script stops)
    random_agree: float

    @property
    def ratio(self) -> float:
        """ethobt ticks/s (vector path) over BT.CPP ticks/s."""
        return self.btcpp_s / self.vector_s

    @property
    def dict_ratio(self) -> float:
        return self.btcpp_s / self.dict_s


def measure(kind: Kind, n_sbms: int, n_dbms: int, exe: Path, directory: Path, args: Any) -> Row:
    syn = generate(n_sbms, n_dbms, kind, seed=n_sbms + n_dbms)
    interp = Interpreter(load_task(syn.write(directory)).task)
    ours = ethobt_tick(interp)
    checked = coinciding_stream(syn, args.ticks, seed=1)
    randoms = random_stream(syn, args.random_sets, seed=2)
    tree, percepts = directory / f"{syn.name}.xml", directory / f"{syn.name}.bin"
    write_atomic(tree, tree_xml(syn))
    write_percepts(percepts, syn, [*checked, *randoms])
    vectors = as_vectors(syn, [*checked, *randoms])
    harness = Harness(exe, tree, percepts)
    try:
        theirs = harness.selections()
        for t, p in enumerate(checked):  # the check before timing: same action on every set
            mine, vector = ours(p), ours(vectors[t])
            if not mine == vector == theirs[t]:
                raise Unavailable(
                    f"{syn.name}: set {t}: ethobt selects {mine} (dict) / {vector} (vector), "
                    f"BT.CPP {theirs[t]}"
                )
        n = len(checked)
        random_agree = sum(
            ours(vectors[n + t]) == theirs[n + t] for t in range(len(randoms))
        ) / max(len(randoms), 1)
        timed = args.timing_sets  # the first sets, cycled: in cache, as a world's fresh percepts
        btcpp_s, vector_s, dict_s = best_of_rounds(
            args.rounds,
            [
                lambda: harness.seconds_per_tick(0, timed, args.budget),
                lambda: one_round(ours, vectors[:timed], args.budget),
                lambda: one_round(ours, checked[:timed], args.budget),
            ],
        )
    finally:
        harness.close()
    return Row(kind, n_sbms, n_dbms, btcpp_s, vector_s, dict_s, 1.0, random_agree)


# ---------------------------------------------------------------------------- report


def table(rows: Sequence[Row], markdown: bool) -> Table:
    out = Table(
        title="ethobt interpreter vs BehaviorTree.CPP: one tick (same percepts, same selections)",
        box=box.MARKDOWN if markdown else box.SIMPLE_HEAVY,
    )
    heads = [
        "shape", "SBMs", "DBMs", "BT.CPP ticks/s", "ethobt ticks/s (vector)",
        "ethobt ticks/s (dict)", "ratio (vector)", "ratio (dict)", "BT.CPP µs",
        "ethobt µs (vector)", "agree", "agree (random)",
    ]  # fmt: skip
    for h in heads:
        out.add_column(h, justify="left" if h == "shape" else "right")
    for r in rows:
        out.add_row(
            r.kind, str(r.n_sbms), f"{r.n_dbms:,}", f"{1 / r.btcpp_s:,.0f}",
            f"{1 / r.vector_s:,.0f}", f"{1 / r.dict_s:,.0f}", f"{r.ratio:.2f}",
            f"{r.dict_ratio:.2f}", f"{r.btcpp_s * 1e6:.2f}", f"{r.vector_s * 1e6:.2f}",
            f"{r.agree:.0%}", f"{r.random_agree:.0%}",
        )  # fmt: skip
    return out


def targets(rows: Sequence[Row]) -> list[Target]:
    """One line per size of issue 16: the lowest ratio (vector path) over shapes and SBMs."""
    out: list[Target] = []
    for n, want in TARGETS:
        what = f"ethobt / BT.CPP ticks/s >= {want} at {n:,} DBMs (vector path)"
        at = [r for r in rows if r.n_dbms == n]
        if not at:
            out.append((what, None, "not measured"))
            continue
        worst = min(at, key=lambda r: r.ratio)
        dict_worst = min(r.dict_ratio for r in at)
        out.append(
            (what, worst.ratio >= want,
             f"lowest {worst.ratio:.2f} ({worst.kind}, {worst.n_sbms} SBMs); dict path lowest "
             f"{dict_worst:.2f}")
        )  # fmt: skip
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--btcpp-prefix", type=Path, help="where BT.CPP 4.x is installed")
    parser.add_argument("--ticks", type=int, default=100, help="percept sets checked per task")
    parser.add_argument("--random-sets", type=int, default=200, help="unconstrained sets")
    parser.add_argument("--timing-sets", type=int, default=8, help="sets cycled while timing")
    parser.add_argument("--budget", type=float, default=0.1, help="seconds per timing round")
    parser.add_argument("--rounds", type=int, default=5, help="timing rounds (best is kept)")
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    parser.add_argument("--max-dbms", type=int, default=4000, help="skip larger sizes (quick run)")
    args = parser.parse_args(argv)
    console = Console(width=250)
    if args.btcpp_prefix is None:
        console.print(
            "tick_vs_btcpp: skipped, no --btcpp-prefix given (build BehaviorTree.CPP 4.x as "
            "docs/performance.md says, then pass its install prefix)"
        )
        return 0
    rows: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            exe = build_harness(args.btcpp_prefix, Path(tmp) / "build")
            version = subprocess.run(
                [str(exe), "--version"], capture_output=True, text=True
            ).stdout.strip()
            for kind in ("chain", "tree"):
                for n_sbms, n_dbms in SIZES:
                    if n_sbms > 10 or n_dbms > args.max_dbms:
                        continue
                    rows.append(measure(kind, n_sbms, n_dbms, exe, Path(tmp), args))
                    r = rows[-1]
                    console.log(f"{r.kind} {r.n_sbms}x{r.n_dbms}: {r.ratio:.2f}x BT.CPP")
        except Unavailable as exc:
            console.print(f"tick_vs_btcpp: {exc}", highlight=False)
            return 2
    console.print(table(rows, args.markdown))
    print_targets(console, targets(rows))
    console.print(
        f"python {sys.version.split()[0]}, numpy {np.__version__}, BehaviorTree.CPP {version}; "
        f"selections checked on {args.ticks} percept sets, timed on a cycle of "
        f"{args.timing_sets}, best of {args.rounds} interleaved rounds of {args.budget} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

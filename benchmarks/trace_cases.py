"""The tally of issue 24's trace cases: how many end cleanly (one line, the documented status,
no traceback, within 60 s), per surface, on this checkout or another one.

    python benchmarks/trace_cases.py [--tree PATH]

``--tree`` runs the same cases on another checkout's ``ethobt`` (e.g. the commit before the
fix, unpacked with ``git archive``); the cases themselves are those of
``tests/test_trace_reader_total.py`` and ``tests/test_trace_limits.py`` of this checkout.
"""

from __future__ import annotations

import argparse
import gzip
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from types import ModuleType

HERE = Path(__file__).resolve().parent.parent
TIMEOUT = 60
#: a task of 31,276 DBMs sharing one PF and AP, under the 1 MB task file limit
HUGE = ('ethobt: 1\nname: huge\nperception: {p: "1"}\naction_patterns: {a: {repeat: [TURN_L]}}\n'
        "sbms: {s: {dbms: [\n" + "".join(f"{{name: d{i},pf: p,ap: a}},\n" for i in range(31_276))
        + "]}}\n")  # fmt: skip


def _module(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, HERE / "tests" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _cli(tree: Path, args: list[str], limit: int | None = None) -> tuple[int, str]:
    """One command in a fresh process of the tree's ethobt: (status, stderr+stdout)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}

    def small_files() -> None:
        if limit is not None:
            import resource

            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    try:
        done = subprocess.run([sys.executable, "-m", "ethobt", *args], capture_output=True,
                              text=True, env=env, timeout=TIMEOUT, preexec_fn=small_files,
                              check=False, cwd=tree)  # fmt: skip
    except subprocess.TimeoutExpired:
        return -1, "timed out"
    return done.returncode, (done.stderr + done.stdout).strip()


def _clean(code: int, out: str, status: int) -> bool:
    return code == status and "\n" not in out and "Traceback" not in out and "Aborted" not in out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tree", type=Path, default=HERE)
    tree = parser.parse_args().tree.resolve()
    sys.path.insert(0, str(tree))  # the case modules import the tree's cli and tests.conftest
    work = Path(tempfile.mkdtemp(prefix="trace-cases-"))
    pbig = str(tree / "tasks" / "pbig.yaml")
    total = _module("test_trace_reader_total")
    limits = _module("test_trace_limits")
    tally: dict[str, Counter[str]] = {}

    from ethobt.base.fileio import write_atomic  # the tree's one writer

    def case(surface: str, ok: bool) -> None:
        tally.setdefault(surface, Counter())["clean" if ok else "not clean"] += 1

    plain = work / "t.jsonl"
    _cli(tree, ["run", pbig, "--start", "right", "--trace", str(plain), "--quiet"])
    recorded = [json.loads(line) for line in plain.read_text().splitlines()]
    packed = gzip.compress(plain.read_bytes(), mtime=0)
    for i, (_, change, _) in enumerate(total.CASES):  # headers and lines
        lines = json.loads(json.dumps(recorded))
        change(lines)
        bad = work / f"bad-{i}.jsonl"
        write_atomic(bad, "".join(json.dumps(x) + "\n" for x in lines))
        for args in (["replay", str(bad), "--no-serve"], ["replay", str(bad), "--check"],
                     ["plot", str(bad), "--out", str(work / "plots")]):  # fmt: skip
            case("headers and lines", _clean(*_cli(tree, args), 2))
    for i, fraction in enumerate(limits.CUTS):  # compressed traces
        cut = work / f"cut{i}.jsonl.gz"
        write_atomic(cut, packed[: max(1, int(len(packed) * fraction))])
        for args in (["plot", str(cut), "--out", str(work)], ["replay", str(cut), "--no-serve"]):
            case("compressed", _clean(*_cli(tree, args), 2))
    middle = len(packed) // 2
    corrupt = work / "corrupt.jsonl.gz"
    write_atomic(corrupt, packed[:middle] + bytes(b ^ 0x5A for b in packed[middle : middle + 64])
                        + packed[middle + 64 :])  # fmt: skip
    case("compressed", _clean(*_cli(tree, ["replay", str(corrupt), "--no-serve"]), 2))
    bomb = work / "bomb.jsonl.gz"
    write_atomic(bomb, limits._members(b"0" * (16 << 20), 96))
    blank = work / "blank.jsonl.gz"
    write_atomic(blank, limits._members(b"\n" * (16 << 20), 38))
    for args in (["plot", str(bomb), "--out", str(work)], ["replay", str(bomb), "--check"],
                 ["show-tree", pbig, "--at", str(bomb)],
                 ["plot", str(blank), "--out", str(work)]):  # fmt: skip
        case("compressed", _clean(*_cli(tree, args), 2))
    rotated = work / "rot" / "r.jsonl.gz"  # rotated parts
    rotated.parent.mkdir()
    _cli(tree, ["run", pbig, "--start", "right", "--trace", str(rotated), "--quiet",
                "--trace-part-mb", "0.02"])  # fmt: skip
    for part in sorted(rotated.parent.glob("r.*.jsonl.gz")):
        code, out = _cli(tree, ["plot", str(part), "--out", str(work / f"p-{part.name}")])
        case("rotated parts", code == 0)
    big = work / "big.json"  # documented limits
    write_atomic(big, json.dumps({"box.seen": True, "pad": "x" * 50_000_000}))
    case("limits", _clean(*_cli(tree, ["show-tree", pbig, "--at", str(big)]), 2))
    header = json.loads(json.dumps(recorded))
    header[0]["max_steps"] = 10**9
    steps = work / "steps.jsonl"
    write_atomic(steps, "".join(json.dumps(x) + "\n" for x in header))
    case("limits", _clean(*_cli(tree, ["replay", str(steps), "--check"]), 2))
    case("limits", _clean(*_cli(tree, ["run", pbig, "--max-steps", "1000000000000"]), 2))
    huge = work / "huge.yaml"  # 31,276 DBMs sharing one PF and AP: under the 1 MB file limit
    write_atomic(huge, HUGE)
    code, out = _cli(tree, ["show-tree", str(huge), "--format", "svg", "--out", str(work / "x")])
    case("limits", code in (0, 2) and "Traceback" not in out)
    secret = work / "secret.yaml"  # replay --check and a planted task_file
    write_atomic(secret, "password: hunter2\n")
    planted = json.loads(json.dumps(recorded))
    planted[0]["task_file"] = str(secret)
    leak = work / "leak.jsonl"
    write_atomic(leak, "".join(json.dumps(x) + "\n" for x in planted))
    code, out = _cli(tree, ["replay", str(leak), "--check"])
    case("replay --check task file", _clean(code, out, 1) and "hunter2" not in out)
    for trace in ("full.jsonl", "full.jsonl.gz"):  # exit statuses
        out_path = work / "full" / trace
        out_path.parent.mkdir(exist_ok=True)
        code, out = _cli(tree, ["run", pbig, "--start", "right", "--trace", str(out_path),
                                "--quiet"], limit=3_000)  # fmt: skip
        case("full disk, SIGTERM", _clean(code, out, 3) and not out_path.exists())
    spin = work / "spin" / "spin.yaml"
    spin.parent.mkdir()
    write_atomic(spin, limits.SPIN)
    for trace in ("t.jsonl", "t.jsonl.gz"):
        child = subprocess.Popen([sys.executable, "-m", "ethobt", "run", str(spin), "--trace",
                                  str(spin.parent / trace)], env={**os.environ,
                                  "PYTHONPATH": str(tree)}, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, cwd=tree)  # fmt: skip
        deadline = time.monotonic() + TIMEOUT
        while not any(".tmp" in p.name for p in spin.parent.iterdir()):
            if child.poll() is not None or time.monotonic() > deadline:
                break
            time.sleep(0.02)
        child.terminate()
        _, err = child.communicate(timeout=TIMEOUT)
        left = sorted(p.name for p in spin.parent.iterdir() if p.name != "spin.yaml")
        case("full disk, SIGTERM", child.returncode == 143 and not left and "\n" not in err.strip())
    for surface, counts in tally.items():
        tried = sum(counts.values())
        print(f"{surface:28s} {counts['clean']:3d} of {tried:3d} clean")


if __name__ == "__main__":
    main()

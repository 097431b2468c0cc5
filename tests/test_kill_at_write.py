"""SIGKILL at every write point of `learn`, `imitate train` and `run --trace`: every file is left
old or new, never broken; the task YAML and its .ltm.json are both old or both new.

Each trial forks this (already imported) process, sets ETHOBT_KILL_AT_WRITE=k so that
ethobt.base.fileio kills the child at its k-th write point, and inspects the files; k runs from 1
until a child finishes unkilled, so every write point of the command is hit once.
"""

from __future__ import annotations

import os
import shutil
import signal
from collections.abc import Callable
from pathlib import Path

import rich.progress  # noqa: F401  (imported once here, not in every forked child)
import typer

import ethobt.learning  # noqa: F401
import ethobt.rnnpb.plots  # noqa: F401
import ethobt.sims.kinematic  # noqa: F401
import ethobt.views.plots  # noqa: F401
from cli import app
from ethobt.base import fileio
from ethobt.base.fileio import clean_temporaries, recover
from tests.conftest import TASKS

Snapshot = dict[str, bytes | None]


def _run(args: list[str], cwd: Path, kill_at: int | None) -> bool:
    """Run the CLI in a forked child; True if it was killed (False: it finished)."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 70
        try:
            os.chdir(cwd)
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 1)
            os.dup2(null, 2)
            os.environ.pop(fileio.KILL_ENV, None)
            os.environ["SOURCE_DATE_EPOCH"] = "0"  # a trace's header time: the same every run
            if kill_at is not None:
                os.environ[fileio.KILL_ENV] = str(kill_at)
            fileio._write_points = 0
            result = typer.main.get_command(app).main(args=args, standalone_mode=False)
            code = result if isinstance(result, int) else 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        assert os.WTERMSIG(status) == signal.SIGKILL
        return True
    assert os.WEXITSTATUS(status) in (0, 1), f"{args} exited {os.WEXITSTATUS(status)}"
    return False


def _snapshot(directory: Path, names: list[str]) -> Snapshot:
    return {n: (directory / n).read_bytes() if (directory / n).exists() else None for n in names}


def _every_kill(
    tmp_path: Path,
    prepare: Callable[[Path], None],
    args: list[str],
    names: list[str],
    together: tuple[str, ...] = (),
) -> int:
    """Kill ``args`` at each write point in turn; returns the number of write points."""
    reference = tmp_path / "reference"
    reference.mkdir()
    prepare(reference)
    old = _snapshot(reference, names)
    assert not _run(args, reference, None)
    new = _snapshot(reference, names)
    assert any(old[n] != new[n] for n in names)
    k = 0
    while True:
        k += 1
        trial = tmp_path / f"kill{k}"
        trial.mkdir()
        prepare(trial)
        if not _run(args, trial, k):
            assert _snapshot(trial, names) == new
            return k - 1
        after = _snapshot(trial, names)
        for n in names:
            assert after[n] in (old[n], new[n]), f"write point {k}: {n} is broken"
        recover(trial / names[0])
        pair = _snapshot(trial, list(together))
        assert pair in ({n: old[n] for n in together}, {n: new[n] for n in together}), k
        clean_temporaries(trial)
        assert not [p.name for p in trial.iterdir() if p.name.endswith(".tmp")], k
        assert k < 60, "the command never finished"


def test_learn_leaves_yaml_and_ltm_both_old_or_both_new(tmp_path: Path) -> None:
    base = tmp_path / "base"
    base.mkdir()
    shutil.copy(TASKS / "pbig_learn.yaml", base / "t.yaml")
    learn = ["learn", "t.yaml", "--ap", "move_to_box", "--seed", "2"]
    assert not _run([*learn, "--episodes", "1"], base, None)  # the "old" state has an LTM
    names = ["t.yaml", "t.ltm.json", "t.yaml.bak", "t.yaml.bak.1", "t.move_to_box.png"]

    def prepare(directory: Path) -> None:
        for n in names:
            if (base / n).exists():
                shutil.copy(base / n, directory / n)

    args = [*learn, "--episodes", "2", "--resume"]
    points = _every_kill(tmp_path, prepare, args, names, together=("t.yaml", "t.ltm.json"))
    assert points >= 8


def test_imitate_train_never_leaves_a_broken_model(tmp_path: Path) -> None:
    demo = tmp_path / "demo.csv"
    rows = ["sequence,q0,q1"]
    for name, (a, b) in {"A": (0.2, 0.8), "B": (0.8, 0.2)}.items():
        rows += [
            f"{name},{0.5 + (a - 0.5) * t / 19:.4f},{0.5 + (b - 0.5) * t / 19:.4f}"
            for t in range(20)
        ]
    demo.write_text("\n".join(rows) + "\n")
    train = [
        "imitate",
        "train",
        str(demo),
        "--out",
        "arm.npz",
        "--iterations",
        "3",
        "--networks",
        "1",
        "--hidden",
        "4",
        "--context",
        "2",
        "--t-start",
        "2",
        "--t-trans",
        "5",
    ]
    base = tmp_path / "base"
    base.mkdir()
    assert not _run([*train, "--seed", "0"], base, None)

    def prepare(directory: Path) -> None:
        for n in ("arm.npz", "arm.png"):
            shutil.copy(base / n, directory / n)

    points = _every_kill(tmp_path, prepare, [*train, "--seed", "1"], ["arm.npz", "arm.png"])
    assert points >= 6


def test_run_trace_is_old_or_new_plain_and_gzipped(tmp_path: Path) -> None:
    names = ["run.jsonl", "run.jsonl.gz"]

    def prepare(directory: Path) -> None:
        for n in names:
            (directory / n).write_bytes(b"the previous trace\n")

    task = str(TASKS / "pbig.yaml")
    args = ["run", task, "--quiet", "--max-steps", "20", "--trace", "run.jsonl"]
    (tmp_path / "plain").mkdir()
    assert _every_kill(tmp_path / "plain", prepare, args, names) >= 3
    gz = ["run", task, "--quiet", "--max-steps", "20", "--trace", "run.jsonl.gz"]
    (tmp_path / "gz").mkdir()
    assert _every_kill(tmp_path / "gz", prepare, gz, names) >= 3

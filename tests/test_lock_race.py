"""The learn lock under races: of two processes started together on one task exactly one
writes and the other exits 4, for 100 pairs at once; and processes that take and release one
lock in a loop (the holder removes the file as another opens it) never hold it together."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

from ethobt.base.errors import EXIT_LOCKED, LockHeld
from ethobt.base.fileio import Transaction, locked

PAIRS = 100


def _fork(body: Callable[[], int]) -> int:
    """A child process running ``body``; it exits with its result (70 on an exception)."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 70
        try:
            code = body()
        finally:
            os._exit(code)
    return pid


def _wait(fd: int) -> None:
    """Block until the other end of the pipe is closed (a barrier for every child at once)."""
    while os.read(fd, 1):
        pass


def test_of_100_simultaneous_pairs_exactly_one_writes_and_the_other_exits_4(
    tmp_path: Path,
) -> None:
    tasks = [tmp_path / f"t{i}.yaml" for i in range(PAIRS)]
    for task in tasks:
        task.write_text("old\n")
    go_r, go_w = os.pipe()
    release_r, release_w = os.pipe()

    def learn(task: Path) -> Callable[[], int]:
        def body() -> int:
            os.close(go_w)
            os.close(release_w)
            _wait(go_r)
            try:
                with locked(task):
                    with Transaction() as tx:
                        tx.stage(task, f"written by {os.getpid()}\n")
                    _wait(release_r)  # hold the lock until the parent has seen every refusal
            except LockHeld as err:
                return err.exit_code
            return 0
        return body

    children = {_fork(learn(task)): task for task in tasks for _ in range(2)}
    os.close(go_r)
    os.close(release_r)
    os.close(go_w)  # every child starts now
    codes: dict[int, int] = {}
    deadline = time.monotonic() + 30
    while len(codes) < PAIRS and time.monotonic() < deadline:  # the refused ones end first
        pid, status = os.waitpid(-1, os.WNOHANG)
        if pid:
            codes[pid] = os.waitstatus_to_exitcode(status)
        else:
            time.sleep(0.01)
    os.close(release_w)
    for pid in children:
        if pid not in codes:
            codes[pid] = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    for task in tasks:
        pair = sorted((codes[p], p) for p, t in children.items() if t == task)
        assert [code for code, _ in pair] == [0, EXIT_LOCKED], (task.name, pair)
        assert task.read_text() == f"written by {pair[0][1]}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(t.name for t in tasks)


def test_taking_and_releasing_one_lock_in_a_loop_never_overlaps(tmp_path: Path) -> None:
    task = tmp_path / "t.yaml"
    task.write_text("x\n")
    log = tmp_path / "log"
    go_r, go_w = os.pipe()

    def churn() -> int:
        os.close(go_w)
        _wait(go_r)
        held = 0
        fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        while held < 20:
            try:
                with locked(task):
                    os.write(fd, f"in {os.getpid()}\n".encode())
                    time.sleep(0.0005)
                    os.write(fd, f"out {os.getpid()}\n".encode())
                held += 1
            except LockHeld:
                time.sleep(0.0001)
        return 0

    pids = [_fork(churn) for _ in range(8)]
    os.close(go_r)
    os.close(go_w)
    assert [os.waitstatus_to_exitcode(os.waitpid(p, 0)[1]) for p in pids] == [0] * 8
    lines = log.read_text().splitlines()
    assert len(lines) == 8 * 20 * 2
    for enter, leave in zip(lines[::2], lines[1::2], strict=True):
        assert enter.startswith("in ") and leave == "out " + enter[3:], (enter, leave)

"""The one writer (ethobt.base.fileio): atomic, symlinks, modes, read-only, backups, temporaries,
transactions and the learn lock."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ethobt.base import fileio
from ethobt.base.errors import LockHeld, PathError
from ethobt.base.fileio import Transaction, keep_backup, locked, open_atomic, recover, write_atomic
from tests.conftest import ROOT


def test_write_atomic_replaces_and_keeps_the_mode(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    target.write_text("old")
    target.chmod(0o640)
    write_atomic(target, "new")
    assert target.read_text() == "new"
    assert target.stat().st_mode & 0o777 == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_new_file_gets_the_umask_mode_not_0600(tmp_path: Path) -> None:
    write_atomic(tmp_path / "new.txt", b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "new.txt").stat().st_mode & 0o777 == 0o666 & ~umask


def test_a_symlink_is_written_through_to_its_target(tmp_path: Path) -> None:
    real = tmp_path / "real.yaml"
    real.write_text("old")
    link = tmp_path / "link.yaml"
    link.symlink_to(real)
    write_atomic(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_a_read_only_file_is_refused_and_left_alone(tmp_path: Path) -> None:
    target = tmp_path / "ro.txt"
    target.write_text("mine")
    target.chmod(0o444)
    with pytest.raises(PathError, match="read-only; not overwritten"):
        write_atomic(target, "theirs")
    assert target.read_text() == "mine"


def test_a_directory_or_fifo_target_is_refused(tmp_path: Path) -> None:
    with pytest.raises(PathError, match="is a directory"):
        write_atomic(tmp_path, "x")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(PathError, match="not a regular file"):
        write_atomic(fifo, "x")


def test_an_error_while_writing_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), open_atomic(target) as fh:
        fh.write(b"half")
        raise RuntimeError("crash in the middle")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]


def test_temporaries_of_dead_processes_are_cleaned_by_the_next_write(tmp_path: Path) -> None:
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        check=True,
        capture_output=True,
        text=True,
    )
    pid = int(dead.stdout)
    stale = tmp_path / fileio.temporary_name("a.txt", pid, "deadbeef")
    stale.write_text("left by a killed run")
    mine = tmp_path / fileio.temporary_name("a.txt", os.getpid(), "cafecafe")  # a live writer's
    mine.write_text("in progress")
    write_atomic(tmp_path / "a.txt", "x")
    assert not stale.exists() and mine.exists()


def test_bak_keeps_the_users_original_and_three_generations(tmp_path: Path) -> None:
    target = tmp_path / "t.yaml"
    for version in range(5):
        keep_backup(target, f"v{version}".encode())
    assert (tmp_path / "t.yaml.bak").read_text() == "v0"  # never overwritten
    assert [(tmp_path / f"t.yaml.bak.{g}").read_text() for g in (1, 2, 3)] == ["v4", "v3", "v2"]
    assert not (tmp_path / "t.yaml.bak.4").exists()


def test_a_transaction_replaces_all_its_files_or_none(tmp_path: Path) -> None:
    a, b = tmp_path / "a.yaml", tmp_path / "a.ltm.json"
    a.write_text("a0")
    b.write_text("b0")
    with pytest.raises(RuntimeError), Transaction() as tx:
        tx.stage(a, "a1")
        raise RuntimeError("failed before the commit")
    assert (a.read_text(), b.read_text()) == ("a0", "b0")
    with Transaction() as tx:
        tx.stage(a, "a1")
        tx.stage(b, "b1")
    assert (a.read_text(), b.read_text()) == ("a1", "b1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.ltm.json", "a.yaml"]


def test_recover_finishes_a_journal_a_killed_process_left(tmp_path: Path) -> None:
    a, b = tmp_path / "a.yaml", tmp_path / "a.ltm.json"
    a.write_text("a0")
    b.write_text("b0")
    dead = int(
        subprocess.run(
            [sys.executable, "-c", "import os; print(os.getpid())"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    tb = tmp_path / fileio.temporary_name(b.name, dead, "0badcafe")
    tb.write_text("b1")  # a was already moved into place when the process died
    a.write_text("a1")
    journal = tmp_path / fileio.journal_name(a.name, dead)
    record = {"ethobt_journal": 2, "owner": str(a), "pid": dead, "random": "0badcafe",
              "targets": [str(a), str(b)]}
    journal.write_text(json.dumps(record))
    recover(a)
    assert (a.read_text(), b.read_text()) == ("a1", "b1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.ltm.json", "a.yaml"]


def test_a_second_lock_is_refused_at_once_naming_the_holder(tmp_path: Path) -> None:
    task = tmp_path / "t.yaml"
    task.write_text("x")
    with locked(task):
        with pytest.raises(LockHeld, match=f"being written by process {os.getpid()}"):
            with locked(task):
                pass
    with locked(task):  # released: taken again
        pass
    assert [p.name for p in tmp_path.iterdir()] == ["t.yaml"]


def test_a_lock_held_by_another_process_is_refused(tmp_path: Path) -> None:
    task = tmp_path / "t.yaml"
    task.write_text("x")
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from ethobt.base.fileio import locked\n"
            "with locked(sys.argv[1]):\n print('held', flush=True); time.sleep(30)",
            str(task),
        ],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with pytest.raises(LockHeld, match=f"process {holder.pid}"):
            with locked(task):
                pass
    finally:
        holder.kill()
        holder.wait()
    with locked(task):  # a killed holder leaves no stale lock
        pass

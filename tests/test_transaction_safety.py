"""A transaction nobody else can steer: planted journals, lock files and look-alike temporaries
change nothing, and a full disk is exit 3 with no temporary left (docs/files.md)."""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ethobt.sims
from cli import app
from ethobt import learning
from ethobt.base import fileio
from ethobt.base.errors import EXIT_BAD_INPUT, EXIT_OS, PathError
from ethobt.base.fileio import Transaction, journal_name, temporary_name, write_atomic
from ethobt.dsl.loading import load_task
from ethobt.learning.results import LearnRun
from tests.conftest import TASKS

LEARN = ["--ap", "move_to_box", "--seed", "2", "--episodes", "1"]


@pytest.fixture(scope="module")
def dead_pid() -> int:
    """The PID of a process that has ended."""
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    return int(done.stdout)


@pytest.fixture
def task(tmp_path: Path) -> Iterator[Path]:
    """``work/t.yaml`` beside ``outside/bashrc``, a file no transaction of t.yaml may touch."""
    (tmp_path / "work").mkdir()
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "bashrc").write_text("the user's own file\n")
    path = tmp_path / "work" / "t.yaml"
    shutil.copy(TASKS / "pbig_learn.yaml", path)
    yield path
    assert (tmp_path / "outside" / "bashrc").read_text() == "the user's own file\n"


def _record(task: Path, pid: int, targets: object, random: object = "0badcafe",
            owner: str = "t.yaml") -> str:
    """A journal's text; names in ``targets`` are taken beside ``task``."""
    if isinstance(targets, list):
        targets = [str(task.with_name(t)) if isinstance(t, str) and "/" not in t else t
                   for t in targets]
    return json.dumps({"ethobt_journal": 2, "owner": str(task.with_name(owner)), "pid": pid,
                       "random": random, "targets": targets})


JournalCase = Callable[[Path, int], Path]


def _planted(text: Callable[[Path, int], str], name: str | None = None) -> JournalCase:
    def plant(task: Path, pid: int) -> Path:
        journal = task.with_name(name or journal_name(task.name, pid))
        journal.write_text(text(task, pid))
        evil = task.with_name(temporary_name("t.yaml", pid, "0badcafe"))
        evil.write_text("planted content\n")
        return journal
    return plant


def _symlinked(task: Path, pid: int) -> Path:
    journal = task.with_name(journal_name(task.name, pid))
    real = task.parent.parent / "outside" / "journal.json"
    real.write_text(_record(task, pid, ["t.yaml"]))
    journal.symlink_to(real)
    return journal


JOURNALS: list[tuple[str, JournalCase, str]] = [
    ("names a file outside", _planted(lambda t, p: _record(
        t, p, ["t.yaml", str(t.parent.parent / "outside" / "bashrc")])), "not t.yaml's"),
    ("names ../", _planted(lambda t, p: _record(t, p, ["t.yaml", f"{t.parent}/../t.ltm.json"])),
     "not t.yaml's"),
    ("names another task", _planted(lambda t, p: _record(t, p, ["t.yaml", "u.yaml"])),
     "not t.yaml's"),
    ("names a relative path", _planted(lambda t, p: _record(t, p, ["t.yaml", "x"]).replace(
        json.dumps(str(t.with_name("x"))), '"t.ltm.json"')), "not t.yaml's"),
    ("garbage", _planted(lambda t, p: "\x00{{not json"), "not a journal"),
    ("garbage pairs", _planted(lambda t, p: _record(t, p, [[1, 2], None])),
     "not a list that starts with t.yaml"),
    ("not an object", _planted(lambda t, p: "[1, 2]"), "not an ethobt journal"),
    ("another owner", _planted(lambda t, p: _record(t, p, ["u.yaml"], owner="u.yaml")),
     "another task"),
    ("another pid", _planted(lambda t, p: _record(t, p + 1, ["t.yaml"])),
     "another task or process"),
    ("a bad marker", _planted(lambda t, p: _record(t, p, ["t.yaml"], "../../x")),
     "marker"),
    ("a name without a pid", _planted(lambda t, p: _record(t, p, ["t.yaml"]),
                                      ".t.yaml.x.journal.json"), "no process id"),
    ("a symlink", _symlinked, "not a regular file"),
    ("the old format, absolute pairs", _planted(lambda t, p: json.dumps({"replace": [
        [str(t.with_name(".x.tmp")), str(t.parent.parent / "outside" / "bashrc")]]}),
        f"{fileio.LEGACY_JOURNAL_PREFIX}1.json"), "older ethobt, or planted"),
]


@pytest.mark.parametrize(("plant", "fragment"), [c[1:] for c in JOURNALS],
                         ids=[c[0] for c in JOURNALS])
def test_a_planted_journal_is_refused_in_one_line_and_moves_nothing(
    task: Path, dead_pid: int, plant: JournalCase, fragment: str
) -> None:
    journal = plant(task, dead_pid)
    before = {p.name: p.read_bytes() for p in task.parent.iterdir() if p.is_file()}
    result = CliRunner().invoke(app, ["learn", str(task), *LEARN])
    assert result.exit_code == EXIT_BAD_INPUT, result.stderr
    line = result.stderr.strip()
    assert "\n" not in line and "nothing moved" in line and fragment in line, line
    assert journal.name in line and "Traceback" not in result.stderr
    assert {p.name: p.read_bytes() for p in task.parent.iterdir() if p.is_file()} == before


def test_a_journal_of_a_live_process_or_another_task_is_left_alone(
    task: Path, dead_pid: int
) -> None:
    live = task.with_name(journal_name(task.name, os.getpid()))
    live.write_text("in progress")
    other = task.with_name(journal_name("u.yaml", dead_pid))
    other.write_text(_record(task, dead_pid, ["u.yaml"], owner="u.yaml"))
    fileio.recover(task)
    assert live.read_text() == "in progress" and other.exists()


def test_a_symlink_where_the_journal_goes_is_replaced_not_followed(task: Path) -> None:
    bashrc = task.parent.parent / "outside" / "bashrc"
    task.with_name(journal_name(task.name, os.getpid())).symlink_to(bashrc)
    with Transaction() as tx:
        tx.stage(task, "name: x\n")
    assert task.read_text() == "name: x\n"
    assert sorted(p.name for p in task.parent.iterdir()) == ["t.yaml"]


def test_a_transaction_takes_only_files_of_its_own_task(task: Path) -> None:
    with pytest.raises(ValueError, match="not a file of"), Transaction() as tx:
        tx.stage(task, "a")
        tx.stage(task.parent.parent / "outside" / "bashrc", "b")
    assert sorted(p.name for p in task.parent.iterdir()) == ["t.yaml"]


LOCKS: list[tuple[str, Callable[[Path], None], str]] = [
    ("a symlink to the user's file",
     lambda lock: lock.symlink_to(lock.parent.parent / "outside" / "bashrc"), "is a symlink"),
    ("a dangling symlink", lambda lock: lock.symlink_to(lock.parent / "new"), "is a symlink"),
    ("a FIFO", lambda lock: os.mkfifo(lock), "is not a regular file"),
    ("a directory", lambda lock: lock.mkdir(), "cannot lock"),
]


@pytest.mark.parametrize(("plant", "fragment"), [c[1:] for c in LOCKS],
                         ids=[c[0] for c in LOCKS])
def test_a_planted_lock_file_is_never_followed(
    task: Path, plant: Callable[[Path], None], fragment: str
) -> None:
    lock = task.with_name(".t.yaml.lock")
    plant(lock)
    result = CliRunner().invoke(app, ["learn", str(task), *LEARN])
    assert result.exit_code == EXIT_OS, result.stderr
    line = result.stderr.strip()
    assert "\n" not in line and fragment in line and "Traceback" not in line, line
    assert not (task.parent / "new").exists()
    assert lock.is_symlink() or lock.exists()  # left as it was, for the user to look at


def test_only_temporaries_ethobt_made_are_removed(task: Path, dead_pid: int) -> None:
    ours = task.with_name(temporary_name("t.yaml", dead_pid, "deadbeef"))
    ours.write_text("left by a killed ethobt")
    alike = [task.with_name(f".t.yaml.{dead_pid}.deadbeef.tmp"),  # ethobt's old naming
             task.with_name(f".t.yaml.{dead_pid}.{'0' * 16}.tmp")]  # a failed check
    for other in alike:
        other.write_text("another program's")
    link = task.with_name(temporary_name("t.yaml", dead_pid, "cafecafe"))
    link.symlink_to(task.parent.parent / "outside" / "bashrc")
    write_atomic(task, "name: x\n")
    fileio.recover(task)
    assert not ours.exists()
    assert all(o.read_text() == "another program's" for o in alike) and link.is_symlink()


@pytest.fixture(scope="module")
def learned(tmp_path_factory: pytest.TempPathFactory) -> LearnRun:
    """One cheap learning run of pbig_learn's move_to_box (what ``learn`` writes back)."""
    path = tmp_path_factory.mktemp("learned") / "t.yaml"
    shutil.copy(TASKS / "pbig_learn.yaml", path)
    loaded = load_task(path)
    spec = loaded.task.world
    world = ethobt.sims.make_world(spec.backend, primitives=loaded.task.primitive_table(),
                                   seed=2, **spec.params)
    run = learning.learn_ap(loaded, world, "move_to_box", episodes=1, seed=2)
    world.close()
    assert run.new_text != loaded.document.text
    return run


@pytest.mark.parametrize("full", ["t.yaml", "t.yaml.bak", "t.ltm.json", "journal"])
def test_a_full_disk_is_exit_3_and_leaves_the_files_as_they_were(
    task: Path, learned: LearnRun, monkeypatch: pytest.MonkeyPatch, full: str
) -> None:
    real = fileio._temporary

    def on_a_full_disk(path: Path, random: str | None = None) -> tuple[int, Path]:
        fd, tmp = real(path, random)
        if path.name == full or (full == "journal" and path.name.endswith(".journal.json")):
            os.dup2(os.open("/dev/full", os.O_WRONLY), fd)  # its writes fail with ENOSPC
        return fd, tmp

    monkeypatch.setattr(fileio, "_temporary", on_a_full_disk)
    before = task.read_bytes()
    with pytest.raises(PathError) as caught:
        learning.save(load_task(task), learned)
    assert caught.value.exit_code == EXIT_OS and os.strerror(errno.ENOSPC) in str(caught.value)
    assert task.read_bytes() == before and not (task.parent / "t.ltm.json").exists()
    assert not [p.name for p in task.parent.iterdir() if p.name.startswith(".")]


def test_learn_on_a_full_disk_exits_3(task: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = os.write

    def full(fd: int, data: bytes) -> int:
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".t.yaml.lock"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    monkeypatch.setattr(os, "write", full)
    result = CliRunner().invoke(app, ["learn", str(task), *LEARN])
    assert result.exit_code == EXIT_OS, result.stderr
    assert result.stderr.strip() == f"{task}: cannot lock: {os.strerror(errno.ENOSPC)}"
    assert sorted(p.name for p in task.parent.iterdir()) == ["t.yaml"]


def test_a_journal_through_a_symlinked_task_is_finished(tmp_path: Path, dead_pid: int) -> None:
    real = tmp_path / "real" / "t.yaml"
    real.parent.mkdir()
    real.write_text("old\n")
    link = tmp_path / "mine.yaml"  # the LTM goes beside the name the user gave
    link.symlink_to(real)
    ltm = tmp_path / "mine.ltm.json"
    for target, new in ((real, "new\n"), (ltm, "{}\n")):
        target.with_name(temporary_name(target.name, dead_pid, "0badcafe")).write_text(new)
    journal = real.with_name(journal_name("t.yaml", dead_pid))
    journal.write_text(json.dumps({"ethobt_journal": 2, "owner": str(real), "pid": dead_pid,
                                   "random": "0badcafe", "targets": [str(real), str(ltm)]}))
    fileio.recover(link)
    assert (real.read_text(), ltm.read_text()) == ("new\n", "{}\n") and not journal.exists()


@pytest.mark.parametrize("dangling", [False, True])
@pytest.mark.parametrize("name", ["t.yaml.bak", "t.yaml.bak.1"])
def test_a_symlink_planted_as_a_backup_is_never_written_through(
    task: Path, name: str, dangling: bool
) -> None:
    outside = task.parent.parent / "outside" / ("new" if dangling else "bashrc")
    if name.endswith(".1"):
        task.with_name("t.yaml.bak").write_text("the original\n")
    task.with_name(name).symlink_to(outside)
    fileio.keep_backup(task, b"previous\n")
    assert not outside.exists() if dangling else outside.read_text() == "the user's own file\n"

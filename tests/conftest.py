"""Shared helpers for the tests: small tasks built from dicts, the repository paths."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

import ethobt.sims  # noqa: F401  (registers the built-in world backends)
from ethobt.dsl.checks import check_references
from ethobt.dsl.spec import Task

ROOT = Path(__file__).resolve().parent.parent
TASKS = ROOT / "tasks"


def make_task(sbms: dict[str, Any], perception: dict[str, str], **extra: Any) -> Task:
    """A validated task whose every DBM runs one shared ``noop`` action pattern."""
    data: dict[str, Any] = {
        "ethobt": 1,
        "name": "t",
        "perception": perception,
        "action_patterns": {"noop": {"repeat": ["TURN_L"]}},
        "sbms": sbms,
        **extra,
    }
    task = Task.model_validate(data)
    assert check_references(task) == []
    return task


@pytest.fixture
def chain_task() -> Task:
    """The PBIG chain of Sec. 2.3: search -> move_to_box -> turn -> push, PFs read percepts."""
    names = ["search", "move_to_box", "turn", "push"]
    return make_task(
        {"pbig": {"dbms": [{"name": n, "pf": f"pf_{n}", "ap": "noop"} for n in names]}},
        {f"pf_{n}": f"p.{n}" for n in names},
    )


@contextmanager
def served(*args: str, timeout: float = 20.0) -> Iterator[str]:
    """Run ``ethobt ARGS`` (a ``--serve`` or ``replay`` command on port 0) and yield the
    monitor's address once it listens; stop it with Ctrl-C (SIGINT) afterwards."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cli", *args, "--port", "0"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        assert proc.stderr is not None
        deadline = time.monotonic() + timeout
        address = None
        while address is None and time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line and proc.poll() is not None:
                break
            if line.startswith("monitor: "):
                address = line.split()[1]
        assert address, (
            f"the monitor did not start: {proc.stderr.read() if proc.poll() is not None else ''}"
        )
        yield address
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def terminated(proc: subprocess.Popen[str], timeout: float = 60.0) -> str:
    """SIGTERM to ``proc``, then its stderr once it has ended (killed if it outlives
    ``timeout``, so that no test leaves a process behind)."""
    try:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return str(err)

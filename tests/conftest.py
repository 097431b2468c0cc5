"""Shared helpers for the tests: small tasks built from dicts, the repository paths."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import sims  # noqa: F401  (registers the built-in world backends)
from ethobt.spec import Task, check_references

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

"""Each command pays for what it uses: ``validate`` and ``run`` of a task without rnnpb
patterns load neither the RNNPB network, the shards, torch, ray, matplotlib nor the web server,
and ``import ethobt`` loads only its base (docs/performance.md)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.conftest import ROOT, TASKS

HEAVY = (
    *("ethobt.rnnpb", "ethobt.scale", "torch", "ray", "matplotlib", "starlette", "uvicorn"),
    *("networkx", "gymnasium", "pybullet"),
)

_LOADED = """
import json, sys
sys.argv = ["ethobt", *sys.argv[1:]]
from ethobt.cli import app
try:
    app()
except SystemExit:
    pass
print(json.dumps(sorted(sys.modules)))
"""


def loaded_by(*args: str) -> set[str]:
    """The modules loaded once ``ethobt ARGS`` has run (its output is the last line)."""
    done = subprocess.run(
        [sys.executable, "-c", _LOADED, *args], capture_output=True, text=True, cwd=ROOT
    )
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.splitlines()[-1]))


def _of(packages: tuple[str, ...], modules: set[str]) -> set[str]:
    return {m for m in modules if any(m == p or m.startswith(p + ".") for p in packages)}


COMMANDS = [
    ("validate", str(TASKS / "pbig.yaml")),
    ("run", str(TASKS / "pbig.yaml"), "--quiet"),
]


@pytest.mark.parametrize("args", COMMANDS, ids=lambda a: a[0])
def test_validate_and_run_load_no_heavy_module(args: tuple[str, ...]) -> None:
    modules = loaded_by(*args)
    assert _of(HEAVY, modules) == set()


def test_validate_builds_no_other_command_and_loads_no_rich() -> None:
    modules = loaded_by("validate", str(TASKS / "pbig.yaml"))
    others = ("run", "learn", "show", "traces", "imitate")
    assert _of(tuple(f"ethobt.cli.{name}" for name in others), modules) == set()
    assert _of(("rich",), modules) == set()


def test_importing_ethobt_loads_only_its_base() -> None:
    code = "import json, sys, ethobt; print(json.dumps(sorted(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    ours = {m for m in json.loads(done.stdout) if m.startswith("ethobt")}
    assert ours == {"ethobt", "ethobt.base", "ethobt.base.errors", "ethobt.base.version"}


def test_the_api_names_load_on_first_use() -> None:
    import ethobt

    assert ethobt.Interpreter.__module__ == "ethobt.engine.interpreter"
    assert set(ethobt.__all__) <= set(dir(ethobt))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = ethobt.nope  # type: ignore[attr-defined]

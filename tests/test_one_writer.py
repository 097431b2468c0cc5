"""Nothing in the project opens a file for writing except ethobt/base/fileio.py (the one writer)."""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import ROOT

SOURCES = [
    *ROOT.glob("ethobt/**/*.py"),
    *ROOT.glob("sims/**/*.py"),
    *ROOT.glob("benchmarks/*.py"),
    ROOT / "cli.py",
]
WRITER = ROOT / "ethobt" / "fileio.py"
WRITE_METHODS = {"write_text", "write_bytes", "mkstemp", "NamedTemporaryFile", "to_csv"}


def _writes(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.Call):
            continue
        name = (
            node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
        )
        modes = [
            a.value
            for a in node.args[1:2] + [k.value for k in node.keywords if k.arg == "mode"]
            if isinstance(a, ast.Constant) and isinstance(a.value, str)
        ]
        first = node.args[0] if node.args else None
        # an open handle of fileio's, or an in-memory buffer
        to_path = not (isinstance(first, ast.Name) and first.id in ("fh", "raw", "buffer"))
        if name in WRITE_METHODS or (name == "open" and any(set(m) & set("wax+") for m in modes)):
            found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name}")
        numpy = isinstance(node.func, ast.Attribute) and getattr(node.func.value, "id", "") == "np"
        saves = name in ("savefig", "imsave") or (numpy and name.startswith("save"))
        if saves and to_path:
            found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name}")
    return found


def test_only_fileio_opens_files_for_writing() -> None:
    offenders = [w for path in SOURCES if path != WRITER for w in _writes(path)]
    assert offenders == []

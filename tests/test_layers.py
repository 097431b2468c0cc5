"""ethobt's packages stand in layers that only look down, with no import cycle (docs/layout.md).

Every import counts: at module level, inside a function, or under ``TYPE_CHECKING``.
"""

from __future__ import annotations

import ast
import os
from collections.abc import Iterator, Mapping
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Package prefix -> layer, bottom (0) to top. A module belongs to its longest prefix.
LAYERS: Mapping[str, int] = {
    "ethobt.base": 0,
    "ethobt.dsl": 1,
    "ethobt.engine": 2,
    "ethobt.learning": 3,
    "ethobt.traces": 3,
    "ethobt.scale": 3,
    "ethobt.views": 4,
    "ethobt.monitor": 4,
    "ethobt.sims": 5,
    "ethobt.rnnpb": 5,
    "ethobt.ros2": 5,
    "ethobt.cli": 6,
    "ethobt": 6,  # the package itself: the Python API, beside the CLI
    "cli": 6,
}
#: Plug-ins: they plug into the layers below through the registry, as a user's package does,
#: and never import each other.
PLUGINS = ("ethobt.sims", "ethobt.rnnpb", "ethobt.ros2")


def modules(root: Path) -> dict[str, Path]:
    """Every module of ``ethobt`` (the ``sims`` plug-in as ``ethobt.sims``) and ``cli``."""
    found = {"cli": root / "cli.py"} if (root / "cli.py").exists() else {}
    for path in _python_files(root / "ethobt"):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _python_files(top: Path) -> list[Path]:
    """Every ``.py`` below ``top``, through the ``ethobt/sims`` link to ``sims/``."""
    return sorted(
        Path(folder, name)
        for folder, _, names in os.walk(top, followlinks=True)
        for name in names
        if name.endswith(".py")
    )


def imports(name: str, path: Path, known: Mapping[str, Path]) -> Iterator[tuple[str, int]]:
    """The ethobt modules ``name`` imports, with the line of each import."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield from _known(alias.name, node.lineno, known)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                yield from _known(sub if sub in known else base, node.lineno, known)


def _known(module: str, line: int, known: Mapping[str, Path]) -> Iterator[tuple[str, int]]:
    while module and module not in known:
        module = module.rpartition(".")[0]
    if module:
        yield module, line


def layer(module: str) -> tuple[str, int]:
    prefix = max((p for p in LAYERS if module == p or module.startswith(p + ".")), key=len)
    return prefix, LAYERS[prefix]


def violations(root: Path) -> list[str]:
    """Upward imports, imports between plug-ins, and import cycles, one line each."""
    known = modules(root)
    graph: nx.DiGraph[str] = nx.DiGraph()
    found = []
    for name, path in known.items():
        graph.add_node(name)
        home, rank = layer(name)
        for target, line in imports(name, path, known):
            if target == name:
                continue
            graph.add_edge(name, target)
            there, target_rank = layer(target)
            where = f"{path.relative_to(root)}:{line}: {name} imports {target}"
            if target_rank > rank:
                found.append(f"{where}, a higher layer ({there})")
            elif there in PLUGINS and home in PLUGINS and there != home:
                found.append(f"{where}, another plug-in")
    for cycle in nx.simple_cycles(graph):
        found.append("import cycle: " + " -> ".join([*cycle, cycle[0]]))
    return found


def test_every_import_looks_down_and_none_makes_a_cycle() -> None:
    assert violations(ROOT) == []


def test_every_module_has_a_layer() -> None:
    assert all(layer(name) for name in modules(ROOT))
    folders = {p.parent for p in _python_files(ROOT / "ethobt")}
    named = {ROOT / Path(*p.split(".")) for p in LAYERS}
    assert all(any(f == n or n in f.parents for n in named) for f in folders)


def _tree(root: Path, files: Mapping[str, str]) -> Path:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


@pytest.mark.parametrize(
    "files, expected",
    [
        (
            {
                "ethobt/base/errors.py": "from ethobt.engine import loop\n",
                "ethobt/engine/loop.py": "",
            },
            "ethobt.base.errors imports ethobt.engine.loop, a higher layer (ethobt.engine)",
        ),
        (
            {
                "ethobt/dsl/a.py": "def f():\n    from ethobt.dsl import b\n",
                "ethobt/dsl/b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                "    from ethobt.dsl.a import f\n",
            },
            "import cycle:",
        ),
        (
            {"ethobt/sims/w.py": "from ..rnnpb import net\n", "ethobt/rnnpb/net.py": ""},
            "ethobt.sims.w imports ethobt.rnnpb.net, another plug-in",
        ),
    ],
    ids=["upward", "cycle through a lazy and a type-checking import", "plug-in to plug-in"],
)
def test_the_check_finds_an_upward_import_a_cycle_and_a_plugin_import(
    tmp_path: Path, files: Mapping[str, str], expected: str
) -> None:
    found = violations(_tree(tmp_path, files))
    assert len(found) == 1 and expected in found[0]

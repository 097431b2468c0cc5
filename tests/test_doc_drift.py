"""Docs that cannot drift: every YAML snippet of the docs is valid, every cited file and name
exists.

A ```yaml block with ``ethobt:`` at its top level is a whole task file: it must load as
``ethobt validate`` loads it. Any other ```yaml block must be marked on the line before it:
``<!-- fragment -->``, a part of a task file whose every top-level key is a task key and
validates as that key's model; or ``<!-- fragment: KEY -->``, the value (or part of the
value) of the task key ``KEY``, e.g. ``<!-- fragment: action_patterns -->``.
A file path (``ethobt/engine/patterns.py``, ``docs/x.md``, ``tasks/x.yaml``, a Markdown link;
``tests/test_rnnpb_*.py`` and ``case_{0,10}.png`` must match at least one file each) or a
dotted name (``ethobt.engine.interpreter.Interpreter``) cited in a doc, or in a docstring or
comment of ``ethobt/``, ``sims/`` or ``cli.py``, must exist: a module that imports, an
attribute that resolves, an entry-point group of ``pyproject.toml`` (``ethobt.worlds``), a file
or folder in the repository. Gymnasium ids (``ethobt/PBIG-kinematic-v0``) are not paths. A short
cross-reference in a docstring (``:class:`Evaluation```, ``:mod:`.records```) must resolve
from its module as Sphinx would resolve it.
"""

from __future__ import annotations

import ast
import importlib
import io
import re
import tokenize
import tomllib
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest
from pydantic import TypeAdapter

from ethobt import validate
from ethobt.dsl.spec import Task
from ethobt.dsl.yamlio.reader import load_yaml
from tests.conftest import ROOT

DOCS = sorted([*ROOT.glob("docs/**/*.md"), ROOT / "README.md"])
SOURCES = sorted(
    p
    for p in [*ROOT.glob("ethobt/**/*.py"), *ROOT.glob("sims/*.py"), ROOT / "cli.py"]
    if "ethobt/sims/" not in p.as_posix()  # the symlink to sims/, read once as sims/
)

YAML_BLOCK = re.compile(r"(<!--\s*fragment(?::\s*(\w+))?\s*-->\s*\n)?```yaml\n(.*?)```", re.S)
TOP_FOLDERS = "ethobt|docs|tests|tasks|sims|schemas|benchmarks|demos|\\.ci"
PATH = re.compile(rf"(?<![\w./-])(?:{TOP_FOLDERS})/(?:[\w./*-]|{{[\w,]+}})*(?:[\w/*]|{{[\w,]+}})")
GYM_ID = re.compile(r"-v\d+$")
BRACES = re.compile(r"{([\w,]+)}")
DOTTED = re.compile(r"(?<![\w./-])ethobt(?:\.\w+)+")
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
#: a Sphinx cross-reference in a docstring: :class:`Name`, :meth:`~.module.Class.method`
ROLE = re.compile(r":(?:mod|class|func|meth|attr|data|exc):`~?([\w.]+)`")
#: suffixes that make a dotted match a file name (``ethobt.schema.json``), not a Python name
FILE_SUFFIXES = (".json", ".py", ".md", ".yaml", ".npz", ".dev")


ENTRY_POINT_GROUPS = set(
    tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"][
        "entry-points"
    ]
)


def _yaml_blocks() -> Iterator[tuple[str, bool, str | None, str]]:
    """(where, marked as a fragment, the key it is the value of, the block's text)."""
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        for match in YAML_BLOCK.finditer(text):
            line = text.count("\n", 0, match.start(3)) + 1
            where = f"{doc.relative_to(ROOT)}:{line}"
            yield where, match.group(1) is not None, match.group(2), match.group(3)


BLOCKS = list(_yaml_blocks())


def _validate_as(key: str, value: object, where: str) -> None:
    assert key in Task.model_fields, f"{where}: no task key {key!r}"
    TypeAdapter(Task.model_fields[key].annotation).validate_python(value)


@pytest.mark.parametrize(("where", "fragment", "key", "text"), BLOCKS, ids=[b[0] for b in BLOCKS])
def test_every_yaml_block_of_the_docs_is_a_valid_task_or_a_valid_marked_fragment(
    where: str, fragment: bool, key: str | None, text: str, tmp_path: Path
) -> None:
    file = tmp_path / "block.yaml"
    file.write_text(text, encoding="utf-8")
    data = load_yaml(file).plain()
    if not fragment:
        assert "ethobt" in data, f"{where}: not a whole task file: mark it '<!-- fragment -->'"
        assert validate(file) == [], where
    elif key is None:
        for part, value in data.items():
            _validate_as(part, value, where)
    else:
        _validate_as(key, data, where)


def _docstrings_and_comments(path: Path) -> Iterator[tuple[int, str]]:
    """The docstrings (module, classes, functions) and the comments of a Python file."""
    source = path.read_text(encoding="utf-8")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            first = node.body[0] if node.body else None
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                yield first.lineno, first.value.value
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string


def _texts() -> Iterator[tuple[Path, int, str]]:
    for doc in DOCS:
        yield doc, 1, doc.read_text(encoding="utf-8")
    for source in SOURCES:
        for line, text in _docstrings_and_comments(source):
            yield source, line, text


def _defined_in(module: ModuleType, attr: str) -> bool:
    """The module defines ``attr``, or exports it in ``__all__``: not a name it only imports."""
    value = getattr(module, attr)
    home = getattr(value, "__module__", None)
    if attr in getattr(module, "__all__", ()) or not callable(value) or home is None:
        return True
    return bool(home == module.__name__)


def _resolves(name: str) -> bool:
    """A module that imports, or an attribute (a dataclass or pydantic field too) of one that
    it defines (``ethobt.dsl.yamlio.document.TaskFileError`` is only imported there)."""
    if name in ENTRY_POINT_GROUPS:
        return True
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        rest = parts[cut:]
        if rest and hasattr(module, rest[0]) and not _defined_in(module, rest[0]):
            return False
        obj: object = module
        for attr in rest:
            fields = {
                *getattr(obj, "__dataclass_fields__", ()),
                *getattr(obj, "model_fields", ()),
                *getattr(obj, "__annotations__", ()),
            }
            if not hasattr(obj, attr) and attr not in fields:
                return False
            obj = getattr(obj, attr, None)
        return True
    return False


def _exists(cited: str) -> bool:
    """A file or folder; with ``*`` or ``{a,b}``, every alternative matches at least one."""
    alternatives = [cited]
    while any(BRACES.search(a) for a in alternatives):
        alternatives = [
            a[: m.start()] + choice + a[m.end() :]
            for a in alternatives
            if (m := BRACES.search(a)) is not None
            for choice in m.group(1).split(",")
        ]
    return all(any(ROOT.glob(a)) if "*" in a else (ROOT / a).exists() for a in alternatives)


def _module_name(path: Path) -> str | None:
    """The dotted name a source file imports as (``sims/x.py`` as ``ethobt.sims.x``)."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    if parts[0] == "sims":
        parts = ("ethobt", *parts)
    elif parts[0] != "ethobt":
        return None  # cli.py
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _attribute_chain(obj: object, names: list[str]) -> bool:
    for attr in names:
        if not hasattr(obj, attr):
            return False
        obj = getattr(obj, attr)
    return True


def _role_resolves(target: str, module_name: str) -> bool:
    """A short cross-reference resolves as Sphinx reads it: ``.x`` from the module's package
    (``.records`` in ``ethobt/traces/__init__.py``), else a name of the module, of one of its
    classes (``:meth:`reset``` in a class's docstring), or an importable dotted name."""
    module = importlib.import_module(module_name)
    if target.startswith("."):
        package = module_name if hasattr(module, "__path__") else module_name.rpartition(".")[0]
        return _resolves(package + target)
    first, *rest = target.split(".")
    if hasattr(module, first):
        return _attribute_chain(getattr(module, first), rest)
    classes = [v for v in vars(module).values() if isinstance(v, type)]
    if any(_attribute_chain(c, [first, *rest]) for c in classes):
        return True
    return _resolves(target)


def _cited() -> Iterator[tuple[str, str, bool]]:
    """(where, what, exists) for every path and dotted name the texts cite."""
    for path, first, text in _texts():
        for match in PATH.finditer(text):
            where = f"{path.relative_to(ROOT)}:{first + text.count(chr(10), 0, match.start())}"
            cited = match.group(0).rstrip(".")
            if not GYM_ID.search(cited):
                yield where, cited, _exists(cited)
        for match in DOTTED.finditer(text):
            name = match.group(0).rstrip(".")
            if text[match.end() :].startswith(FILE_SUFFIXES) or name.endswith(FILE_SUFFIXES):
                continue
            where = f"{path.relative_to(ROOT)}:{first + text.count(chr(10), 0, match.start())}"
            yield where, name, _resolves(name)
        module_name = _module_name(path) if path.suffix == ".py" else None
        if module_name is not None:
            for match in ROLE.finditer(text):
                if match.group(1).startswith("ethobt."):
                    continue  # checked as a dotted name above
                where = f"{path.relative_to(ROOT)}:{first + text.count(chr(10), 0, match.start())}"
                yield where, match.group(0), _role_resolves(match.group(1), module_name)
        if path.suffix == ".md":
            for match in LINK.finditer(text):
                target = match.group(1)
                if "://" in target or target.startswith("mailto:"):
                    continue
                where = f"{path.relative_to(ROOT)}:{1 + text.count(chr(10), 0, match.start())}"
                yield where, target, (path.parent / target).exists()


def test_every_file_and_name_the_docs_docstrings_and_comments_cite_exists() -> None:
    missing = [f"{where}: {what}" for where, what, exists in _cited() if not exists]
    assert not missing, "cited but missing:\n" + "\n".join(missing)


def test_the_citation_check_sees_a_missing_file_and_a_missing_name() -> None:
    assert (ROOT / "ethobt/engine/patterns.py").exists() and _resolves("ethobt.engine.patterns")
    assert not _resolves("ethobt.engine.no_such_module")
    assert not _resolves("ethobt.traces.reader.no_such_function")
    assert _resolves("ethobt.base.errors.TaskFileError") and _resolves("ethobt.load_task")
    assert not _resolves("ethobt.dsl.yamlio.document.TaskFileError")  # imported there only
    assert _role_resolves(".records", "ethobt.traces")
    assert _role_resolves("Evaluation.signals", "ethobt.engine.values")
    assert not _role_resolves(".trace", "ethobt.traces")
    assert not _role_resolves("NoSuchClass", "ethobt.engine.values")
    assert [m.group(0) for m in PATH.finditer("see `docs/nothing.md`, and tasks/a.yaml.")] == [
        "docs/nothing.md",
        "tasks/a.yaml",
    ]
    assert _exists("tests/test_rnnpb_*.py") and _exists("docs/{dsl,files}.md")
    assert not _exists("docs/{dsl,nothing}.md") and not _exists("tests/test_nothing_*.py")

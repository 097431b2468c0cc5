"""Property tests (hypothesis): the expression compiler, the YAML loader, the write-back splice
and the invariants of eqs. (1)-(5) of the ASM paper."""

from __future__ import annotations

import io
import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from ethobt.dsl.expr.compiler import compile_expression
from ethobt.dsl.loading import load_task
from ethobt.dsl.yamlio.edit import Edit, apply_edits, write_back
from ethobt.dsl.yamlio.reader import load_yaml
from ethobt.engine.motivation import DbmGraph, dbm_values, sbm_value, select_dbm

PERCEPTS = {"a": 0.5, "b": -2.0, "c.d": 3.0, "e": 0.0}
Ref = Callable[[dict[str, float]], float]
Gen = tuple[str, Ref]
FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# --- the expression compiler -----------------------------------------------------------------

leaves: st.SearchStrategy[Gen] = st.one_of(
    st.integers(-9, 9).map(lambda n: (str(n), lambda p, n=n: float(n))),
    st.sampled_from(sorted(PERCEPTS)).map(lambda k: (k, lambda p, k=k: p[k])),
    st.booleans().map(lambda b: (str(b), lambda p, b=b: float(b))),
)


def _binary(op: str, fn: Callable[[float, float], float]) -> Callable[[Gen, Gen], Gen]:
    return lambda x, y: (f"({x[0]} {op} {y[0]})", lambda p: fn(x[1](p), y[1](p)))


def _pairwise(combine: Callable[[Gen, Gen], Gen]) -> Callable[[tuple[Gen, Gen]], Gen]:
    return lambda xy: combine(*xy)


def _nodes(sub: st.SearchStrategy[Gen]) -> st.SearchStrategy[Gen]:
    pair = st.tuples(sub, sub)
    binaries = {
        "+": lambda a, b: a + b,
        "-": lambda a, b: a - b,
        "*": lambda a, b: a * b,
        "and": min,
        "or": max,
        "<": lambda a, b: float(a < b),
        ">=": lambda a, b: float(a >= b),
        "==": lambda a, b: float(a == b),
    }
    return st.one_of(
        *[pair.map(_pairwise(_binary(op, fn))) for op, fn in binaries.items()],
        sub.map(lambda x: (f"(not {x[0]})", lambda p: 1.0 if x[1](p) <= 0 else 0.0)),
        sub.map(lambda x: (f"(-{x[0]})", lambda p: -x[1](p))),
        sub.map(lambda x: (f"abs({x[0]})", lambda p: abs(x[1](p)))),
        pair.map(
            lambda xy: (f"max({xy[0][0]}, {xy[1][0]})", lambda p: max(xy[0][1](p), xy[1][1](p)))
        ),
        st.tuples(sub, sub, sub).map(
            lambda xyz: (
                f"({xyz[0][0]} if {xyz[1][0]} else {xyz[2][0]})",
                lambda p: xyz[0][1](p) if xyz[1][1](p) > 0 else xyz[2][1](p),
            )
        ),
    )


expressions = st.recursive(leaves, _nodes, max_leaves=12)


@FAST
@given(expressions)
def test_a_compiled_expression_computes_the_documented_semantics(gen: Gen) -> None:
    source, reference = gen
    compiled = compile_expression(source)
    assert compiled(PERCEPTS) == reference(PERCEPTS), source


@FAST
@given(expressions, st.floats(-1e6, 1e6))
def test_an_expression_never_reads_undeclared_percepts(gen: Gen, shift: float) -> None:
    compiled = compile_expression(gen[0])
    assert set(compiled.names) <= set(PERCEPTS)
    moved = {k: v + shift for k, v in PERCEPTS.items()}
    assert math.isfinite(compiled(moved))


# --- the YAML loader ------------------------------------------------------------------------

keys = st.from_regex(r"[a-z][a-z0-9_]{0,7}", fullmatch=True)
scalars = st.one_of(
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.booleans(),
    st.none(),
    # no ':' : libyaml (YAML 1.1) refuses "[:x]", which YAML 1.2 allows (docs/errors.md)
    st.text(alphabet="abcxyz _-.#'\"", max_size=12),
)
documents = st.dictionaries(
    keys,
    st.recursive(
        scalars,
        lambda sub: st.lists(sub, max_size=4) | st.dictionaries(keys, sub, max_size=4),
        max_leaves=10,
    ),
    max_size=6,
)


def _dump(data: Any, flow: bool) -> str:
    out = YAML(typ="rt")
    out.default_flow_style = flow
    stream = io.StringIO()
    out.dump(data, stream)
    return stream.getvalue()


@FAST
@given(documents, st.booleans())
def test_the_loader_reads_back_what_ruamel_dumps(data: dict[str, Any], flow: bool) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "d.yaml"
        path.write_text(_dump({"top": data}, flow), encoding="utf-8")
        assert load_yaml(path).plain() == {"top": data}


# --- the write-back splice ------------------------------------------------------------------

TASK_LINES = [
    "ethobt: 1",
    "name: tiny",
    "perception:",
    "  near: box.dist < 0.3",
    "  far: box.dist >= 0.3",
    "action_patterns:",
    "  go: {repeat: [MOVE_F]}",
    "  steer:",
    "    rules:",
    '      - {if: "box.bearing > 5", do: MOVE_FFL}',
    "      - {do: MOVE_F}",
    "sbms:",
    "  pbig:",
    "    goal: near",
    "    dbms:",
    "      - {name: approach, pf: far, ap: steer}",
    "      - {name: arrive, pf: near, ap: go}",
    "state_encoders:",
    "  s:",
    "    - {name: d, value: box.dist, bins: [0.5]}",
]
primitives = st.sampled_from(["MOVE_F", "TURN_L", "MOVE_FFL", "TURN_R"])
tables = st.dictionaries(
    st.from_regex(r"[0-3],[0-3]", fullmatch=True), primitives, min_size=1, max_size=5
)


@settings(max_examples=30, deadline=None)
@given(
    bom=st.booleans(),
    crlf=st.booleans(),
    comments=st.lists(st.booleans(), min_size=len(TASK_LINES), max_size=len(TASK_LINES)),
    table=tables,
    new_pf=st.sampled_from(["box.dist < 0.1", "box.seen and box.dist > 2", "0.5"]),
)
def test_any_valid_edit_reloads_to_the_intended_tree(
    bom: bool, crlf: bool, comments: list[bool], table: dict[str, str], new_pf: str
) -> None:
    lines = [
        f"{ln}  # note {i}." if c else ln
        for i, (ln, c) in enumerate(zip(TASK_LINES, comments, strict=True))
    ]
    eol = "\r\n" if crlf else "\n"
    raw = ("\ufeff" if bom else "") + eol.join(lines) + eol
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.yaml"
        path.write_bytes(raw.encode("utf-8"))
        loaded = load_task(path)
        policy = {"policy": {"state": "s", "default": "MOVE_F", "table": table}}
        edits = [Edit(("action_patterns", "steer"), policy), Edit(("perception", "close"), new_pf)]
        write_back(loaded.document, apply_edits(loaded.document, edits))
        data = path.read_bytes()
        after = load_task(path)
    assert data.startswith(b"\xef\xbb\xbf") == bom
    text = data.decode("utf-8")
    assert text.count("\n") == text.count("\r\n") if crlf else "\r" not in text
    inside = {8, 9}  # comments within the replaced ``steer`` body go with it; all others stay
    assert all((f"# note {i}." in text) == (i not in inside) for i, c in enumerate(comments) if c)
    steer = after.document.plain()["action_patterns"]["steer"]
    assert steer == policy
    assert after.task.perception["close"] == new_pf
    before = loaded.document.plain()
    now = after.document.plain()
    assert (
        now["sbms"] == before["sbms"]
        and now["action_patterns"]["go"] == before["action_patterns"]["go"]
    )


# --- eqs. (1)-(5) ---------------------------------------------------------------------------


@st.composite
def in_trees(draw: st.DrawFn) -> list[int | None]:
    """Children of an in-tree: node i's child is a later node (or None: a goal leaf)."""
    n = draw(st.integers(1, 8))
    children: list[int | None] = []
    for i in range(n):
        later = list(range(i + 1, n))
        children.append(draw(st.sampled_from([None, *later])) if later else None)
    return children


pf_values = st.floats(0.0, 5.0)


@FAST
@given(in_trees(), st.data())
def test_values_are_non_negative_and_zero_where_the_pf_is_off(
    children: list[int | None], data: st.DataObject
) -> None:
    graph = DbmGraph.from_children(children)
    pf = data.draw(
        st.lists(
            st.sampled_from([0.0, 0.5, 1.0, 2.0]) | pf_values,
            min_size=len(children),
            max_size=len(children),
        )
    )
    value, passed = dbm_values(graph, pf, pf)
    assert all(v >= 0 and vh >= 0 for v, vh in zip(value, passed, strict=True))
    assert all(v == 0 for v, p in zip(value, pf, strict=True) if p == 0)  # eq. (1): STEP(V_PF)


@FAST
@given(st.integers(1, 8), st.data())
def test_a_chain_picks_the_active_node_nearest_the_goal(n: int, data: st.DataObject) -> None:
    """All PFs 0 or 1 on a chain: the selected DBM is the active one closest to the goal."""
    graph = DbmGraph.from_children([i + 1 if i + 1 < n else None for i in range(n)])
    pf = data.draw(st.lists(st.sampled_from([0.0, 1.0]), min_size=n, max_size=n))
    value, _ = dbm_values(graph, pf, pf)
    chosen = select_dbm(graph, value)
    active = [i for i, p in enumerate(pf) if p > 0]
    assert chosen == (max(active) if active else None)


@FAST
@given(
    st.lists(st.floats(0, 10), max_size=4),
    st.lists(st.floats(0, 10), max_size=4),
    st.floats(0, 1),
    st.lists(st.floats(0, 10), min_size=1, max_size=5),
)
def test_sbm_value_is_eq_5(
    drives: list[float], pfs: list[float], gain: float, dbm: list[float]
) -> None:
    expected = sum(drives) + sum(pfs) + gain * max(dbm)
    assert math.isclose(sbm_value(drives, pfs, gain, dbm), expected, rel_tol=1e-12, abs_tol=1e-12)

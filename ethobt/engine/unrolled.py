"""Eqs. (1)-(5) of a small task as one generated, straight-line Python function.

For a few dozen DBMs the fixed cost of a tick is Python bookkeeping: calls, loops, list
indexing (docs/performance.md). :func:`unroll` writes the whole evaluation of such a task
out once, when it is compiled: every signal, the two passes of :func:`~ethobt.engine.motivation.
dbm_values` over each SBM's graph, eq. (5) and both selections, with the same operations
in the same order, so the values are identical to the general path.

The source is generated from the compiled task, never from user text: it names only
generated identifiers (``s3``, ``a0_2``), Python keywords, the builtins ``float max sum``
and numbers (thresholds, effect gains) written by ``repr`` of a float (finite ones only,
else they are bound as values). Percept and drive names and graphs are values in the
function's namespace; the expressions that are not of the
simple ``percept OP number`` shape run their closures, passed in as ``fns`` (read by
name from a mapping, or by slot from a percept vector's list: :meth:`Expression.bind`).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ethobt.dsl.expr.compiler import Expression
from ethobt.dsl.expr.library import Fn
from ethobt.engine.motivation import select_dbm, select_sbm

if TYPE_CHECKING:
    from ethobt.engine.values import CompiledSbm, Evaluation

#: Largest task unrolled: DBMs plus signals (beyond this numpy or the loops win, and
#: the generated function would only grow).
UNROLL_MAX = 320

#: ``(simple percept values, percepts for the closures, drive levels, the closures of
#: :func:`closure_signals`) -> Evaluation``; the percepts (a mapping, or a vector's list that
#: bound closures read by slot) are only passed on to the closures
Unrolled = Callable[[Sequence[float], object, Mapping[str, float], Sequence[Fn]], "Evaluation"]

_OPS = {"<", "<=", ">", ">=", "==", "!="}


class _Source:
    """The generated lines and the namespace of the values they refer to."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.namespace: dict[str, Any] = {}  # the generated function's globals, for exec

    def bind(self, prefix: str, value: object) -> str:
        name = f"_{prefix}{len(self.namespace)}"
        self.namespace[name] = value
        return name

    def number(self, value: float) -> str:
        """A float literal that reads back as exactly ``value``, or a bound name."""
        value = float(value)
        if math.isfinite(value):
            return repr(value)
        return self.bind("c", value)

    def add(self, line: str) -> None:
        self.lines.append("    " + line)


def simple_keys(signals: Sequence[Expression]) -> tuple[str, ...]:
    """The distinct percepts read by the simple signals, in first-use order: the
    ``raw`` argument of the unrolled function holds their values in this order."""
    keys: dict[str, None] = {}
    for e in signals:
        if e.simple is not None:
            keys.setdefault(e.simple[0], None)
    return tuple(keys)


def closure_signals(signals: Sequence[Expression]) -> list[int]:
    """The signals the unrolled function runs as closures (``fns``), in order."""
    return [k for k, e in enumerate(signals) if e.constant is None and _inline(e) is None]


def _inline(e: Expression) -> tuple[str, str | None, float] | None:
    """The ``(percept, op, number)`` of a signal written out inline, else None."""
    simple = e.simple
    return simple if simple is not None and (simple[1] is None or simple[1] in _OPS) else None


def unroll(
    signals: Sequence[Expression],
    sbms: Sequence[CompiledSbm],
    evaluation: type[Evaluation],
    names: object = None,
) -> Unrolled | None:
    """The generated evaluation of this task, or None if it is too large to pay; ``names``
    goes into every Evaluation it makes (read by name, :mod:`ethobt.engine.evaluation`)."""
    if len(signals) + sum(len(s.graph) for s in sbms) > UNROLL_MAX:
        return None
    src = _Source()
    keys = simple_keys(signals)
    raw = {key: f"r{k}" for k, key in enumerate(keys)}
    if keys:
        src.add(f"{', '.join(raw.values())}, = raw")
    closures = closure_signals(signals)
    if closures:
        src.add(f"{', '.join(f'f{k}' for k in closures)}, = fns")
    for k, e in enumerate(signals):
        src.add(f"s{k} = {_signal(src, k, e, raw)}")
    values, passed, best = [], [], []
    for j, sbm in enumerate(sbms):
        _dbm_passes(src, j, sbm)
        n = len(sbm.graph)
        src.add(f"v{j} = [{', '.join(f'v{j}_{i}' for i in range(n))}]")
        src.add(f"h{j} = [{', '.join(f'h{j}_{i}' for i in range(n))}]")
        src.add(f"m{j} = {f'max(v{j})' if n else '0.0'}")
        values.append(f"v{j}")
        passed.append(f"h{j}")
        best.append(_sbm_value(src, j, sbm))
    src.add(f"b = [{', '.join(best)}]")
    graphs = src.bind("graphs", tuple(s.graph for s in sbms))
    if len(sbms) == 1:
        src.add(f"c = 0; vc = v0; mc = m0; gc = {graphs}[0]")
    else:
        src.add(f"c = {src.bind('select_sbm', select_sbm)}(b)")
        maxima = ", ".join(f"m{j}" for j in range(len(sbms)))
        src.add(f"vc = [{', '.join(values)}][c]; mc = ({maxima})[c]")
        src.add(f"gc = {graphs}[c]")
    # eq. (4) as select_dbm does it: the one maximum's index, else its tie-breaking
    sel = src.bind("select_dbm", select_dbm)
    src.add(f"d = vc.index(mc) if mc > 0.0 and vc.count(mc) == 1 else {sel}(gc, vc)")
    ev = src.bind("Evaluation", evaluation)
    everything = ", ".join(f"s{k}" for k in range(len(signals)))
    nm = src.bind("names", names)
    src.add(
        f"return {ev}([{everything}], b, [{', '.join(values)}], [{', '.join(passed)}], c, d, {nm})"
    )
    code = "def unrolled(raw, p, levels, fns):\n" + "\n".join(src.lines) + "\n"
    # generated, see the module doc
    exec(compile(code, "<ethobt.engine.unrolled>", "exec"), src.namespace)
    fn = src.namespace["unrolled"]
    fn.source = code  # for reading and for tests
    unrolled: Unrolled = fn
    return unrolled


def _signal(src: _Source, k: int, e: Expression, raw: Mapping[str, str]) -> str:
    """Signal k's value: a constant, ``percept OP number`` inline, else its closure (as
    ``Expression.__call__`` does it: ``float`` of the closure's value)."""
    if e.constant is not None:
        return src.number(e.constant)
    inline = _inline(e)
    if inline is None:
        return f"float(f{k}(p))"
    key, op, limit = inline
    if op is None:
        return f"float({raw[key]})"
    return f"1.0 if {raw[key]} {op} {src.number(limit)} else 0.0"


def _dbm_passes(src: _Source, j: int, sbm: CompiledSbm) -> None:
    """:func:`~ethobt.engine.motivation.dbm_values` on SBM j's graph, written out node by node:
    ``w`` the releasers downstream, ``i`` the value coming in, ``a`` the accumulated value,
    ``v`` V of eq. (1), ``h`` V̂ of eq. (2)."""
    graph = sbm.graph
    pf = [f"s{k}" for k in sbm.pf]
    releaser = [f"s{k}" for k in sbm.releaser]
    downstream = {i: f"w{j}_{i}" for i, _ in graph.down_links}
    for i, c in graph.down_links:
        src.add(f"{downstream[i]} = {releaser[c]} + {downstream.get(c, '0.0')}")
    incoming: dict[int, str] = {}  # node -> its variable, once some parent assigned it
    for i, c in graph.up_links:
        a = f"a{j}_{i}"
        src.add(f"{a} = {incoming.get(i, '0.0')} + {pf[i]}")
        src.add(f"v{j}_{i} = {a} if {pf[i]} > 0.0 else 0.0")
        if i not in downstream:  # a goal leaf: nothing downstream, nothing passed on
            src.add(f"h{j}_{i} = 0.0")
            continue
        w = downstream[i]
        src.add(f"h{j}_{i} = {a} if {w} > 0.0 else 0.0")
        target = f"i{j}_{c}"
        if c in incoming:
            src.add(f"if {w} > 0.0 and {a} > {target}: {target} = {a}")
        else:
            src.add(f"{target} = {a} if {w} > 0.0 and {a} > 0.0 else 0.0")
            incoming[c] = target


def _sbm_value(src: _Source, j: int, sbm: CompiledSbm) -> str:
    """Eq. (5) for SBM j, as :func:`~ethobt.engine.motivation.sbm_value` sums it."""
    drives = "0"
    if len(sbm.drives) == 1:
        drives = f"sum((levels[{src.bind('drive', sbm.drives[0])}],))"
    elif sbm.drives:
        drives = f"sum({src.bind('drives', operator.itemgetter(*sbm.drives))}(levels))"
    pfs = f"sum(({''.join(f's{k}, ' for k in sbm.perception)}))" if sbm.perception else "0"
    return f"{drives} + {pfs} + {src.number(sbm.effect_gain)} * m{j}"

"""The optimised interpreter against a direct evaluation of eqs. (1)-(5) (docs/dsl.md "Values").

The reference below is written from the definitions only (it does not use
ethobt.engine.motivation): for DBM i with parents P(i) and path to the goal D(i),
``in_i = max(V̂_p for p in P(i))`` (0 without parents), eq. (1)
``V_i = (in_i + V_PF_i) * STEP(V_PF_i)``, eq. (2)
``V̂_i = (in_i + V_PF_i) * STEP(sum of V_R_k for k in D(i))``, eq. (4) argmax V
with ties nearer the goal then declaration order, eq. (5)
``V_SBM = sum V_IS + sum V_PF + effect_gain * max V_DBM``. The generated trees
include long chains and wide in-trees, so the numpy paths of the interpreter
are compared as well as the list loop. PF values are non-negative degrees of
match, as docs/dsl.md requires.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any

import pytest

from ethobt import Interpreter
from ethobt.dsl.spec import Task
from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.motivation import select_dbm

OPS = {">": lambda a, b: a > b, "<=": lambda a, b: a <= b}


@dataclass
class Pf:
    """A perception filter: a bare percept (graded) or ``percept OP threshold`` (crisp)."""

    name: str
    key: str
    op: str | None = None
    limit: float = 0.0

    @property
    def source(self) -> str:
        return self.key if self.op is None else f"{self.key} {self.op} {self.limit}"

    def value(self, percepts: dict[str, float]) -> float:
        x = percepts[self.key]
        if self.op is None:
            return float(x)
        return 1.0 if OPS[self.op](x, self.limit) else 0.0


@dataclass
class Sbm:
    name: str
    pfs: list[str]  # per DBM
    releasers: list[str]  # per DBM (its own PF unless a releaser is named)
    children: list[int | None]
    drives: list[str]
    perception: list[str]
    gain: float


@dataclass
class Generated:
    task: Task
    pfs: dict[str, Pf]  # perception filters and releasers, by name
    drives: dict[str, str | float]  # constant or percept key
    sbms: list[Sbm]
    keys: list[str]


def _children(rng: random.Random, n: int, shape: str) -> list[int | None]:
    if shape == "chain":
        return [*range(1, n), None]
    out: list[int | None] = []
    for i in range(n - 1):
        if shape == "wide":  # depth <= 4: the level-wise numpy pass
            out.append(rng.randint(max(i + 1, n - 4), n - 1))
        else:  # any later node, or (rarely) a second goal leaf
            out.append(None if rng.random() < 0.1 else rng.randint(i + 1, n - 1))
    return [*out, None]


def generate(seed: int, shapes: list[tuple[str, int]], crisp: float) -> Generated:
    """A task with one SBM per (shape, size); ``crisp`` = share of comparison PFs."""
    rng = random.Random(seed)
    pfs: dict[str, Pf] = {}
    keys: list[str] = []

    def new_pf(prefix: str) -> str:
        name, key = f"{prefix}{len(pfs)}", f"x.k{len(keys)}"
        keys.append(key)
        if rng.random() < crisp:
            pfs[name] = Pf(name, key, rng.choice(list(OPS)), round(rng.uniform(0.2, 0.8), 3))
        else:
            pfs[name] = Pf(name, key)
        return name

    drives: dict[str, str | float] = {"urge": round(rng.uniform(0, 0.5), 3), "need": "d.need"}
    keys.append("d.need")
    sbms: list[Sbm] = []
    data_sbms: dict[str, Any] = {}
    for j, (shape, n) in enumerate(shapes):
        children = _children(rng, n, shape)
        own = [new_pf("pf") for _ in range(n)]
        releasers = [new_pf("rel") if rng.random() < 0.2 else own[i] for i in range(n)]
        sbm = Sbm(
            name=f"s{j}",
            pfs=own,
            releasers=releasers,
            children=children,
            drives=rng.sample(sorted(drives), rng.randint(0, 2)),
            perception=rng.sample(own, min(n, rng.randint(0, 2))),
            gain=rng.choice([0.1, 0.25, 1.0]),
        )
        sbms.append(sbm)
        dbms = []
        for i in range(n):
            dbm: dict[str, Any] = {"name": f"d{i}", "pf": own[i], "ap": "noop"}
            if releasers[i] != own[i]:
                dbm["releaser"] = releasers[i]
            dbm["next"] = None if children[i] is None else f"d{children[i]}"
            dbms.append(dbm)
        data_sbms[sbm.name] = {
            "drives": sbm.drives,
            "perception": sbm.perception,
            "effect_gain": sbm.gain,
            "dbms": dbms,
        }
    releaser_names = {r for s in sbms for r in s.releasers if r.startswith("rel")}
    data = {
        "ethobt": 1,
        "name": f"reference{seed}",
        "perception": {n: p.source for n, p in pfs.items() if n not in releaser_names},
        "releasers": {n: pfs[n].source for n in sorted(releaser_names)},
        "internal_states": {k: {"value": v} for k, v in drives.items()},
        "action_patterns": {"noop": {"repeat": ["TURN_L"]}},
        "sbms": data_sbms,
    }
    return Generated(Task.model_validate(data), pfs, drives, sbms, keys)


def percept_stream(seed: int, keys: list[str], ticks: int) -> list[dict[str, float]]:
    """Graded values with many exact 0s and 1s, so that ties and inactive PFs are common."""
    rng = random.Random(seed)
    return [
        {k: rng.choice([0.0, 0.0, 1.0, rng.random(), rng.random()]) for k in keys}
        for _ in range(ticks)
    ]


def step(x: float) -> float:
    return 1.0 if x > 0 else 0.0


def sbm_reference(sbm: Sbm, value: dict[str, float]) -> tuple[list[float], list[float], int | None]:
    """Eqs. (1), (2) and (4) for one SBM: V, V̂ and the selected DBM."""
    n = len(sbm.children)
    parents = [[p for p in range(n) if sbm.children[p] == i] for i in range(n)]

    def downstream(i: int) -> list[int]:
        path, node = [], sbm.children[i]
        while node is not None:
            path.append(node)
            node = sbm.children[node]
        return path

    memo: dict[int, float] = {}

    def incoming(i: int) -> float:
        return max((v_hat(p) for p in parents[i]), default=0.0)

    def v_hat(i: int) -> float:
        if i not in memo:
            released = sum(value[sbm.releasers[k]] for k in downstream(i))
            memo[i] = (incoming(i) + value[sbm.pfs[i]]) * step(released)
        return memo[i]

    v = [(incoming(i) + value[sbm.pfs[i]]) * step(value[sbm.pfs[i]]) for i in range(n)]
    positive = [i for i in range(n) if v[i] > 0]
    best = max((v[i] for i in positive), default=0.0)
    ties = [i for i in positive if v[i] == best]
    chosen = min(ties, key=lambda i: (len(downstream(i)), i)) if ties else None
    return v, [v_hat(i) for i in range(n)], chosen


def reference(
    pfs: dict[str, Pf], drives: dict[str, str | float], sbms: list[Sbm], percepts: dict[str, float]
) -> dict[str, Any]:
    """Eqs. (1)-(5) and the selections, straight from the definitions."""
    value = {name: pf.value(percepts) for name, pf in pfs.items()}
    drive = {k: (v if isinstance(v, float) else percepts[v]) for k, v in drives.items()}
    out: dict[str, Any] = {"V": [], "V_hat": [], "sbm_values": [], "dbm": []}
    for sbm in sbms:
        v, v_hat, chosen = sbm_reference(sbm, value)
        out["V"].append(v)
        out["V_hat"].append(v_hat)
        out["dbm"].append(chosen)
        total = sum(drive[d] for d in sbm.drives) + sum(value[p] for p in sbm.perception)
        out["sbm_values"].append(total + sbm.gain * max(v, default=0.0))
    values = out["sbm_values"]
    out["sbm"] = values.index(max(values))
    return out


CASES = [
    (0, [("tree", 5), ("chain", 4)], 0.0),
    (1, [("tree", 12), ("tree", 8), ("chain", 1), ("tree", 3)], 0.3),
    (2, [("chain", 9), ("tree", 10)], 1.0),
    (3, [("chain", 100), ("wide", 240), ("tree", 30)], 0.5),  # numpy paths
    (4, [("wide", 120), ("chain", 70), ("chain", 64)], 0.0),
    (5, [("wide", 20), ("tree", 15), ("tree", 15)], 1.0),  # crisp PFs: many ties
    (6, [("wide", 5)] * 40, 0.5),  # many small SBMs: evaluated as one disjoint union
    (7, [("wide", 200), ("tree", 150), ("chain", 80)], 1.0),  # crisp: the preorder pass
    (8, [("tree", 90), ("tree", 70)], 1.0),
    (9, [("chain", 12)] * 30, 1.0),  # a union of small crisp chains
]


@pytest.mark.parametrize("as_vector", [False, True], ids=["dict", "vector"])
@pytest.mark.parametrize(("seed", "shapes", "crisp"), CASES)
def test_interpreter_matches_the_reference_evaluation(
    seed: int, shapes: list[tuple[str, int]], crisp: float, as_vector: bool
) -> None:
    gen = generate(seed, shapes, crisp)
    interp = Interpreter(gen.task)
    signal = {name: interp.signal_index[name] for name in gen.pfs}
    chosen_dbms = set()
    layout = PerceptLayout(reversed(gen.keys))  # slots in another order than the names
    for percepts in percept_stream(seed, gen.keys, 40):
        given = PerceptVector(layout, [percepts[k] for k in layout.names]) if as_vector else None
        ev = interp.evaluate(percepts if given is None else given)
        ref = reference(gen.pfs, gen.drives, gen.sbms, percepts)
        assert {n: ev.signals[i] for n, i in signal.items()} == {
            n: pf.value(percepts) for n, pf in gen.pfs.items()
        }
        assert ev.dbm_values == ref["V"]
        assert ev.dbm_passed == ref["V_hat"]
        assert ev.sbm_values == pytest.approx(ref["sbm_values"], rel=1e-12, abs=1e-12)
        assert ev.sbm == ref["sbm"]
        assert ev.dbm == ref["dbm"][ev.sbm]
        for j, sbm in enumerate(interp.sbms):  # eq. (4) inside every SBM, not just the winner
            assert select_dbm(sbm.graph, ev.dbm_values[j]) == ref["dbm"][j]
        chosen_dbms.add((ev.sbm, ev.dbm))
    assert len(chosen_dbms) > 3  # the stream exercises more than one selection


def test_reference_reproduces_the_worked_example() -> None:
    """Sec. 2.3: 'not found' and 'box and goal close' active -> push wins with V = 2."""
    pfs = {f"pf{i}": Pf(f"pf{i}", f"x.k{i}") for i in range(4)}
    sbm = Sbm("pbig", list(pfs), list(pfs), [1, 2, 3, None], [], [], 0.1)
    ref = reference(pfs, {}, [sbm], {"x.k0": 1.0, "x.k1": 0.0, "x.k2": 0.0, "x.k3": 1.0})
    assert ref["V"] == [[1.0, 0.0, 0.0, 2.0]]
    assert ref["V_hat"] == [[1.0, 1.0, 1.0, 0.0]]
    assert ref["dbm"] == [3] and ref["sbm_values"] == [pytest.approx(0.2)]

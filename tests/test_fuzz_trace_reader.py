"""Fuzzing the trace reader (hypothesis): a mutated trace is read, or refused with one of ethobt's
typed errors, never another exception; what it reads, the monitor and ``plot`` can use.

The suite runs a few examples; a documented command runs 10,000 (docs/trace-format.md):

    ETHOBT_FUZZ_EXAMPLES=10000 python -m pytest -q tests/test_fuzz_trace_reader.py
"""

from __future__ import annotations

import gzip
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ethobt import load_task, run
from ethobt.base.errors import EthobtError
from ethobt.sims.kinematic import KinematicWorld
from ethobt.sims.scene import describe
from ethobt.traces.query import dbm_rows
from ethobt.traces.reader import read_trace, read_trace_text
from ethobt.traces.writer import TraceSource, TraceWriter
from ethobt.views.layout import structure_layout
from ethobt.views.trace_plots import _chosen_dbms, sampled
from tests.conftest import TASKS

EXAMPLES = int(os.environ.get("ETHOBT_FUZZ_EXAMPLES", "150"))
WHERE = Path(tempfile.mkdtemp(prefix="ethobt-fuzz-trace-"))


def _recorded() -> list[dict[str, Any]]:
    task_file = TASKS / "pbig.yaml"
    out = io.StringIO()
    world = KinematicWorld()
    source = TraceSource(task_file, "kinematic", {}, 0, describe(world))
    run(load_task(task_file).task, world, observers=[TraceWriter(out, source)], max_steps=4)
    return [json.loads(line) for line in out.getvalue().splitlines()]


LINES = _recorded()

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**70), 10**70)
    | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                max_size=4),
    max_leaves=12,
)  # fmt: skip


def _mutate(data: st.DataObject, value: Any, depth: int = 0) -> Any:
    """``value`` with one place somewhere inside it replaced, removed or kept."""
    if isinstance(value, dict | list) and value and depth < 6 and data.draw(st.booleans()):
        if isinstance(value, dict):
            place: Any = data.draw(st.sampled_from(sorted(value)))
            copy: Any = dict(value)
        else:
            place, copy = data.draw(st.integers(0, len(value) - 1)), list(value)
        if data.draw(st.integers(0, 5)) == 0:
            del copy[place]
        else:
            copy[place] = _mutate(data, value[place], depth + 1)
        return copy
    return data.draw(json_values)


def _text(data: st.DataObject) -> bytes:
    lines = [dict(line) for line in LINES]
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(lines) - 1))
        lines[i] = _mutate(data, lines[i])
    raw = "".join(json.dumps(line) + "\n" for line in lines).encode()
    kind = data.draw(st.sampled_from(["json", "json", "bytes", "cut"]))
    if kind == "bytes":  # a few bytes overwritten
        spots = data.draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.binary(min_size=1,
                                   max_size=4)), min_size=1, max_size=4))  # fmt: skip
        for at, junk in spots:
            raw = raw[:at] + junk + raw[at + len(junk) :]
    elif kind == "cut":
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    return raw


def _use(trace: Any) -> None:
    """What replay's monitor and ``plot`` ask of a trace they read."""
    header = trace.header
    structure_layout(header["sbms"])
    trace.switches()
    trace.path_xy()
    lines = [trace.ticks[i] for i in sampled(len(trace.ticks))]
    for name in header["sbms"]:
        _chosen_dbms(trace, lines, name)
        for tick in lines:
            dbm_rows(header, tick, name)


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.data())
def test_a_mutated_trace_is_read_or_refused_with_a_typed_error(data: st.DataObject) -> None:
    raw = _text(data)
    packed = data.draw(st.booleans())
    path = WHERE / ("t.jsonl.gz" if packed else "t.jsonl")
    if packed:
        whole = gzip.compress(raw, mtime=0)
        path.write_bytes(whole[: data.draw(st.integers(len(whole) // 2, len(whole)))])
    else:
        path.write_bytes(raw)
    try:
        trace = read_trace(path) if packed else read_trace_text(raw.decode("utf-8", "replace"),
                                                                path)  # fmt: skip
    except EthobtError as err:
        assert "\n" not in str(err) and str(path) in str(err)
        return
    _use(trace)

"""``run --trace t.mcap``: MCAP with ROS 2 message encoding, read by mcap's own reader and by
``replay`` / ``plot`` as a ``.jsonl`` trace is."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app
from ethobt.traces.reader import read_trace
from ethobt.traces.records import TraceFormatError
from tests.conftest import TASKS

pytest.importorskip("mcap_ros2")


def _run(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.output


@pytest.fixture(scope="module")
def traces(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("mcap")
    mcap, jsonl = folder / "t.mcap", folder / "t.jsonl"
    for path in (mcap, jsonl):
        code, out = _run("run", str(TASKS / "pbig.yaml"), "--quiet", "--trace", str(path))
        assert code == 0, out
    return mcap, jsonl


def test_mcaps_own_reader_decodes_the_trace_with_the_ros2_decoder(traces) -> None:  # type: ignore[no-untyped-def]
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    mcap, jsonl = traces
    with mcap.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        decoded = [
            (schema.name, schema.encoding, channel.topic, channel.message_encoding, msg.data)
            for schema, channel, _, msg in reader.iter_decoded_messages(log_time_order=False)
        ]
    assert {d[:4] for d in decoded} == {
        ("std_msgs/msg/String", "ros2msg", "/ethobt/tick", "cdr"),
        ("std_msgs/msg/String", "ros2msg", "/ethobt/trace", "cdr"),
    }
    lines = [json.loads(line) for line in jsonl.read_text().splitlines()]
    from_mcap = [json.loads(d[4]) for d in decoded]
    for a, b in zip(lines, from_mcap, strict=True):  # the same lines, bar the creation time
        a.pop("created", None), b.pop("created", None)
        assert a == b


def test_an_mcap_trace_reads_back_as_its_jsonl_twin(traces) -> None:  # type: ignore[no-untyped-def]
    mcap, jsonl = traces
    a, b = read_trace(mcap), read_trace(jsonl)
    assert list(a.ticks) == list(b.ticks) and a.result == b.result and a.result is not None
    assert a.result["success"]


def test_replay_check_passes_on_an_mcap_trace(traces) -> None:  # type: ignore[no-untyped-def]
    code, out = _run("replay", str(traces[0]), "--check")
    assert code == 0, out


def test_plot_reads_an_mcap_trace(traces, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    code, out = _run("plot", str(traces[0]), "--out", str(tmp_path / "plots"))
    assert code == 0, out
    pngs = sorted((tmp_path / "plots").glob("*.png"))
    assert pngs and all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


def test_a_damaged_mcap_trace_is_one_format_error(traces, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(traces[0].read_bytes()[:300])
    with pytest.raises(TraceFormatError, match=r"broken\.mcap:1:1: "):
        read_trace(broken)

"""``ethobt run TASK --agents N --json FILE``: agent k's record is ``ethobt run --seed k``'s."""

from __future__ import annotations

import json
import re
from pathlib import Path

from typer.testing import CliRunner

from cli import app
from tests.conftest import TASKS


def _invoke(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.output


def test_each_agents_record_is_what_a_single_run_with_its_seed_prints(tmp_path: Path) -> None:
    task = tmp_path / "noisy.yaml"
    source = (TASKS / "pbig_charging.yaml").read_text()
    task.write_text(
        source.replace("max_steps: 600}", "max_steps: 600, params: {motion_noise: 0.08}}")
    )
    out = tmp_path / "agents.json"
    code, text = _invoke("run", str(task), "--agents", "6", "--seed", "10", "--json", str(out))
    records = json.loads(out.read_text())
    assert [r["seed"] for r in records] == list(range(10, 16))
    assert "6 agents" in text and "agent-ticks/s" in text
    assert code == (0 if all(r["success"] for r in records) else 1)
    for record in records:
        code, line = _invoke("run", str(task), "--seed", str(record["seed"]), "--quiet")
        verdict = re.match(r"(success|failure): (.*) after (\d+) primitives", line.strip())
        assert verdict is not None, line
        assert (verdict[1] == "success", verdict[2], int(verdict[3])) == (
            record["success"], record["message"], record["steps"]
        )  # fmt: skip
        assert record["start"] == "left"
    assert len({r["steps"] for r in records}) > 1  # the seeds matter here


def test_json_without_agents_is_refused_with_exit_2(tmp_path: Path) -> None:
    code, text = _invoke("run", str(TASKS / "pbig.yaml"), "--json", str(tmp_path / "x.json"))
    assert code == 2 and "--json needs --agents N" in text
    assert not (tmp_path / "x.json").exists()


def test_agents_on_a_world_without_a_batched_form_is_refused_with_exit_2() -> None:
    code, text = _invoke("run", str(TASKS / "arm_reach.yaml"), "--agents", "3")
    assert code == 2 and "has no batched form" in text

"""The text of benchmarks/asm_tables.py: Tables 3 and 4 as Markdown, issue 23's targets, the
SPRL-against-baselines verdicts, and one JSON record per run (benchmarks/slices.py).

Table 3 shows two views side by side, since the paper gives one number and does not say which
it is: the mean over the runs that reached the goal (with their count), and the mean over all
runs with a failed run counted at the task's step bound.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from benchmarks import slices
from benchmarks.stats import mean_ci, mean_text, rate_text

METHODS = ("sprl", "q", "dyna")
NAMES = {"hand": "hand-coded", "sprl": "SPRL", "q": "Q-learning", "dyna": "Dyna-Q"}
APS = ("move_to_box", "turn", "push")
STARTS = ("left", "right")
TRIALS = 10
PAPER_T3 = {"hand": (24, 20, 11, 55), "sprl": (32, 20, 17, 65), "q": (31, 24, 18, 70)}
PAPER_T4 = (45, 12, 8, 7, 7)
PROTOCOL_NAMES = ("paper", "successes")


def records3(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per greedy run of Table 3; ``primitives`` as run (not counted at the bound)."""
    out = []
    for r in rows:
        protocol, method, seed, start, _ = r["job"]
        common = {"table": 3, "protocol": protocol, "method": method, "seed": seed, "start": start}
        if method == "hand":
            out.append(
                slices.record(
                    **common,
                    ap="all",
                    trials=0,
                    successes=0,
                    primitives=r["steps"],
                    succeeded=r["ok"][APS[0]],
                )
            )
            continue
        for ap in r["alone"]:
            out.append(
                slices.record(
                    **common,
                    ap=ap,
                    trials=r["attempts"][ap],
                    successes=r["successes"][ap],
                    primitives=r["raw"][ap],
                    succeeded=r["ok"][ap],
                )
            )
        if "together" in r:
            out.append(
                slices.record(
                    **common,
                    ap="all",
                    trials=sum(r["attempts"].values()),
                    successes=sum(r["successes"].values()),
                    primitives=r["together_steps"],
                    succeeded=r["together_ok"],
                )
            )
    return out


def records4(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per Table 4 learner: 10 episodes; ``ap_choices`` per episode (no primitives:
    Table 4 counts AP choices), ``succeeded``: the last episode reached the goal."""
    return [
        slices.record(
            table=4,
            setting=r["job"][0],
            method=r["job"][1],
            sbm="pbig",
            seed=r["job"][2],
            start="alternating",
            trials=len(r["steps"]),
            successes=sum(r["ok"]),
            succeeded=r["ok"][-1],
            ap_choices=r["steps"],
        )
        for r in rows
    ]


def compare_text(name_a: str, a: Sequence[float], name_b: str, b: Sequence[float]) -> str:
    """Which of two means is lower, and whether their 95 % intervals separate them."""
    (ma, ha), (mb, hb) = mean_ci(a), mean_ci(b)
    if ma + ha < mb - hb:
        return f"{name_a} lower ({ma:.1f} ± {ha:.1f} vs {mb:.1f} ± {hb:.1f})"
    if mb + hb < ma - ha:
        return f"{name_b} lower ({mb:.1f} ± {hb:.1f} vs {ma:.1f} ± {ha:.1f})"
    return f"no clear difference ({ma:.1f} ± {ha:.1f} vs {mb:.1f} ± {hb:.1f}: intervals overlap)"


def views(values: Sequence[int], ok: Sequence[bool]) -> tuple[str, str]:
    """The success-only mean with its success count, and the mean with failures at the bound
    ("–" for a method this slice did not run)."""
    if not values:
        return "–", "–"
    wins = [v for v, good in zip(values, ok, strict=True) if good]
    only = f"{mean_text(wins)} ({len(wins)}/{len(values)})" if wins else f"– (0/{len(values)})"
    return only, mean_text(values)


def table3_text(rows: list[dict[str, Any]], protocol: str) -> str:
    """Both views side by side per AP: successful runs only, and a failed run at the bound."""
    kinds = ("hand", *METHODS)
    pick = {
        k: [r for r in rows if r["job"][1] == k and r["job"][0] in (protocol, "hand")]
        for k in kinds
    }
    out = [
        "| AP | view | " + " | ".join(NAMES[k] for k in kinds) + " | paper: hand / SPRL / Q |",
        "|---|---|" + "---|" * (len(kinds) + 1),
    ]
    for i, ap in enumerate(APS):
        mine = {k: [r for r in pick[k] if ap in r["alone"]] for k in kinds}
        if not any(mine[k] for k in METHODS):
            continue
        cells = [
            views([r["alone"][ap] for r in mine[k]], [r["ok"][ap] for r in mine[k]]) for k in kinds
        ]
        paper = " / ".join(str(PAPER_T3[k][i]) for k in ("hand", "sprl", "q"))
        name = ap.replace("_", "-")
        out.append(
            f"| {name} | successful runs only | "
            + " | ".join(c[0] for c in cells)
            + f" | {paper} |"
        )
        out.append(
            f"| {name} | a failed run at 300 | " + " | ".join(c[1] for c in cells) + " | – |"
        )
    hand = pick["hand"]
    together = {k: [r for r in pick[k] if "together" in r] for k in METHODS}
    if hand and any(together.values()):
        cells = [views([r["alone"]["total"] for r in hand], [r["ok"][APS[0]] for r in hand])] + [
            views([r["together"] for r in together[k]], [r["together_ok"] for r in together[k]])
            for k in METHODS
        ]
        name = "whole task, all three learned"
        out.append(
            f"| {name} | successful runs only | "
            + " | ".join(c[0] for c in cells)
            + " | 55 / 65 / 70 |"
        )
        out.append(
            f"| {name} | a failed run at 300 | " + " | ".join(c[1] for c in cells) + " | – |"
        )
    return "\n".join(out)


def target_line(name: str, met: bool, text: str) -> str:
    return f"{'MET   ' if met else 'MISSED'}  {name}: {text}"


def targets(rows: list[dict[str, Any]]) -> str:
    """Issue 23's targets on the paper's protocol (10 trials): success rates with Wilson
    intervals (met if the rate is at least the target), and the success-only ratio of
    primitives against the hand-coded task."""
    out = []
    hand = [r["alone"]["total"] for r in rows if r["job"][0] == "hand" and r["ok"][APS[0]]]
    for m in METHODS:
        mine = [r for r in rows if r["job"][:2] == ("paper", m)]
        turn = [r["ok"]["turn"] for r in mine if "turn" in r["ok"]]
        if turn:
            out.append(
                target_line(
                    f"{NAMES[m]}: learned turn succeeds after 10 trials (>= 90 %)",
                    sum(turn) >= 0.9 * len(turn),
                    rate_text(sum(turn), len(turn)),
                )
            )
        whole = [r for r in mine if "together" in r]
        if whole:
            ok = sum(r["together_ok"] for r in whole)
            out.append(
                target_line(
                    f"{NAMES[m]}: whole task, all three learned, succeeds (>= 90 %)",
                    ok >= 0.9 * len(whole),
                    rate_text(ok, len(whole)),
                )
            )
            wins = [r["together"] for r in whole if r["together_ok"]]
            if wins and hand:
                ratio = mean_ci(wins)[0] / mean_ci(hand)[0]
                out.append(
                    target_line(
                        f"{NAMES[m]}: its success-only primitives against hand-coded (<= 1.3x)",
                        ratio <= 1.3,
                        f"{ratio:.2f}x ({mean_text(wins)} over {len(wins)} runs "
                        f"/ {mean_text(hand)} over {len(hand)})",
                    )
                )
    return "\n".join(out)


def table4_text(rows: list[dict[str, Any]]) -> str:
    out = [
        "| setting | method | "
        + " | ".join(f"ep. {k}" for k in range(1, 6))
        + " | ep. 10 | goal reached | first episodes cut off |",
        "|---|---|" + "---|" * 8,
        "| paper | SPRL | " + " | ".join(map(str, PAPER_T4)) + " | – | – | – |",
    ]
    for setting in ("alone", "compete"):
        for m in METHODS:
            mine = [r for r in rows if r["job"][0] == setting and r["job"][1] == m]
            if not mine:  # a --method filter left this method out
                continue
            cells = [mean_text([r["steps"][k] for r in mine]) for k in (0, 1, 2, 3, 4, TRIALS - 1)]
            reached = sum(sum(r["ok"]) for r in mine)
            cut = sum(r["cut"][0] for r in mine)
            out.append(
                f"| {setting} | {NAMES[m]} | "
                + " | ".join(cells)
                + f" | {reached}/{TRIALS * len(mine)} | {cut}/{len(mine)} |"
            )
    return "\n".join(out)


def verdicts(t3: list[dict[str, Any]], t4: list[dict[str, Any]]) -> str:
    out = []
    for protocol in PROTOCOL_NAMES:
        rows = {m: [r["together"] for r in t3 if r["job"][:2] == (protocol, m)] for m in METHODS}
        for other in ("q", "dyna"):
            out.append(
                f"- Table 3 ({protocol}), whole task with three learned APs, SPRL vs "
                f"{NAMES[other]}: " + compare_text("SPRL", rows["sprl"], NAMES[other], rows[other])
            )
    for setting in ("alone", "compete"):
        for k in (0, TRIALS - 1):
            steps = {
                m: [r["steps"][k] for r in t4 if r["job"][:2] == (setting, m)] for m in METHODS
            }
            for other in ("q", "dyna"):
                out.append(
                    f"- Table 4 ({setting}), APs in episode {k + 1}, SPRL vs "
                    f"{NAMES[other]}: "
                    + compare_text("SPRL", steps["sprl"], NAMES[other], steps[other])
                )
    return "\n".join(out)


def within_text(t3: list[dict[str, Any]], t4: list[dict[str, Any]]) -> str:
    """Every number of the paper that lies within our 95 % interval (paper protocol, either
    view of Table 3; Table 4 SPRL alone, episodes 1-5): what may be called reproduced."""
    out = []
    rows3 = [r for r in t3 if r["job"][0] in ("paper", "hand")]
    for i, ap in enumerate((*APS, "whole task")):
        for k in ("hand", "sprl", "q"):
            mine = [r for r in rows3 if r["job"][1] == k]
            if ap == "whole task":
                ok = [r["ok"][APS[0]] if k == "hand" else r.get("together_ok") for r in mine]
                vals = [r["alone"]["total"] if k == "hand" else r.get("together") for r in mine]
            else:
                ok = [r["ok"].get(ap) for r in mine]
                vals = [r["alone"].get(ap) for r in mine]
            pairs = [(v, good) for v, good in zip(vals, ok, strict=True) if v is not None]
            for view, values in (
                ("successful runs only", [v for v, good in pairs if good]),
                ("a failed run at 300", [v for v, _ in pairs]),
            ):
                paper = PAPER_T3[k][i]
                if len(values) >= 2 and abs(mean_ci(values)[0] - paper) <= mean_ci(values)[1]:
                    out.append(
                        f"- Table 3, {ap.replace('_', '-')}, {NAMES[k]}, {view}: "
                        f"{mean_text(values)} over {len(values)} runs contains the paper's {paper}"
                    )
    mine4 = [r for r in t4 if r["job"][:2] == ("alone", "sprl")]
    for k, paper in enumerate(PAPER_T4):
        values = [r["steps"][k] for r in mine4]
        if len(values) >= 2 and abs(mean_ci(values)[0] - paper) <= mean_ci(values)[1]:
            out.append(
                f"- Table 4, SPRL alone, episode {k + 1}: {mean_text(values)} over "
                f"{len(values)} seeds contains the paper's {paper}"
            )
    return "\n".join(out) or "- none"

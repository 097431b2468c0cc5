"""Fig. 16(b) analogue: the DBM trees after `ethobt learn`, drawn from the written YAML.

    python benchmarks/learned_tree.py [--seed 0] [--out docs/reproduction-asm-fig16b.png]

Copies ``tasks/pbig_charging_learn.yaml``, learns ``--sbm pbig`` then ``--sbm charging`` (as
the README does), and draws each SBM's in-tree as the written file declares it: one box per DBM
(name, PF, AP, reliability), an arrow to its child, the goal leaf at the bottom.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import ethobt.sims  # noqa: E402
from ethobt.dsl.loading import load_task  # noqa: E402
from ethobt.dsl.spec import Task, dbm_children  # noqa: E402
from ethobt.learning import learn_sbm, save  # noqa: E402
from ethobt.views.plots import save_figure  # noqa: E402


def learned_file(seed: int, folder: Path) -> Path:
    path = folder / "pbig_charging_learn.yaml"
    shutil.copy(ROOT / "tasks" / path.name, path)
    for sbm in ("pbig", "charging"):
        loaded = load_task(path)
        spec = loaded.task.world
        world = ethobt.sims.make_world(
            spec.backend, primitives=loaded.task.primitive_table(), seed=seed
        )
        run = learn_sbm(loaded, world, sbm, seed=seed)
        save(loaded, run)
    return path


def draw(task: Task, out: Path, title: str) -> None:
    fig, axes = plt.subplots(1, len(task.sbms), figsize=(4.5 * len(task.sbms), 6))
    for ax, (name, sbm) in zip(axes, task.sbms.items(), strict=True):
        children = dbm_children(sbm)
        depth = {}
        for i in range(len(sbm.dbms)):
            d, node = 0, children[i]
            while node is not None:
                d, node = d + 1, children[node]
            depth[i] = d
        rows: dict[int, list[int]] = {}
        for i, d in depth.items():
            rows.setdefault(d, []).append(i)
        top = max(depth.values(), default=0)
        where = {}
        for d, nodes in rows.items():
            for k, i in enumerate(nodes):
                where[i] = ((k + 1) / (len(nodes) + 1), (d + 0.5) / (top + 1))
        for i, child in enumerate(children):
            if child is not None:
                (x0, y0), (x1, y1) = where[i], where[child]
                ax.annotate(
                    "",
                    (x1, y1 + 0.05),
                    (x0, y0 - 0.05),
                    arrowprops={"arrowstyle": "->", "color": "0.4"},
                )
        for i, dbm in enumerate(sbm.dbms):
            v = f"\nv_LTM {dbm.learned.reliability:.2f}" if dbm.learned else ""
            ax.text(
                *where[i],
                f"{dbm.name}\nPF {dbm.pf}\nAP {dbm.ap}{v}",
                ha="center",
                va="center",
                fontsize=8,
                bbox={"boxstyle": "round", "fc": "#dde8f5" if children[i] else "#f5e3c8"},
            )
        ax.text(0.5, 1.0, f"SBM {name} (goal: {sbm.goal})", ha="center", fontsize=10, weight="bold")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.05)
        ax.axis("off")
    fig.suptitle(title)
    save_figure(fig, out, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "reproduction-asm-fig16b.png")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        task = load_task(learned_file(args.seed, Path(folder))).task
    draw(task, args.out, f"DBM trees after ethobt learn (seed {args.seed}; goal leaves orange)")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

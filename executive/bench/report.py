"""Write a results folder: results.json, table.md (Table I layout + timing breakdown) and the PNG plots."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

from executive.bench.stats import TIMING_ORDER, curves, executed_smoothing_actions, summarise_cell

# The paper's timing figure (s per trial, real robot, computing included): instruction, 2-second fold, fling-to-fold.
PAPER_TIMING = {
    "paper: Instruction": {"fling": 47.11, "drag": 14.91, "pick_and_place": 4.24, "move": 6.67, "fold": 35.90},
    "paper: 2-second fold": {"fling": 47.11, "drag": 14.91, "pick_and_place": 4.24, "move": 5.80, "fold": 25.60},
    "paper: Fling-to-fold": {"fling": 25.54, "fling_to_fold": 23.17, "move": 6.58, "fold": 26.24},
}


def _pm(m, se, fmt="{:.1f}") -> str:
    if m is None or (isinstance(m, float) and not math.isfinite(m)):
        return "-"
    return fmt.format(m) + (f" ± {fmt.format(se)}" if se is not None else "")


def _paper(v, fmt="{:.1f}") -> str:
    if v is None:
        return ""
    return _pm(v[0], v[1], fmt) if isinstance(v, (list, tuple)) else fmt.format(v)


def table_md(cells: list[dict]) -> str:
    head = ("| Method | Folding approach | Garment | Policy | Smoothing actions | Duration [s] | Fold success | "
            "Cycle time [s] | FPH | Grasp success | Trials |")
    rows = [head, "|" + "---|" * 11]
    for c in cells:
        if not c["table"]:
            continue
        lab = f"| {c['method']} | {c['approach']} | {c['garment']} | {c['policy']} |"
        if c.get("skipped"):
            rows.append(f"{lab} skipped: {c['skipped']} | | | | | | |")
        else:
            s = c["summary"]
            sr = "-" if s["success_rate"] is None else f"{s['success_rate']:.0%} ({s['successes']}/{s['trials']})"
            gs = "-" if s["grasp_success"] is None else f"{s['grasp_success']:.0%} of {s['grasps']}"
            cyc = _pm(s["cycle_s"], s["cycle_se"]) if s["cycle_s"] is not None else "∞ (no fold)"
            err = f", {s['errors']} errors" if s["errors"] else ""
            rows.append(f"{lab} {_pm(s['smoothing_actions'], s['smoothing_actions_se'])} | "
                        f"{_pm(s['duration_s'], s['duration_se'])} | {sr} | {cyc} | {_pm(s['fph'], s['fph_se'])} | "
                        f"{gs} | {s['trials']}{err} |")
        p = c.get("paper") or {}
        if p:
            sp = "" if p.get("success") is None else f"{p['success']:.0%}"
            rows.append(f"| *paper* | | | | *{_paper(p.get('smoothing_actions'))}* | *{_paper(p.get('duration_s'))}* "
                        f"| *{sp}* | *{_paper(p.get('cycle_s'))}* | *{_paper(p.get('fph'))}* | | 15 |")
    return "\n".join(rows)


def timing_md(cells: list[dict]) -> str:
    done = [c for c in cells if not c.get("skipped")]
    prims = [p for p in TIMING_ORDER if any(p in c["summary"]["timing_s"] for c in done)]
    prims += sorted({p for c in done for p in c["summary"]["timing_s"]} - set(prims))
    rows = ["| Cell | " + " | ".join(prims) + " | total | basis |", "|" + "---|" * (len(prims) + 3)]
    for c in done:
        t = c["summary"]["timing_s"]
        rows.append(f"| {c['name']} | " + " | ".join(f"{t.get(p, 0.0):.1f}" for p in prims)
                    + f" | {sum(t.values()):.1f} | {c['summary']['timing_basis']} |")
    return "\n".join(rows)


def curve_groups(cells: list[dict], horizon: int) -> dict[str, dict]:
    """(policy, garment) -> curves pooled over that pair's cells (the smoothing part is the same subtree)."""
    pools: dict[str, list] = defaultdict(list)
    for c in cells:
        if c.get("curves", True) and not c.get("skipped"):
            pools[f"{c['policy']} / {c['garment']}"].extend(c["episodes"])
    return {k: curves(v, horizon) for k, v in pools.items() if v}


def plot_smoothing(groups: dict[str, dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, g in groups.items():
        if not g["coverage_mean"]:
            continue
        k = np.array(g["steps"])
        for ax, m, se in ((a1, g["coverage_mean"], g["coverage_se"]), (a2, g["smoothed_rate"], g["smoothed_se"])):
            m = np.array(m, float)
            line, = ax.plot(k, m, marker="o", label=f"{name} (n={g['trials']})")
            if se and se[0] is not None:
                s = np.array(se, float)
                ax.fill_between(k, m - s, m + s, color=line.get_color(), alpha=0.2)
    a1.set(xlabel="action steps", ylabel="coverage", title="Coverage over action steps", ylim=(0, 1.05))
    a2.set(xlabel="action steps", ylabel="rate", title="Sufficiently Smoothed rate", ylim=(0, 1.05))
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_timing(cells: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [(c["name"], c["summary"]["timing_s"]) for c in cells
            if not c.get("skipped") and c["summary"]["timing_s"]] + list(PAPER_TIMING.items())
    fig, ax = plt.subplots(figsize=(9, 1.2 + 0.4 * len(rows)))
    prims = [p for p in TIMING_ORDER if any(p in t for _, t in rows)]
    prims += sorted({p for _, t in rows for p in t} - set(prims))
    left = [0.0] * len(rows)
    for p in prims:
        w = [t.get(p, 0.0) for _, t in rows]
        ax.barh(range(len(rows)), w, left=left, label=p)
        left = [a + b for a, b in zip(left, w)]
    ax.set_yticks(range(len(rows)), [n for n, _ in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("robot time per trial [s] (ours: simulator, execution only; paper: real robot incl. computing)")
    ax.legend(fontsize=7, ncol=len(prims), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_results(out: Path, meta: dict, cells: list[dict], horizon: int) -> dict:
    """Summaries per cell, then results.json, table.md, smoothing.png, timing.png under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    for c in cells:
        if not c.get("skipped"):
            c["summary"] = summarise_cell(c["episodes"], horizon)
    groups = curve_groups(cells, horizon)
    (out / "results.json").write_text(json.dumps({**meta, "cells": cells, "curves": groups}, indent=1,
                                                 default=str))
    md = [f"# {meta['experiment']}: {meta['mode']}", "", f"Command: `{meta['command']}`  ",
          f"Backend: {meta['backend']}, H = {horizon}, seeds {meta['seeds']}, {meta['workers']} worker(s), "
          f"{meta['date']}, wall {meta['wall_s'] / 60:.1f} min, commit {meta.get('commit') or '?'}. All times are "
          "robot (simulator) time.", "",
          "## Table I layout (mean ± standard error)", "", table_md(cells), "",
          "## Robot time per primitive (mean per trial, s)", "", timing_md(cells), "",
          "![smoothing](smoothing.png)", "", "![timing](timing.png)", "",
          "Final images (mask outline green, the fold rule's fitted target red): `final/<cell>-seed<N>.png`.", ""]
    fails = [(c["name"], s) for c in cells if not c.get("skipped") for s in c["summary"]["failures"]]
    if fails:
        md += ["## Why trials failed", ""] + [f"- {n}: {s}" for n, s in fails] + [""]
    (out / "table.md").write_text("\n".join(md))
    plot_smoothing(groups, out / "smoothing.png")
    plot_timing(cells, out / "timing.png")
    return {"cells": cells, "curves": groups}


def rewrite(out: str | Path) -> None:
    """Recompute the summaries, table and plots of an existing results folder from its results.json."""
    out = Path(out)
    data = json.loads((out / "results.json").read_text())
    cells = data.pop("cells")
    data.pop("curves", None)
    for c in cells:
        for e in c.get("episodes", []):
            if "actions" in e:
                e["smoothing_actions_executed"] = executed_smoothing_actions(e["actions"])
    write_results(out, data, cells, int(data.get("horizon", 10)))


if __name__ == "__main__":  # python -m executive.bench.report RESULTS_DIR
    import sys

    for d in sys.argv[1:]:
        rewrite(d)

"""The envelope report of a sweep: heatmaps, collision boundaries, worst cases, summary.

``write_results(sweep, rows, out)`` writes, next to ``rows.jsonl``: the per-controller CSV
tables (:mod:`gcs.scenario.sweep.tables`), ``collision_rate.png`` and
``min_clearance.png`` (one heatmap per controller in columns, per facet value in rows, over
the envelope's x and y axes, other axes pooled), ``cells/<name>.json`` (the scenario file of
each worst case) and ``envelope.md`` (counts, the heatmaps, where each controller starts to
collide, the worst cases each with the one command that re-flies it with plots), and
returns the summary (JSON-able) that ``gcs scenario sweep --json`` prints.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from gcs.scenario.sweep.cells import Cell, cell_scenario
from gcs.scenario.sweep.spec import Sweep
from gcs.scenario.sweep.tables import boundary, controller_summary, grid, write_tables

WORST_PER_CONTROLLER = 3


def _facets(sweep: Sweep) -> list[Any]:
    f = sweep.envelope.facet
    return [None] if f is None else list(next(a.values for a in sweep.axes if a.name == f))


def _label(sweep: Sweep, name: str) -> str:
    unit = next((a.unit for a in sweep.axes if a.name == name), "")
    return f"{name} [{unit}]" if unit else name


def heatmaps(sweep: Sweep, rows: list[dict[str, Any]], metric: str, path: Path) -> Path:
    """One heatmap per (facet, controller) of ``collision_rate`` or ``min_clearance_m``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    facets, ctls = _facets(sweep), sweep.controllers
    fig, axs = plt.subplots(len(facets), len(ctls), squeeze=False,
                            figsize=(3.6 * len(ctls) + 1.2, 3.0 * len(facets) + 0.8))
    grids = {(f, c): grid(sweep, rows, c, f) for f in facets for c in ctls}
    if metric == "collision_rate":
        cmap, norm, fmt = "Reds", None, "{:.0%}"
        vmin, vmax = 0.0, 1.0
    else:
        vals = [v for g in grids.values() for v in g[metric].ravel() if not math.isnan(v)]
        lo, hi = (min(vals + [-0.01]), max(vals + [0.01])) if vals else (-1.0, 1.0)
        cmap, norm, fmt = "RdYlGn", TwoSlopeNorm(0.0, min(lo, -1e-3), max(hi, 1e-3)), "{:.2f}"
        vmin = vmax = None
    im = None
    for i, f in enumerate(facets):
        for j, c in enumerate(ctls):
            g, ax = grids[(f, c)], axs[i][j]
            data = g[metric]
            im = ax.imshow(data, origin="lower", aspect="auto", cmap=cmap, norm=norm,
                           vmin=vmin, vmax=vmax)
            for (yi, xi), v in _cells(data):
                ax.text(xi, yi, "-" if math.isnan(v) else fmt.format(v), ha="center",
                        va="center", fontsize=7)
            ax.set_xticks(range(len(g["x"])), [f"{v:g}" for v in g["x"]], fontsize=7)
            ax.set_yticks(range(len(g["y"])), [f"{v:g}" for v in g["y"]], fontsize=7)
            ax.set_title(c + (f" | {f}" if f is not None else ""), fontsize=9)
            if i == len(facets) - 1:
                ax.set_xlabel(_label(sweep, sweep.envelope.x), fontsize=8)
            if j == 0:
                ax.set_ylabel(_label(sweep, sweep.envelope.y), fontsize=8)
    what = "collision rate" if metric == "collision_rate" else "min clearance [m]"
    fig.suptitle(f"{sweep.title}: {what} (other axes pooled)", fontsize=10)
    if im is not None:
        fig.colorbar(im, ax=axs, shrink=0.8)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _dash(v: Any) -> str:
    return "-" if v is None else str(v)


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _cells(data: Any) -> list[tuple[tuple[int, int], float]]:
    return [((i, j), float(data[i, j])) for i in range(data.shape[0])
            for j in range(data.shape[1])]


def worst_cases(sweep: Sweep, rows: list[dict[str, Any]], out: Path) -> list[dict[str, Any]]:
    """Per controller the runs with the smallest clearance (collisions first), each with its
    generated scenario file and the command that re-flies it with plots."""
    cells_dir = out / "cells"
    found = []
    for ctl in sweep.controllers:
        mine = [r for r in rows if r["controller"] == ctl and r["outcome"] != "error"
                and r["metrics"].get("min_clearance_m") is not None]
        mine.sort(key=lambda r: (r["outcome"] != "collision", r["metrics"]["min_clearance_m"],
                                 r["cell"], r["repeat"]))
        for r in mine[:WORST_PER_CONTROLLER]:
            doc = cell_scenario(sweep, Cell(r["cell"], r["params"]))
            cells_dir.mkdir(parents=True, exist_ok=True)
            path = cells_dir / f"{doc['name']}.json"
            path.write_text(json.dumps(doc, indent=2) + "\n")
            cmd = (f"gcs scenario run {path} --controller {ctl} --seed {r['seed']} "
                   f"--transport {r['transport']} --out {out / 'refly'}")
            found.append({"controller": ctl, "params": r["params"], "seed": r["seed"],
                          "outcome": r["outcome"], "metrics": r["metrics"],
                          "scenario_file": str(path), "command": cmd})
    return found


def boundaries(sweep: Sweep, rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]],
                                                                   list[str]]:
    """Where each controller (per facet) collides over the envelope's axes, and as text."""
    env, out, text = sweep.envelope, [], []
    for f in _facets(sweep):
        for c in sweep.controllers:
            b = boundary(grid(sweep, rows, c, f))
            who = c + (f" ({f})" if f is not None else "")
            out.append({"controller": c, "facet": f, "by_x": b})
            hits = [e for e in b if e["collides_at_y"]]
            if not hits:
                text.append(f"{who}: never collides")
                continue
            parts = [f"{env.x} {e['x']:g}: {env.y} " + ", ".join(f"{y:g}"
                     for y in e["collides_at_y"]) for e in hits]
            text.append(f"{who}: collides at " + "; ".join(parts))
    return out, text


def write_results(sweep: Sweep, rows: list[dict[str, Any]], out: Path) -> dict[str, Any]:
    """Tables, heatmaps, worst-case scenario files and envelope.md; returns the summary."""
    files = [str(p) for p in write_tables(sweep, rows, out)]
    flown = [r for r in rows if r["outcome"] != "error"]
    figs = []
    if flown:
        figs = [heatmaps(sweep, rows, "collision_rate", out / "collision_rate.png"),
                heatmaps(sweep, rows, "min_clearance_m", out / "min_clearance.png")]
    files += [str(p) for p in figs]
    per_ctl = controller_summary(sweep, rows)
    bnds, btext = boundaries(sweep, rows)
    worst = worst_cases(sweep, rows, out)
    files += sorted({w["scenario_file"] for w in worst})
    md = out / "envelope.md"
    md.write_text(_markdown(sweep, rows, per_ctl, btext, worst, figs))
    files.append(str(md))
    return {"controllers": per_ctl, "boundaries": bnds, "boundaries_text": btext,
            "worst_cases": worst, "files": files}


def _markdown(sweep: Sweep, rows: list[dict[str, Any]], per_ctl: dict[str, Any],
              btext: list[str], worst: list[dict[str, Any]], figs: list[Path]) -> str:
    axes = "; ".join(f"{a.name} = {', '.join(_fmt(v) for v in a.values)}" for a in sweep.axes)
    lines = [f"# {sweep.title}", "", sweep.description, "",
             f"Sweep `{sweep.name}`{' (fine grid)' if sweep.fine else ''}: base scenario "
             f"`{sweep.scenario_name}`, {sweep.n_cells} cells x {len(sweep.controllers)} "
             f"controllers x {sweep.repeats} repeat(s) = {sweep.n_runs} runs; {len(rows)} "
             f"rows. Axes: {axes}.", "",
             "| controller | runs flown | errors | collisions | collision rate | "
             "min clearance [m] | max deviation [m] | slowest return [s] | not back by the "
             "end |", "|---|---|---|---|---|---|---|---|---|"]
    for c, v in per_ctl.items():
        rate = "-" if v["collision_rate"] is None else f"{100 * v['collision_rate']:.1f} %"
        lines.append(f"| {c} | {v['runs']} | {v['errors']} | {v['collisions']} | {rate} | "
                     f"{_dash(v['min_clearance_m'])} | {_dash(v['max_deviation_m'])} | "
                     f"{_dash(v.get('reconverge_s_max'))} | {_dash(v.get('not_reconverged'))} |")
    lines += [""] + [f"![{p.stem}]({p.name})" for p in figs] + [
        "", "## Where each controller collides", ""] + [f"- {t}" for t in btext]
    lines += ["", "## Worst cases (smallest clearance; re-fly with plots)", ""]
    for w in worst:
        m = w["metrics"]
        lines.append(f"- {w['controller']}, " + ", ".join(f"{k} {v}" for k, v in
                     w["params"].items()) + f": {w['outcome']}, min clearance "
                     f"{m.get('min_clearance_m')} m, max deviation {m.get('max_deviation_m')} m"
                     f"\n  `{w['command']}`")
    return "\n".join(lines) + "\n"

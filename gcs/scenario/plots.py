"""Figures of a scenario run (matplotlib, Agg backend: no display needed).

* ``top_view``: the thesis Figs. 4.5 / 4.13 view from above: desired path (blue), executed
  path (truth, orange), the estimate where it differs from the truth (green, dashed),
  obstacles (grey), and the point the controller steered to (trajectory setpoint or
  path-following reference point, red) at the start and the end of the disturbance, with its
  track during the disturbance; a collision is a red cross; under it, the altitude panel.
* ``time_series``: the cross-track error D(t) against truth with the disturbance shaded, the
  wind, the estimate error, (when the schedule changes the speed, Fig. 5.2) the position
  along the path with eta_trav, and the altitude panel.
* The altitude panel (every figure): the vehicle's altitude (truth, up, above home) and the
  path's altitude at its closest point over time, with the geofence's ceiling and floor
  (red dashed) and any breach marked; its title gives the max altitude error.
* ``top_view_gif``: the top view animated (Pillow writer, small).

Axes: east to the right, north up, metres. Every function writes one file and returns its
path.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from gcs.mission.geometry import CompiledPath  # noqa: E402
from gcs.scenario.metrics import (  # noqa: E402
    along_track_m,
    altitude_error_m,
    path_distance_m,
)
from gcs.scenario.trace import Trace  # noqa: E402

C_PATH = "#1f77b4"
C_TRUTH = "#ff7f0e"
C_EST = "#2ca02c"
C_REF = "#d62728"
C_OBST = "#7f7f7f"
CONTROLLER_LABELS = {
    "velocity": "path following (velocity field, PX4 velocity loop)",
    "geometric": "path following (velocity field, geometric f/M)",
    "trajectory": "trajectory tracking (time-parameterised setpoint)",
}


def _ne(points_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(east, north) columns for plotting a top view."""
    p = np.asarray(points_ned, dtype=float).reshape(-1, 3)
    return p[:, 1], p[:, 0]


def _draw_obstacles(ax: Any, obstacles: tuple[Any, ...], label: bool = True) -> None:
    first = True
    for o in obstacles:
        kw = {"facecolor": C_OBST, "edgecolor": "#404040", "alpha": 0.45, "lw": 0.8}
        if first and label:
            kw["label"] = "obstacles"
        if hasattr(o, "center_ne_m"):
            n, e = o.center_ne_m
            ax.add_patch(Circle((e, n), o.radius_m, **kw))
        elif hasattr(o, "min_ned_m"):
            lo, hi = o.min_ned_m, o.max_ned_m
            ax.add_patch(Rectangle((lo[1], lo[0]), hi[1] - lo[1], hi[0] - lo[0], **kw))
        first = False


def _limits(path_ne: tuple[np.ndarray, np.ndarray], trace: Trace, margin: float = 0.8
            ) -> tuple[float, float, float, float]:
    e = [path_ne[0]]
    n = [path_ne[1]]
    te, tn = _ne(trace.truth_ned_m)
    ok = np.isfinite(te) & np.isfinite(tn)
    e.append(te[ok])
    n.append(tn[ok])
    ee, nn = np.concatenate(e), np.concatenate(n)
    e0, e1, n0, n1 = ee.min() - margin, ee.max() + margin, nn.min() - margin, nn.max() + margin
    span = max(e1 - e0, n1 - n0)
    ce, cn = 0.5 * (e0 + e1), 0.5 * (n0 + n1)
    return ce - span / 2, ce + span / 2, cn - span / 2, cn + span / 2


def _direction_arrows(ax: Any, points_ned: np.ndarray, spacing_m: float) -> None:
    """Small arrows along a track every ``spacing_m`` metres, pointing the way it went."""
    p = np.asarray(points_ned, dtype=float)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < 2 or not spacing_m > 0.0:
        return
    seg = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    for target in np.arange(spacing_m / 2, s[-1], spacing_m):
        i = int(np.searchsorted(s, target))
        if i <= 0 or i >= len(p) or seg[i - 1] < 1e-6:
            continue
        a, b = p[i - 1], p[i]
        ax.annotate("", xy=(b[1], b[0]), xytext=(a[1], a[0]), zorder=4,
                    arrowprops={"arrowstyle": "-|>", "color": C_TRUTH, "lw": 0,
                                "mutation_scale": 11})


def _verdict(metrics: dict[str, Any]) -> str:
    if metrics.get("collision"):
        ev = metrics["collision_events"][0]
        return f"COLLISION with {ev['detail']} at t = {ev['t_s']:.1f} s"
    parts = ["no collision"]
    dev = metrics.get("max_deviation_m")
    if dev is not None and dev < 0.1:
        parts.append(f"never more than {100 * dev:.0f} cm off the path")
    elif metrics.get("reconverge_s") is not None:
        parts.append(f"{dev:.2f} m off, back within 0.1 m in {metrics['reconverge_s']:.1f} s")
    elif metrics.get("disturbance_s") is not None:
        parts.append("did not re-converge")
    return ", ".join(parts)


def altitude_panel(ax: Any, path: CompiledPath, trace: Trace, metrics: dict[str, Any],
                   fence: Any = None) -> None:
    """Altitude over time: truth, the path's altitude at the closest point, the fence."""
    t = trace.t_s
    alt = -trace.truth_ned_m[:, 2]
    path_alt = alt - altitude_error_m(path, trace.truth_ned_m)
    ax.plot(t, path_alt, color=C_PATH, lw=1.2, label="path (closest point)")
    ax.plot(t, alt, color=C_TRUTH, lw=1.4, label="altitude (truth)")
    if fence is not None:
        for v, lab in ((fence.max_altitude_m, "fence ceiling"),
                       (fence.min_altitude_m, "fence floor")):
            ax.axhline(v, color="red", lw=1.0, ls="--", label=lab)
    first = metrics.get("fence_breach_first")
    if first:
        ax.axvline(first["t_s"], color="red", lw=1.5,
                   label=f"fence breach ({first['kind']})")
    err = metrics.get("max_altitude_error_m")
    top = metrics.get("max_altitude_m")
    bits = [f"max altitude error {err:.2f} m" if err is not None else None,
            f"highest {top:.2f} m" if top is not None else None,
            f"{metrics['fence_breaches']} fence breach(es)"
            if metrics.get("fence_breaches") else None]
    ax.set_title(", ".join(b for b in bits if b), fontsize=8)
    ax.set_ylabel("altitude [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=6, framealpha=0.85, ncol=2)


def top_view(path_file: str | Path, title: str, controller: str, path: CompiledPath,
             obstacles: tuple[Any, ...], trace: Trace, metrics: dict[str, Any],
             labels: tuple[str, str] = ("disturbance starts", "disturbance ends"),
             fence: Any = None) -> Path:
    """Write the top-view PNG of one run (see the module docstring)."""
    fig, (ax, ax_alt) = plt.subplots(2, 1, figsize=(6.4, 9.6), dpi=110, layout="constrained",
                                     height_ratios=(4.3, 1.0))
    fig.get_layout_engine().set(h_pad=0.12)
    poly = path.polyline(0.05)
    pe, pn = _ne(poly)
    x0, x1, y0, y1 = _limits((pe, pn), trace)
    _draw_obstacles(ax, obstacles)
    ax.plot(pe, pn, color=C_PATH, lw=2.0, label="desired path", zorder=2)
    te, tn = _ne(trace.truth_ned_m)
    ax.plot(te, tn, color=C_TRUTH, lw=1.6, label="executed path (truth)", zorder=3)
    err = np.linalg.norm(trace.est_ned_m - trace.truth_ned_m, axis=1)
    if np.nanmax(err, initial=0.0) > 0.05:
        ee, en = _ne(np.where((err > 0.05)[:, None], trace.est_ned_m, np.nan))
        ax.plot(ee, en, color=C_EST, lw=1.8, ls=(0, (4, 2)), label="estimate (where wrong)",
                zorder=5)
    dist = metrics.get("disturbance_s")
    if dist is not None and len(trace):
        a, b = dist
        sel = (trace.t_s >= a) & (trace.t_s <= b)
        if sel.any():
            re, rn = _ne(trace.ref_ned_m[sel])
            ax.plot(re, rn, color=C_REF, lw=0.8, alpha=0.6, zorder=4,
                    label="setpoint / reference point during it")
        for t_mark, filled, lab in ((a, False, labels[0]), (b, True, labels[1])):
            if t_mark < trace.t_s[0] or t_mark > trace.t_s[-1]:
                continue
            i = trace.index_at(t_mark)
            v, r = trace.truth_ned_m[i], trace.ref_ned_m[i]
            if not (np.all(np.isfinite(v)) and np.all(np.isfinite(r))):
                continue
            ax.plot([v[1], r[1]], [v[0], r[0]], color=C_REF, ls=":", lw=1.0, zorder=4)
            ax.plot(r[1], r[0], "o", ms=8, mfc=C_REF if filled else "white", mec=C_REF,
                    mew=1.8, zorder=6, label=f"setpoint / reference point, {lab}")
            ax.plot(v[1], v[0], "o", ms=5, color=C_TRUTH, mec="black", mew=0.6, zorder=6)
    for k, ev in enumerate(trace.collisions()):
        p = ev.position_ned_m
        ax.plot(p[1], p[0], "x", color="red", ms=14, mew=3, zorder=7,
                label="collision" if k == 0 else None)
    ok = np.isfinite(te)
    if ok.any():
        ax.plot(te[ok][0], tn[ok][0], "^", color="black", ms=7, zorder=6, label="start")
        ax.plot(te[ok][-1], tn[ok][-1], "s", color="black", ms=6, zorder=6, label="end")
    _direction_arrows(ax, trace.truth_ned_m, spacing_m=0.12 * (x1 - x0))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"{title}\n{CONTROLLER_LABELS.get(controller, controller)}\n"
                 f"{_verdict(metrics)}", fontsize=9)
    handles, names = ax.get_legend_handles_labels()
    ax.legend(handles, names, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2,
              fontsize=7, framealpha=0.9)
    if len(trace):
        altitude_panel(ax_alt, path, trace, metrics, fence)
        ax_alt.set_xlabel("simulation time [s]")
    out = Path(path_file)
    fig.savefig(out)
    plt.close(fig)
    return out


def time_series(path_file: str | Path, title: str, controller: str, path: CompiledPath,
                trace: Trace, metrics: dict[str, Any], threshold_m: float = 0.1,
                speed_panel: bool = False, fence: Any = None) -> Path:
    """Write the time-series PNG: D(t), wind, estimate error, along-track, altitude."""
    t = trace.t_s
    xte = path_distance_m(path, trace.truth_ned_m)
    gap = np.linalg.norm(trace.est_ned_m - trace.ref_ned_m, axis=1)
    wind = trace.wind_ned_m_s
    has_wind = bool(np.nanmax(np.abs(wind), initial=0.0) > 1e-6)
    est_err = np.linalg.norm(trace.est_ned_m - trace.truth_ned_m, axis=1)
    has_est = bool(np.nanmax(est_err, initial=0.0) > 0.05)
    panels = ["xte"] + (["wind"] if has_wind else []) + (["est"] if has_est else []) + (
        ["along"] if speed_panel else []) + ["alt"]
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.5, 2.3 * len(panels) + 0.6), dpi=110,
                             sharex=True, squeeze=False)
    dist = metrics.get("disturbance_s")
    hits = trace.collisions()
    for ax, kind in zip(axes[:, 0], panels, strict=True):
        if dist is not None and dist[1] - dist[0] > 0.05:
            ax.axvspan(dist[0], dist[1], color="#ffdd99", alpha=0.5, lw=0)
        elif dist is not None:
            ax.axvline(dist[0], color="#e0a030", lw=2.0, alpha=0.8)
        for ev in hits:
            ax.axvline(ev.t_s, color="red", lw=1.5)
        if kind == "xte":
            ax.plot(t, xte, color=C_TRUTH, lw=1.4, label="|D| truth to path")
            ax.plot(t, gap, color=C_REF, lw=0.9, ls="--",
                    label="estimate to setpoint / reference point")
            ax.axhline(threshold_m, color="black", lw=0.8, ls=":",
                       label=f"{threshold_m:g} m")
            if metrics.get("reconverged_at_s") is not None:
                ax.axvline(metrics["reconverged_at_s"], color=C_EST, lw=1.2,
                           label="re-converged")
            ax.set_ylabel("distance [m]")
        elif kind == "wind":
            ax.plot(t, wind[:, 0], lw=1.2, label="north")
            ax.plot(t, wind[:, 1], lw=1.2, label="east")
            ax.plot(t, np.linalg.norm(wind[:, :2], axis=1), lw=1.0, color="black", ls="--",
                    label="horizontal speed")
            ax.set_ylabel("wind [m/s]")
        elif kind == "alt":
            altitude_panel(ax, path, trace, metrics, fence)
            continue
        elif kind == "est":
            ax.plot(t, est_err, color=C_EST, lw=1.2, label="|estimate - truth|")
            ax.set_ylabel("estimate error [m]")
        else:
            along = along_track_m(path, trace.truth_ned_m, trace.segment)
            ax.plot(t, along, color=C_TRUTH, lw=1.4, label="along the path (truth)")
            ax.set_ylabel("along-track [m]")
            tw = ax.twinx()
            tw.plot(t, trace.eta_trav_m_s, color=C_PATH, lw=1.0, ls="--")
            tw.set_ylabel("eta_trav [m/s]", color=C_PATH)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    axes[-1, 0].set_xlabel("simulation time [s]")
    axes[0, 0].set_title(f"{title} - {CONTROLLER_LABELS.get(controller, controller)}\n"
                         f"{_verdict(metrics)} (shaded: disturbance)", fontsize=9)
    fig.tight_layout()
    out = Path(path_file)
    fig.savefig(out)
    plt.close(fig)
    return out


def top_view_gif(path_file: str | Path, title: str, controller: str, path: CompiledPath,
                 obstacles: tuple[Any, ...], trace: Trace, t_from_s: float,
                 frame_s: float = 0.5, max_frames: int = 90, fps: int = 10) -> Path:
    """Write an animated top view from t_from_s to the end of the run (small GIF)."""
    t = trace.t_s
    i0 = trace.index_at(t_from_s)
    span = max(t[-1] - t[i0], frame_s)
    step = max(frame_s, span / max_frames)
    times = np.arange(t[i0], t[-1] + 1e-9, step)
    if len(times) == 0 or times[-1] < t[-1]:
        times = np.append(times, t[-1])
    fig, ax = plt.subplots(figsize=(4.2, 4.4), dpi=72)
    poly = path.polyline(0.05)
    pe, pn = _ne(poly)
    x0, x1, y0, y1 = _limits((pe, pn), trace)
    _draw_obstacles(ax, obstacles, label=False)
    ax.plot(pe, pn, color=C_PATH, lw=1.6)
    (trail,) = ax.plot([], [], color=C_TRUTH, lw=1.4)
    (est_dot,) = ax.plot([], [], "o", color=C_EST, ms=4)
    (veh,) = ax.plot([], [], "o", color=C_TRUTH, mec="black", ms=6)
    (ref,) = ax.plot([], [], "o", color=C_REF, ms=6)
    (link,) = ax.plot([], [], ":", color=C_REF, lw=1.0)
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=7)
    wind_arrow: list[Any] = []
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    ax.set_title(f"{title}\n{controller}", fontsize=7)
    hits = trace.collisions()
    ce, cn = 0.5 * (x0 + x1), 0.5 * (y0 + y1)

    def frame(k: int) -> list[Any]:
        i = trace.index_at(times[k])
        te, tn = _ne(trace.truth_ned_m[i0:i + 1])
        trail.set_data(te, tn)
        v, r, e = trace.truth_ned_m[i], trace.ref_ned_m[i], trace.est_ned_m[i]
        veh.set_data([v[1]], [v[0]])
        est_dot.set_data([e[1]], [e[0]])
        if np.all(np.isfinite(r)):
            ref.set_data([r[1]], [r[0]])
            link.set_data([v[1], r[1]], [v[0], r[0]])
        while wind_arrow:
            wind_arrow.pop().remove()
        w = trace.wind_ned_m_s[i]
        ws = math.hypot(w[0], w[1]) if np.all(np.isfinite(w)) else 0.0
        if ws > 0.05:
            scale = 0.12 * (x1 - x0) / max(ws, 1.0)
            wind_arrow.append(ax.arrow(ce, cn + 0.42 * (y1 - y0), w[1] * scale, w[0] * scale,
                                       width=0.012 * (x1 - x0), color="#555555"))
        hit = [h for h in hits if h.t_s <= times[k]]
        txt = f"t = {times[k]:5.1f} s"
        if ws > 0.05:
            txt += f"   wind {ws:.1f} m/s"
        if hit:
            txt += "   COLLISION"
        label.set_text(txt)
        return [trail, veh, est_dot, ref, link, label, *wind_arrow]

    anim = FuncAnimation(fig, frame, frames=len(times), blit=False)
    out = Path(path_file)
    anim.save(str(out), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out

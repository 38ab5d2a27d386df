"""Figures in the manner of the paper's (matplotlib, Agg, PNG written atomically)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from para_sim_ros.fileio import atomic_write  # noqa: E402
from para_sim_ros.physics.dynamics import Phase  # noqa: E402
from para_sim_ros.physics.run import Run  # noqa: E402


def _save(fig: plt.Figure, path: str | Path) -> Path:
    """Save a figure as PNG atomically and close it."""
    out = atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight"))
    plt.close(fig)
    return out


def airborne_window(run: Run, j: int, *, t_end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices of jumper j from its exit to t_end (or landing), and its times from exit."""
    tr = run.trajectory
    t0 = run.summary.exit_time[j]
    stop = run.summary.landing_time[j] if t_end is None else t0 + t_end
    k = np.flatnonzero((tr.t >= t0) & (tr.t <= stop) & (tr.phase[:, j] != Phase.ABOARD))
    return k, tr.t[k] - t0


Curve = tuple[str, Run, int]


def _draw_velocity(ax: plt.Axes, curves: Sequence[Curve], *, t_end: float) -> None:
    """Speed vs time since exit, dots at line stretch and full inflation."""
    for label, run, j in curves:
        k, t = airborne_window(run, j, t_end=t_end)
        tr = run.trajectory
        (line,) = ax.plot(t, tr.speed[k, j], label=label)
        for when in (run.summary.line_stretch_time[j], run.summary.full_inflation_time[j]):
            since = when - run.summary.exit_time[j]
            if np.isfinite(when) and since <= t_end:
                ax.plot(since, np.interp(when, tr.t, tr.speed[:, j]), ".", color=line.get_color(), ms=7)
    ax.set(xlabel="time since exit t (s)", ylabel="speed v (m/s)")
    ax.annotate("dots: line stretch, full inflation", xy=(0.98, 0.97), xycoords="axes fraction",
                ha="right", va="top", fontsize=7)


def _draw_trajectory(ax: plt.Axes, curves: Sequence[Curve], *, t_end: float) -> None:
    """Side view: height change vs horizontal distance from the exit point."""
    for label, run, j in curves:
        k, _ = airborne_window(run, j, t_end=t_end)
        tr = run.trajectory
        x0, y0, _ = tr.position_at(j, float(run.summary.exit_time[j]))  # the exit event: an exact knot
        ax.plot(np.hypot(tr.x[k, j] - x0, tr.y[k, j] - y0), tr.z[k, j] - run.systems[j].altitude, label=label)
    ax.set(xlabel="horizontal distance from the exit point (m)", ylabel="height change z (m)")


def _finish(ax: plt.Axes, title: str) -> None:
    """Grid, legend and title."""
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)


def velocity_figure(curves: Sequence[Curve], path: str | Path, *, title: str, t_end: float = 5.0) -> Path:
    """Velocity-time curves, one per case (paper Figs. 4, 5, 7, 9)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _draw_velocity(ax, curves, t_end=t_end)
    _finish(ax, title)
    return _save(fig, path)


def trajectory_figure(curves: Sequence[Curve], path: str | Path, *, title: str, t_end: float = 20.0) -> Path:
    """Side-view trajectories, one per case (paper Figs. 6, 8, 10)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _draw_trajectory(ax, curves, t_end=t_end)
    _finish(ax, title)
    return _save(fig, path)


def velocity_and_trajectory(curves: Sequence[Curve], path: str | Path, *, title: str, t_end: float = 5.0) -> Path:
    """Both panels side by side (`para-sim jump --plot`)."""
    fig, (ax_v, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2))
    _draw_velocity(ax_v, curves, t_end=t_end)
    _draw_trajectory(ax_t, curves, t_end=t_end)
    _finish(ax_v, f"{title}: velocity")
    _finish(ax_t, f"{title}: trajectory")
    return _save(fig, path)


def xy_figure(series: Sequence[tuple[str, Sequence[float], Sequence[float]]], path: str | Path, *, title: str,
              xlabel: str, ylabel: str, hline: tuple[float, str] | None = None,
              marks: Sequence[tuple[float, float, str]] = ()) -> Path:
    """Lines with markers, optional horizontal reference line and labelled points (Figs. 3, 12-14)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, xs, ys in series:
        ax.plot(xs, ys, "o-" if len(xs) <= 50 else "-", label=label, ms=4)
    if hline is not None:
        ax.axhline(hline[0], color="red", ls="--", lw=1.2, label=hline[1])
    for (x, y, label), marker, size in zip(marks, ("s", "^", "x", "D"), (9, 8, 9, 6), strict=False):
        ax.plot([x], [y], marker, ms=size, mew=2, label=label)
    ax.set(xlabel=xlabel, ylabel=ylabel)
    _finish(ax, title)
    return _save(fig, path)

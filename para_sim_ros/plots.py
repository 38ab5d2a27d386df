"""Figures in the manner of the paper's (matplotlib, Agg, PNG written atomically)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from para_sim_ros.fileio import atomic_write  # noqa: E402
from para_sim_ros.physics.engine import Phase  # noqa: E402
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


def velocity_and_trajectory(runs: Sequence[tuple[str, Run, int]], path: str | Path, *, title: str,
                            t_end: float = 5.0) -> Path:
    """Speed vs time since exit and side-view trajectory (height lost vs horizontal distance)."""
    fig, (ax_v, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2))
    for label, run, j in runs:
        k, t = airborne_window(run, j, t_end=t_end)
        tr = run.trajectory
        ax_v.plot(t, tr.speed[k, j], label=label)
        x0 = run.systems[j].speed * run.summary.exit_time[j]
        ax_t.plot(tr.x[k, j] - x0, tr.z[k, j] - run.systems[j].altitude, label=label)
        for name, when in (("line stretch", run.summary.line_stretch_time[j]),
                           ("full inflation", run.summary.full_inflation_time[j])):
            if np.isfinite(when) and when - run.summary.exit_time[j] <= t_end:
                ax_v.plot(when - run.summary.exit_time[j], np.interp(when, tr.t, tr.speed[:, j]), "k.", ms=4)
    ax_v.set(xlabel="time since exit t (s)", ylabel="speed v (m/s)", title=f"{title}: velocity")
    ax_t.set(xlabel="horizontal distance from exit x (m)", ylabel="height change z (m)", title=f"{title}: trajectory")
    for ax in (ax_v, ax_t):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax_v.annotate("dots: line stretch, full inflation", xy=(0.98, 0.97), xycoords="axes fraction",
                  ha="right", va="top", fontsize=7)
    return _save(fig, path)

"""Figures in the manner of the paper's (matplotlib, Agg, PNG written atomically)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from para_sim_ros.fileio import atomic_write  # noqa: E402
from para_sim_ros.physics.dynamics import Phase  # noqa: E402
from para_sim_ros.physics.run import Run  # noqa: E402


def save(fig: Figure, path: str | Path) -> Path:
    """Save a figure as PNG atomically and close it."""
    out = atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight"))
    plt.close(fig)
    return out


def airborne_window(run: Run, j: int, *, t_end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices of jumper j from its exit to t_end (or landing), and its times from exit."""
    tr = run.path()
    t0 = run.summary.exit_time[j]
    stop = run.summary.landing_time[j] if t_end is None else t0 + t_end
    k = np.flatnonzero((tr.t >= t0) & (tr.t <= stop) & (tr.phase[:, j] != Phase.ABOARD))
    return k, tr.t[k] - t0


Curve = tuple[str, Run, int]
#: A figure's x or y values.
Values = Sequence[float] | np.ndarray
#: Line styles of the blocks of a grouped figure (one block of curves per model profile).
BLOCK_STYLES = ("-", "--", ":", "-.")


def _block_style(k: int, n: int, blocks: int) -> dict[str, Any]:
    """Curve k of n in `blocks` equal blocks: the same colour per case across blocks, a line style per block."""
    if blocks <= 1:
        return {}
    per = max(n // blocks, 1)
    return {"color": f"C{(k % per) % 10}", "ls": BLOCK_STYLES[min(k // per, len(BLOCK_STYLES) - 1)]}


def _draw_velocity(ax: Axes, curves: Sequence[Curve], *, t_end: float, blocks: int = 1) -> None:
    """Speed vs time since exit, dots at line stretch and full inflation."""
    for c, (label, run, j) in enumerate(curves):
        k, t = airborne_window(run, j, t_end=t_end)
        tr = run.path()
        (line,) = ax.plot(t, tr.speed[k, j], label=label, **_block_style(c, len(curves), blocks))
        for when in (run.summary.line_stretch_time[j], run.summary.full_inflation_time[j]):
            since = when - run.summary.exit_time[j]
            if np.isfinite(when) and since <= t_end:
                ax.plot(since, np.interp(when, tr.t, tr.speed[:, j]), ".", color=line.get_color(), ms=7)
    ax.set(xlabel="time since exit t (s)", ylabel="speed v (m/s)")
    ax.annotate("dots: line stretch, full inflation", xy=(0.98, 0.97), xycoords="axes fraction",
                ha="right", va="top", fontsize=7)


def _draw_trajectory(ax: Axes, curves: Sequence[Curve], *, t_end: float, blocks: int = 1) -> None:
    """Side view: height change vs horizontal distance from the exit point."""
    for c, (label, run, j) in enumerate(curves):
        k, _ = airborne_window(run, j, t_end=t_end)
        tr = run.path()
        x0, y0, _ = tr.position_at(j, float(run.summary.exit_time[j]))  # the exit event: an exact knot
        ax.plot(np.hypot(tr.x[k, j] - x0, tr.y[k, j] - y0), tr.z[k, j] - run.systems[j].altitude, label=label,
                **_block_style(c, len(curves), blocks))
    ax.set(xlabel="horizontal distance from the exit point (m)", ylabel="height change z (m)")


def _finish(ax: Axes, title: str) -> None:
    """Grid, legend and title."""
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)


def velocity_figure(curves: Sequence[Curve], path: str | Path, *, title: str, t_end: float = 5.0,
                    blocks: int = 1) -> Path:
    """Velocity-time curves, one per case (paper Figs. 4, 5, 7, 9); blocks: see _block_style."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _draw_velocity(ax, curves, t_end=t_end, blocks=blocks)
    _finish(ax, title)
    return save(fig, path)


def trajectory_figure(curves: Sequence[Curve], path: str | Path, *, title: str, t_end: float = 20.0,
                      blocks: int = 1) -> Path:
    """Side-view trajectories, one per case (paper Figs. 6, 8, 10); blocks: see _block_style."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _draw_trajectory(ax, curves, t_end=t_end, blocks=blocks)
    _finish(ax, title)
    return save(fig, path)


def velocity_and_trajectory(curves: Sequence[Curve], path: str | Path, *, title: str, t_end: float = 5.0) -> Path:
    """Both panels side by side (`para-sim jump --plot`)."""
    fig, (ax_v, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2))
    _draw_velocity(ax_v, curves, t_end=t_end)
    _draw_trajectory(ax_t, curves, t_end=t_end)
    _finish(ax_v, f"{title}: velocity")
    _finish(ax_t, f"{title}: trajectory")
    return save(fig, path)


def xy_figure(series: Sequence[tuple[str, Values, Values]], path: str | Path, *, title: str,
              xlabel: str, ylabel: str, hline: tuple[float, str] | None = None,
              marks: Sequence[tuple[float, float, str]] = (), scatter: bool = False, blocks: int = 1) -> Path:
    """Lines with markers (or points, scatter), a horizontal reference line, labelled points (Figs. 3, 12-15).

    blocks: the line series come in this many equal blocks (one per model profile), see _block_style.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    lines = len(series) - 1 if scatter else len(series)
    for k, (label, xs, ys) in enumerate(series):
        if scatter and k < len(series) - 1:
            hollow: dict[str, Any] = {"mfc": "none"} if blocks > 1 and k >= lines // blocks else {}
            ax.plot(xs, ys, "o", label=label, ms=4, **hollow)
        elif scatter:  # the last series of a scatter figure is its reference line
            order = np.argsort(xs)
            ax.plot(np.asarray(xs)[order], np.asarray(ys)[order], "k:", label=label, lw=1)
        else:
            style = _block_style(k, lines, blocks)
            ax.plot(xs, ys, ("o" if len(xs) <= 50 else "") + style.pop("ls", "-"), label=label, ms=4, **style)
    if hline is not None:
        ax.axhline(hline[0], color="red", ls="--", lw=1.2, label=hline[1])
    for (x, y, label), marker, size in zip(marks, ("s", "^", "x", "D"), (9, 8, 9, 6), strict=False):
        ax.plot([x], [y], marker, ms=size, mew=2, label=label)
    ax.set(xlabel=xlabel, ylabel=ylabel)
    _finish(ax, title)
    return save(fig, path)


def histogram_figure(samples: Sequence[tuple[str, np.ndarray]], path: str | Path, *, title: str, xlabel: str,
                     lines: Sequence[tuple[float, str]] = ()) -> Path:
    """Overlaid histograms (one per label) with labelled vertical reference lines (Monte Carlo)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    finite = [x[np.isfinite(x)] for _, x in samples]
    allx = np.concatenate(finite) if finite else np.zeros(0)
    spread = bool(allx.size) and allx.max() > allx.min()
    bins: int | list[float] = np.linspace(allx.min(), allx.max(), 41).tolist() if spread else 20
    for (label, _), x in zip(samples, finite, strict=True):
        if x.size:
            ax.hist(x, bins=bins, histtype="step", lw=1.4, label=label)
    for (x, label), style in zip(lines, ("--", ":", "-."), strict=False):
        ax.axvline(x, color="red", ls=style, lw=1.2, label=label)
    ax.set(xlabel=xlabel, ylabel="runs")
    _finish(ax, title)
    return save(fig, path)


def probability_figure(labels: Sequence[str], p: Sequence[float], ci: Sequence[tuple[float, float]],
                       path: str | Path, *, title: str, ylabel: str) -> Path:
    """Probabilities per pair with their 95 % intervals as error bars."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    x = np.arange(len(labels))
    pv = np.asarray(p, dtype=float)
    lo = np.maximum(pv - np.array([c[0] for c in ci]), 0.0)
    hi = np.maximum(np.array([c[1] for c in ci]) - pv, 0.0)
    ax.bar(x, pv, color="tab:blue", alpha=0.6)
    ax.errorbar(x, pv, yerr=[lo, hi], fmt="none", ecolor="black", capsize=4, label="95 % Wilson interval")
    ax.set_xticks(x, labels, rotation=45 if len(labels) > 8 else 0)
    ax.set(ylabel=ylabel, ylim=(0.0, max(1e-3, float(np.max(pv + hi)) * 1.15) if pv.size else 1.0))
    _finish(ax, title)
    return save(fig, path)


def grouped_probability_figure(labels: Sequence[str],
                               series: Sequence[tuple[str, Sequence[float], Sequence[tuple[float, float]]]],
                               path: str | Path, *, title: str, ylabel: str) -> Path:
    """Probabilities per pair, one bar per series (a criterion) side by side, each with its 95 % interval."""
    fig, ax = plt.subplots(figsize=(max(6.4, 0.9 * len(labels) * max(1, len(series)) * 0.45 + 2.0), 5.0))
    x = np.arange(len(labels))
    width = 0.8 / max(1, len(series))
    top = 1e-3
    for k, (name, p, ci) in enumerate(series):
        pv = np.asarray(p, dtype=float)
        lo = np.maximum(pv - np.array([c[0] for c in ci]), 0.0)
        hi = np.maximum(np.array([c[1] for c in ci]) - pv, 0.0)
        at = x - 0.4 + width * (k + 0.5)
        ax.bar(at, pv, width=width * 0.95, alpha=0.75, label=name)
        ax.errorbar(at, pv, yerr=[lo, hi], fmt="none", ecolor="black", capsize=2, lw=0.8)
        top = max(top, float(np.max(pv + hi, initial=0.0)))
    ax.set_xticks(x, labels, rotation=45 if len(labels) > 8 else 0)
    ax.set(ylabel=ylabel, ylim=(0.0, min(1.05, top * 1.2)))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, frameon=False)
    ax.set_title(title)
    return save(fig, path)


def footprint_figure(points: Sequence[tuple[str, np.ndarray, np.ndarray]],
                     ellipses: Sequence[Sequence[tuple[np.ndarray, dict[str, float], str]]], path: str | Path, *,
                     title: str, drop_zone: tuple[float, float, float] | None = None) -> Path:
    """Landing points per jumper (east, north, m) with their probability ellipses and the drop zone.

    ellipses[j]: (centre, {semi_major, semi_minor, orientation_deg}, label) per level; drop_zone:
    (length along the track m, width m, heading deg true), centred on the target at the origin.
    """
    from matplotlib.patches import Ellipse, Polygon

    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    for (label, e, n), ells in zip(points, ellipses, strict=True):
        (dots,) = ax.plot(e, n, ".", ms=2, alpha=0.35, label=label)
        for centre, el, style in ells:
            ax.add_patch(Ellipse(tuple(centre), 2 * el["semi_major"], 2 * el["semi_minor"], angle=el["orientation_deg"],
                                 fill=False, ls=style, lw=1.3, color=dots.get_color()))
    if drop_zone is not None:
        length, width, heading = drop_zone
        psi = np.radians(heading)
        along, left = np.array([np.sin(psi), np.cos(psi)]), np.array([-np.cos(psi), np.sin(psi)])
        corners = [s * along * length / 2 + t * left * width / 2 for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        ax.add_patch(Polygon(corners, closed=True, fill=False, color="black", lw=1.5, label="drop zone"))
    ax.plot([0.0], [0.0], "k+", ms=12, mew=2, label="target")
    ax.set(xlabel="east m", ylabel="north m", aspect="equal")
    ax.autoscale_view()
    _finish(ax, title)
    return save(fig, path)


def formation_figure(run: Run, worst: Sequence[tuple[str, str]], separations: np.ndarray, path: str | Path, *,
                     at: float, title: str) -> Path:
    """A formation at its worst moment, and the separations of its worst cross-stick pairs.

    Side and plan views of every jumper in the air, coloured by aircraft, the worst pairs (ids
    leader, follower) joined by a line; their separation over time on the right: `separations`
    (samples × pairs, m, NaN unless both are in the air: cluster.pairs.separations).
    """
    tr = run.path()
    ids = [s.id for s in run.systems]
    planes = list(dict.fromkeys(s.aircraft for s in run.systems))
    i = int(np.argmin(np.abs(tr.t - at)))
    up = (tr.phase[i] > Phase.ABOARD) & (tr.phase[i] < Phase.LANDED)
    fig, (side, plan, sep) = plt.subplots(1, 3, figsize=(15, 4.6))
    for c, a in enumerate(planes):
        k = np.flatnonzero(np.array([s.aircraft == a for s in run.systems]) & up)
        colour = f"C{c % 10}"
        side.plot(tr.x[i, k], tr.z[i, k], ".", color=colour, label=a, ms=5)
        plan.plot(tr.x[i, k], tr.y[i, k], ".", color=colour, ms=5)
    for a, b in worst:  # joined where both are in the air at that moment
        ja, jb = ids.index(a), ids.index(b)
        if not (up[ja] and up[jb]):
            continue
        for ax, col in ((side, tr.z), (plan, tr.y)):
            ax.plot([tr.x[i, ja], tr.x[i, jb]], [col[i, ja], col[i, jb]], "k-", lw=0.8)
    side.set(xlabel="east x (m)", ylabel="height z (m)", title=f"side view at t = {tr.t[i]:.2f} s")
    plan.set(xlabel="east x (m)", ylabel="north y (m)", title="plan view (lines: the worst cross pairs)")
    plan.set_aspect("equal", adjustable="datalim")
    side.legend(fontsize=7, ncol=max(1, len(planes) // 5), loc="best")
    for q, (a, b) in enumerate(worst):
        sep.plot(tr.t, separations[:, q], label=f"{a}-{b}")
    sep.axvline(tr.t[i], color="0.6", lw=0.8)
    sep.set(xlabel="time t (s)", ylabel="separation (m)", title="worst cross-stick pairs (grey: the moment drawn)")
    sep.legend(fontsize=7)
    fig.suptitle(title)
    return save(fig, path)

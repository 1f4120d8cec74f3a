"""Figures of the symbol level: the proto-symbol space and the recognition timeline.

Rendering uses matplotlib's Agg canvas on a :class:`matplotlib.figure.Figure` created inside
each function (no ``pyplot``, no global backend switch, nothing at import time), so plotting
works headless and never disturbs an interactive session. The figures take a space and
arrays; the command ``mimetic plot space`` that gathers them is in :mod:`mimetic.cli.commands`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mimetic.errors import DataFormatError

__all__ = ["plot_space", "plot_timeline", "ellipse_params"]


def ellipse_params(cov: np.ndarray, n_sigma: float = 2.0) -> tuple[float, float, float]:
    """``(width, height, angle_deg)`` of the ``n_sigma`` ellipse of a 2x2 covariance.

    Width and height are full axis lengths (2 * n_sigma * sqrt(eigenvalue)), in the units of
    the space; the angle is that of the major axis from the first axis [deg].
    """
    c = 0.5 * (np.asarray(cov, dtype=float) + np.asarray(cov, dtype=float).T)
    vals, vecs = np.linalg.eigh(c)
    vals = np.clip(vals, 0.0, None)
    major = vecs[:, 1]
    angle = float(np.degrees(np.arctan2(major[1], major[0])))
    return (2 * n_sigma * float(np.sqrt(vals[1])), 2 * n_sigma * float(np.sqrt(vals[0])), angle)


def _new_figure(size: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _colours(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


_LABEL_OFFSETS = [(7, 5), (7, -13), (-7, 5), (-7, -13), (0, 11), (0, -18), (12, -4),
                  (-12, -4), (16, 14), (16, -22), (-16, 14), (-16, -22), (0, 24), (0, -30),
                  (26, -4), (-26, -4), (30, 22), (-30, 22), (30, -30), (-30, -30)]


def _place_labels(fig: Any, ax: Any, xy: np.ndarray, names: Sequence[str]) -> list[Any]:
    """Label each point of ``xy`` without overlapping another label or point.

    Greedy: each label tries offsets of growing distance (display points) and keeps the first
    whose text box overlaps no earlier label and no symbol marker; a label placed away from
    its point gets a thin leader line. Text extents come from the figure's own renderer, so
    the placement holds for the font and size actually drawn. Returns the labels' boxes
    (display coordinates).
    """
    renderer = fig.canvas.get_renderer()
    fig.canvas.draw()  # fixes the data limits -> display transform
    to_disp = ax.transData.transform
    marks = [to_disp(p) for p in xy]
    radius = 7.0 * fig.dpi / 72.0  # marker radius [px] (s=90 -> ~9.5 pt wide)
    placed: list[Any] = []
    for j, nm in enumerate(names):
        best = None
        for k, (dx, dy) in enumerate(_LABEL_OFFSETS):
            ann = ax.annotate(nm, tuple(xy[j]), xytext=(dx, dy), textcoords="offset points",
                              ha="left" if dx > 0 else ("right" if dx < 0 else "center"),
                              fontsize=9, fontweight="bold", zorder=5,
                              arrowprops=None if k < 4 else {"arrowstyle": "-", "lw": 0.5,
                                                             "color": "0.4"})
            box = ann.get_window_extent(renderer).expanded(1.04, 1.1)
            hits_label = any(box.overlaps(b) for b in placed)
            hits_mark = any(box.x0 - radius < m[0] < box.x1 + radius
                            and box.y0 - radius < m[1] < box.y1 + radius
                            for i, m in enumerate(marks) if i != j)
            if not hits_label and not hits_mark:
                best = (ann, box)
                break
            ann.remove()
        if best is None:  # crowded: the last candidate, drawn anyway
            dx, dy = _LABEL_OFFSETS[-1]
            ann = ax.annotate(nm, tuple(xy[j]), xytext=(dx, dy), textcoords="offset points",
                              fontsize=9, fontweight="bold", zorder=5,
                              arrowprops={"arrowstyle": "-", "lw": 0.5, "color": "0.4"})
            best = (ann, ann.get_window_extent(renderer))
        placed.append(best[1])
    return placed


def plot_space(
    space: Any,
    path: str | Path,
    *,
    trace: Any = None,
    compensation: Any = None,
    title: str | None = None,
    dims: int = 2,
) -> Path:
    """Write a PNG of a proto-symbol space.

    Left panel: the symbols as labelled points in the first two MDS dimensions (or three with
    ``dims=3``), the 2-sigma ellipses of the sparseness compensation Gaussians
    (``compensation.means``, ``compensation.covs``; 2-D view only) and the recognised
    trajectory ``trace.points`` coloured by ``trace.times`` [s]. Right panel: the MDS
    eigenvalue spectrum (dimensions kept in the space highlighted, negative eigenvalues --
    non-Euclidean part of the distances -- in red). The stress is in the title.

    Args:
        space: a fitted ``ProtoSymbolSpace`` (``names``, ``coords``, ``eigenvalues``, ``stress``).
        path: PNG file to write (folders are created).
        trace: a ``RecognitionTrace`` (``times`` (M,) s, ``points`` (M, k)) or None.
        compensation: a ``SparsenessCompensation`` or None.
        title: figure title (default "proto-symbol space").
        dims: 2 or 3 MDS dimensions in the left panel.

    Returns:
        The path written.
    """
    if dims not in (2, 3):
        raise DataFormatError(f"dims must be 2 or 3, got {dims}", field="dims")
    from matplotlib.patches import Ellipse

    coords = np.asarray(space.coords, dtype=float)
    k = coords.shape[1]
    pad = max(0, dims - k)
    if pad:
        coords = np.hstack([coords, np.zeros((coords.shape[0], pad))])
    names = list(space.names)
    cols = _colours(len(names))
    fig = _new_figure((12.0, 5.6))
    gs = fig.add_gridspec(1, 2, width_ratios=[2.2, 1.0])
    ax = fig.add_subplot(gs[0, 0], projection="3d" if dims == 3 else None)
    pts = None
    if trace is not None and len(trace.times) > 0:
        pts = np.asarray(trace.points, dtype=float)
        if pts.shape[1] < dims:
            pts = np.hstack([pts, np.zeros((pts.shape[0], dims - pts.shape[1]))])
        t = np.asarray(trace.times, dtype=float)
        xyz = [pts[:, i] for i in range(dims)]
        ax.plot(*xyz, color="0.6", lw=0.6, zorder=5.5)
        sc = ax.scatter(*xyz, c=t, cmap="viridis", s=9, zorder=6)
        fig.colorbar(sc, ax=ax, shrink=0.8, label="recognised trajectory: time [s]")
    if compensation is not None and dims == 2:
        means = np.asarray(compensation.means, dtype=float)
        covs = np.asarray(compensation.covs, dtype=float)
        for j in range(min(len(names), means.shape[0])):
            if means.shape[1] < 2:
                break
            w, h, ang = ellipse_params(covs[j][:2, :2])
            ax.add_patch(Ellipse(tuple(means[j, :2]), w, h, angle=ang, fill=False,
                                 ec=cols[j], lw=1.2, ls="--", zorder=3))
    for j, nm in enumerate(names):
        xyz = [coords[j, i] for i in range(dims)]
        ax.scatter(*xyz, s=90, color=cols[j], edgecolor="k", zorder=4)
        if dims == 3:
            ax.text(*xyz, "  " + nm, fontsize=9, zorder=5)
    ax.set_xlabel("MDS dim 1")
    ax.set_ylabel("MDS dim 2" if k >= 2 else "MDS dim 2 (space is 1-D)")
    if dims == 3:
        ax.set_zlabel("MDS dim 3")
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        if compensation is not None:
            ax.plot([], [], ls="--", color="0.3", label="2-sigma compensation Gaussian")
            ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{len(names)} proto-symbols, first {dims} of {k} dimensions")

    ev = np.asarray(space.eigenvalues, dtype=float)
    ax2 = fig.add_subplot(gs[0, 1])
    idx = np.arange(1, len(ev) + 1)
    colour = ["tab:red" if v < 0 else ("tab:blue" if i < k else "0.7") for i, v in
              enumerate(ev)]
    ax2.bar(idx, ev, color=colour)
    for i, v in zip(idx, ev, strict=True):
        ax2.annotate(f"{v:.3g}", (i, v), xytext=(0, 2 if v >= 0 else -10),
                     textcoords="offset points", ha="center", fontsize=7)
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_xlabel("eigenvalue index")
    ax2.set_ylabel("MDS eigenvalue")
    ax2.set_title(f"spectrum (blue: {k} kept, red: negative)")
    ax2.grid(alpha=0.3, axis="y")
    fig.suptitle(f"{title or 'proto-symbol space'} -- MDS stress {float(space.stress):.4f}")
    caption = ["MDS stress: how much the layout distorts the symmetrised KL pseudo-distances "
               "between the HMMs (0 = exact)."]
    if compensation is not None and dims == 2:
        caption.append("Dashed ellipses (sparseness compensation): 2-sigma Gaussians of where "
                       "recognised windows of each symbol land; they pull a recognised point "
                       "onto the region its symbol actually occupies.")
    if np.any(ev < 0):
        caption.append("Red bars: negative MDS eigenvalues, the part of the distances that no "
                       "Euclidean layout can reproduce.")
    fig.text(0.01, 0.005, "\n".join(caption), fontsize=7.5, color="0.25", va="bottom",
             ha="left", wrap=True)
    fig.get_layout_engine().set(rect=(0.0, 0.035 * len(caption), 1.0,
                                      1.0 - 0.035 * len(caption)))
    if dims == 2:  # last: the layout (colour bar, spectrum, captions) is final by now
        _place_labels(fig, ax, coords[:, :2], names)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


def plot_timeline(
    times: np.ndarray,
    true: np.ndarray | None,
    recognised: np.ndarray,
    names: Sequence[str],
    path: str | Path,
    *,
    weights: np.ndarray | None = None,
    title: str | None = None,
) -> Path:
    """Write a PNG of true vs recognised symbol over time (and the symbol weights).

    Args:
        times: (M,) window times [s].
        true: (M,) true symbol index per window (or None if unknown; -1 = no symbol).
        recognised: (M,) recognised (most likely) symbol index per window.
        names: symbol names (index -> name).
        path: PNG to write.
        weights: (M, N) recognition weights, drawn as a stacked area below, or None.
        title: figure title.
    """
    t = np.asarray(times, dtype=float)
    rec = np.asarray(recognised)
    cols = _colours(len(names))
    rows = 2 if weights is not None else 1
    fig = _new_figure((12.0, 3.2 * rows + 0.6))
    ax = fig.add_subplot(rows, 1, 1)
    axes = [ax] + [fig.add_subplot(rows, 1, r + 1, sharex=ax) for r in range(1, rows)]
    if len(t):
        ax.set_xlim(float(t[0]), float(t[-1]))
    if true is not None:
        tr = np.asarray(true, dtype=float)
        tr = np.where(tr < 0, np.nan, tr)
        ax.step(t, tr, where="post", color="k", lw=3.0, alpha=0.35, label="true pattern")
    ax.scatter(t, rec, c=[cols[int(i)] for i in rec], s=10, label="recognised", zorder=3)
    if true is not None:
        wrong = np.asarray(true) != rec
        ax.scatter(t[wrong], rec[wrong], marker="x", color="tab:red", s=22, zorder=4,
                   label="wrong")
        acc = float(np.mean(~wrong)) if len(rec) else float("nan")
        ax.set_title(f"recognition timeline: {acc:.1%} of {len(rec)} windows correct")
    ax.set_yticks(range(len(names)), list(names))
    ax.set_ylim(-0.5, len(names) - 0.5)
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncols=3)
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        axes[1].stackplot(t, w.T, colors=cols[: w.shape[1]], labels=list(names))
        axes[1].set_ylim(0, 1)
        axes[1].set_ylabel("weight")
        axes[1].set_xlabel("time [s]")
        axes[1].legend(loc="upper left", fontsize=7, ncols=min(len(names), 9))
    if title:
        fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out

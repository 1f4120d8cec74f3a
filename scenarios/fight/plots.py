"""Figures of a virtual fight: the synchronised timeline and the three recognised trajectories.

- :func:`plot_fight_timeline` -- ``fight_timeline.png``, time [s] on a shared x axis, one
  panel per level, the attack onsets as dashed lines through all of them:

  1. *person*: the person's true pattern (grey band, the decision log's ``person_label``) and
     the recognised proto symbol (dots, ``person_best``), the attacks named at their onsets;
  2. *interaction*: the recognised meta symbol (dots, ``meta_best``), the meta pattern being
     played (line, ``meta_playing``) and the recognised symbol's weight (right axis);
  3. *robot*: the robot's played patterns (bars from the player's history, each cut by the
     next one), the reply of every attack marked (green: the demonstrated defence, red: not);
  4. *hits*: hits taken, kicks blocked and counters landed, at the hit test's contact time
     when a :class:`~.hits.HitTest` is given, else at the attack's onset / the counter's
     start.

- :func:`plot_fight_spaces` -- ``person_space.png``, ``robot_space.png``, ``meta_space.png``:
  :func:`mimetic.plotting.space.plot_space` of each space with the recognised trajectory
  (``x_person``, ``x_robot``, ``y`` of the decision log) coloured by time and the space's
  sparseness compensation ellipses.

Matplotlib's Agg canvas on a :class:`~matplotlib.figure.Figure` (no ``pyplot``), as in
:mod:`mimetic.plotting.space`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_scenarios.fight.hits import HitTest

from mimetic.interaction.model import InteractionModel
from mimetic.interaction.playback import PlayedPattern
from mimetic.plotting.space import plot_space

__all__ = ["plot_fight_timeline", "plot_fight_spaces", "played_bars"]


@dataclass(frozen=True)
class _Trace:
    """What :func:`plot_space` reads of a ``RecognitionTrace``: ``times`` (M,) [s] and
    ``points`` (M, k)."""

    times: np.ndarray
    points: np.ndarray


def played_bars(history: Sequence[PlayedPattern], t_end: float
                ) -> list[tuple[float, float, int]]:
    """``(start [s], played time [s], symbol)`` of every played pattern, cut by the next one
    or ``t_end`` (as the score counts them)."""
    out = []
    for k, p in enumerate(history):
        stop = min(p.end, history[k + 1].start if k + 1 < len(history) else t_end)
        if stop > p.start:
            out.append((float(p.start), float(stop - p.start), int(p.symbol)))
    return out


#: legend to the right of a panel
_OUTSIDE: dict[str, Any] = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 7}


def _figure(size: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _rows(ax: Any, names: Sequence[str], label: str) -> None:
    ax.set_yticks(range(len(names)), list(names), fontsize=8)
    ax.set_ylim(-0.6, len(names) - 0.4)
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)


def _events(attacks: Sequence[Mapping[str, Any]], history: Sequence[PlayedPattern],
            robot_names: Sequence[str], hits: HitTest | None
            ) -> dict[str, list[tuple[float, str]]]:
    """``{"hit" | "blocked" | "landed": [(time [s], text)]}``."""
    ev: dict[str, list[tuple[float, str]]] = {"hit": [], "blocked": [], "landed": []}
    if hits is not None:
        for v in hits.attacks.values():
            if v.verdict in ("hit", "blocked") and v.time is not None:
                ev[v.verdict].append((float(v.time), f"{v.name} -> {v.part}"))
        for v in hits.counters.values():
            if v.verdict == "landed" and v.time is not None:
                ev["landed"].append((float(v.time), f"{v.name} -> {v.part}"))
        return ev
    for r in attacks:
        if r.get("hit") in ("hit", "blocked"):
            ev[str(r["hit"])].append((float(r["onset_s"]), str(r["attack"])))
        if r.get("counter_landed") and r.get("counter") and r.get("reply_onset_s") is not None:
            start = next((p.start for p in history if p.start > float(r["reply_onset_s"])
                          and robot_names[p.symbol] == r["counter"]), None)
            if start is not None:
                ev["landed"].append((float(start), str(r["counter"])))
    return ev


def plot_fight_timeline(run_log: Mapping[str, np.ndarray], attacks: Sequence[Mapping[str, Any]],
                        model: InteractionModel, history: Sequence[PlayedPattern],
                        path: str | Path, *, hits: HitTest | None = None,
                        t_end: float | None = None, title: str = "",
                        pushes: Sequence[Mapping[str, Any]] = ()) -> Path:
    """Write the fight's timeline PNG (see module doc).

    Args:
        run_log: ``FightReference.log.arrays()`` (``t`` [s], ``person_label``,
            ``person_best``, ``meta_best``, ``meta_playing``, ``meta_weight``).
        attacks: ``metrics["per_attack"]`` rows (``attack``, ``onset_s`` [s],
            ``reply``, ``reply_onset_s`` [s], ``right_reply``, ``hit``, ``counter``,
            ``counter_landed``).
        model: the interaction model (symbol names).
        history: the robot player's :class:`PlayedPattern` list.
        path: PNG to write (folders are created).
        hits: the run's hit test, for the contact times (else onsets are marked).
        t_end: end of the run [s] (default: the last decision or pattern start).
        title: figure title.
        pushes: ``metrics["pushes"]`` rows (:func:`~.scoring.push_rows`): a row of push
            marks under the hits (filled: a recovery step followed) and dotted lines.

    Returns:
        the path written.
    """
    t = np.asarray(run_log.get("t", []), dtype=float)
    pnames, mnames = list(model.person_space.names), list(model.meta.names)
    rnames = list(model.robot_space.names)
    ends = [float(t[-1]) if t.size else 0.0] + [p.start for p in history]
    end = float(t_end) if t_end is not None else max(ends) + 0.1
    fig = _figure((13.0, 9.0))
    gs = fig.add_gridspec(4, 1, height_ratios=[len(pnames), len(mnames) + 1, len(rnames), 1.6])
    ax1 = fig.add_subplot(gs[0])
    axes = [ax1] + [fig.add_subplot(gs[i], sharex=ax1) for i in (1, 2, 3)]
    ax1, ax2, ax3, ax4 = axes
    from matplotlib import colormaps

    cols = colormaps["tab10"]
    # 1. person: truth and recognition
    if t.size:
        idx = {n: i for i, n in enumerate(pnames)}
        labels = run_log.get("person_label")
        if labels is not None and len(labels) == t.size:
            true = np.array([idx.get(str(s), np.nan) for s in labels], dtype=float)
            ax1.step(t, true, where="post", color="k", lw=4.0, alpha=0.25,
                     label="true pattern")
        best = np.asarray(run_log["person_best"], dtype=int)
        ax1.scatter(t, best, s=7, c=[cols(i % 10) for i in best], zorder=3,
                    label="recognised")
    for r in attacks:
        ax1.text(float(r["onset_s"]), 1.01, str(r["attack"]), transform=ax1.get_xaxis_transform(),
                 fontsize=8, color="tab:red", va="bottom", ha="left")
    _rows(ax1, pnames, "person")
    if ax1.get_legend_handles_labels()[0]:
        ax1.legend(**_OUTSIDE)
    # 2. interaction state
    if t.size:
        mb = np.asarray(run_log["meta_best"], dtype=int)
        ax2.scatter(t, mb, s=7, color="tab:blue", zorder=3, label="recognised meta symbol")
        if "meta_playing" in run_log:
            ax2.step(t, np.asarray(run_log["meta_playing"], dtype=float), where="post",
                     color="tab:orange", lw=1.6, label="meta pattern played")
        tw = ax2.twinx()
        tw.plot(t, np.asarray(run_log["meta_weight"], dtype=float), color="0.45", lw=0.8,
                label="weight of the recognised symbol")
        tw.set_ylim(0.0, 1.05)
        tw.set_ylabel("weight", fontsize=8)
        h1, l1 = ax2.get_legend_handles_labels()
        h2, l2 = tw.get_legend_handles_labels()
        ax2.legend(h1 + h2, l1 + l2, **{**_OUTSIDE, "bbox_to_anchor": (1.06, 1.0)})
    _rows(ax2, mnames, "interaction")
    # 3. robot: played patterns and replies
    for start, dur, sym in played_bars(history, end):
        ax3.barh(sym, dur, left=start, height=0.6, color=cols(sym % 10), alpha=0.7,
                 edgecolor="k", lw=0.4)
    for r in attacks:
        if r.get("reply") in rnames and r.get("reply_onset_s") is not None:
            ok = bool(r.get("right_reply"))
            ax3.scatter(float(r["reply_onset_s"]), rnames.index(r["reply"]), marker="v", s=40,
                        color="tab:green" if ok else "tab:red", zorder=4, edgecolor="k")
    ax3.scatter([], [], marker="v", color="tab:green", edgecolor="k", label="right reply")
    ax3.scatter([], [], marker="v", color="tab:red", edgecolor="k", label="other reply")
    _rows(ax3, rnames, "robot")
    if ax3.get_legend_handles_labels()[0]:
        ax3.legend(**_OUTSIDE)
    # 4. hits
    ev = _events(attacks, history, rnames, hits)
    style = {"hit": ("X", "tab:red", "hit taken"), "blocked": ("s", "tab:blue", "blocked"),
             "landed": ("*", "tab:green", "counter landed")}
    for row, (key, (mk, c, lab)) in enumerate(style.items()):
        pts = ev[key]
        ax4.scatter([p[0] for p in pts], [row] * len(pts), marker=mk, s=70, color=c,
                    label=f"{lab}: {len(pts)}", zorder=3)
    labels = [s[2] for s in style.values()]
    applied = [r for r in pushes if r.get("applied")]
    if applied:
        for stepped in (False, True):
            pts = [float(r["time_s"]) for r in applied if bool(r["recovery_steps"]) == stepped]
            ax4.scatter(pts, [3] * len(pts), marker="P", s=70, color="tab:purple",
                        facecolor="tab:purple" if stepped else "none", zorder=3,
                        label=f"push{', stepped' if stepped else ''}: {len(pts)}")
        labels.append("push")
    ax4.set_yticks(range(len(labels)), labels, fontsize=8)
    ax4.set_ylim(-0.6, len(labels) - 0.4)
    if ax4.get_legend_handles_labels()[0]:
        ax4.legend(**_OUTSIDE)
    ax4.grid(alpha=0.3)
    ax4.set_xlabel("time [s]")
    for ax in axes:
        for r in attacks:
            ax.axvline(float(r["onset_s"]), color="tab:red", ls="--", lw=0.7, alpha=0.6)
        for r in applied:
            ax.axvline(float(r["time_s"]), color="tab:purple", ls=":", lw=0.9, alpha=0.7)
    ax1.set_xlim(0.0, end)
    n = len(attacks)
    right = sum(bool(r.get("right_reply")) for r in attacks)
    fig.suptitle(title or f"virtual fight: {n} attacks, {right} right replies, "
                 f"{len(ev['hit'])} hits taken, {len(ev['landed'])} counters landed")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


def _fits(comp: Any, space: Any) -> bool:
    means = np.asarray(getattr(comp, "means", np.zeros((0, 0))))
    return means.ndim == 2 and means.shape == (len(space.names), space.coords.shape[1])


def plot_fight_spaces(model: InteractionModel, run_log: Mapping[str, np.ndarray],
                      out_dir: str | Path) -> list[Path]:
    """Write ``person_space.png``, ``robot_space.png``, ``meta_space.png`` into ``out_dir``
    (see module doc); returns the paths."""
    t = np.asarray(run_log.get("t", []), dtype=float)
    out = Path(out_dir)
    jobs = (("person", model.person_space, model.person_compensation, "x_person"),
            ("robot", model.robot_space, model.robot_compensation, "x_robot"),
            ("meta", model.meta.space, model.meta.compensation, "y"))
    paths = []
    for name, space, comp, key in jobs:
        k = int(space.coords.shape[1])
        pts = np.asarray(run_log.get(key, np.zeros((0, k))), dtype=float).reshape(-1, k)
        trace = _Trace(t[: len(pts)], pts) if len(pts) == len(t) else None
        paths.append(plot_space(space, out / f"{name}_space.png", trace=trace,
                                compensation=comp if _fits(comp, space) else None,
                                title=f"{name} space: recognised trajectory of the fight"))
    return paths


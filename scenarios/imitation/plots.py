"""Figure of an imitation run: recognised symbol per window and the patterns performed.

``imitation_timeline.png`` (written by ``ImitationReference.write``,
:mod:`mimetic_scenarios.imitation.decision`): time [s] on x, one row per symbol; dots are the
most likely symbol of each window (filled: the person was moving, hollow: still), bars the
patterns the robot performed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from mimetic_scenarios.imitation.decision import PerformedPattern, TimelineEntry

__all__ = ["plot_timeline"]


def plot_timeline(timeline: Sequence[TimelineEntry], performed: Sequence[PerformedPattern],
                  names: Sequence[str], path: str | Path, *, title: str = "") -> None:
    """Recognised symbol per window (dots; filled = active) and performed patterns (bars)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    idx = {n: i for i, n in enumerate(names)}
    fig, ax = plt.subplots(figsize=(10, 3.8))
    t = np.array([e.t for e in timeline])
    y = np.array([idx[e.best] for e in timeline])
    act = np.array([e.active for e in timeline], dtype=bool)
    if len(t):
        ax.scatter(t[~act], y[~act], s=8, facecolors="none", edgecolors="0.5",
                   label="recognised (person still)")
        ax.scatter(t[act], y[act], s=10, color="C0", label="recognised (person moving)")
    for k, p in enumerate(performed):
        ax.barh(idx[p.name], p.end - p.start, left=p.start, height=0.6, color="C1", alpha=0.5,
                label="performed by the robot" if k == 0 else None)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("time [s]")
    ax.set_title(title or "imitation: recognised symbol and performed pattern")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

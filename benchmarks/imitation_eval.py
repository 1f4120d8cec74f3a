"""Held-out check of the imitation space on people it was never tuned on (PRECOG strikes).

The imitation settings of :class:`mimetic_scenarios.imitation.ImitationConfig` (arm swing, variance
floor) were chosen while looking at the Bandai punch / kick clips and SBU clips. This script
checks them on a dataset that played no part in that choice: every PRECOG punch and kick
segment (12 subjects; per-frame labels, retargeted with placo IK, resampled to the 30 ms
decision period) is recognised window by window (180 ms span, 30 ms step) in the robot's own
proto-symbol space (robot patterns only), and the segment's *family* (punch / kick) is the
majority over its windows whose most likely symbol is a punch or a kick -- the same family rule
as the imitate scenario's ``recognised_symbol``. Back fists and elbow strikes have no robot
counterpart and are left out.

Run: ``python -m mimetic_benchmarks.imitation_eval [--json OUT]`` (needs ``$MIMETIC_DATA``;
about 30 s with the retargeting cache warm).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from mimetic_robot.datasets import load_dataset
from mimetic_scenarios.imitation import ImitationConfig, train_imitation_space

from mimetic.paths import dataset_dir
from mimetic.symbols.recognition import StepwiseRecogniser

FAMILY = {"right_punch": "punch", "left_punch": "punch", "front_right_kick": "kick",
          "front_left_kick": "kick", "side_right_kick": "kick", "side_left_kick": "kick"}


def _resample(q: np.ndarray, dt_src: float, dt: float) -> np.ndarray:
    """Linear resampling of ``q (T, D)`` from period ``dt_src`` to ``dt`` [s]."""
    t_src = np.arange(q.shape[0]) * dt_src
    t_new = np.arange(0.0, t_src[-1] + 1e-9, dt)
    return np.stack([np.interp(t_new, t_src, q[:, j]) for j in range(q.shape[1])], axis=1)


def evaluate(data: Path) -> dict:
    """Family accuracy of PRECOG punch / kick segments in the imitation space."""

    cfg = ImitationConfig()
    space = train_imitation_space(cfg)
    rec = StepwiseRecogniser(space, span=cfg.span, step=cfg.dt)
    ds = load_dataset(data)
    counts: Counter = Counter()
    by_subject: Counter = Counter()
    for q, label, subject in zip(ds.sequences, ds.labels, ds.subjects, strict=True):
        if label not in FAMILY:
            continue
        qq = _resample(np.asarray(q), ds.dt, cfg.dt)
        if qq.shape[0] < rec.span_frames:
            continue
        names = [space.names[b].split("_")[0] for b in rec.run(qq).best]
        votes = Counter(n for n in names if n in ("punch", "kick"))
        pred = votes.most_common(1)[0][0] if votes else "none"
        counts[(FAMILY[label], pred)] += 1
        by_subject[(subject, FAMILY[label] == pred)] += 1
    out = {"confusion": {f"{a}->{b}": n for (a, b), n in sorted(counts.items())}}
    for fam in ("punch", "kick"):
        n = sum(v for (a, _), v in counts.items() if a == fam)
        out[f"{fam}_accuracy"] = counts[(fam, fam)] / n if n else float("nan")
        out[f"n_{fam}"] = n
    subjects = sorted({s for s, _ in by_subject})
    out["per_subject_accuracy"] = {
        s: by_subject[(s, True)] / (by_subject[(s, True)] + by_subject[(s, False)])
        for s in subjects}
    return out


def main(argv: list[str] | None = None) -> int:
    """Print (and optionally write) the held-out family accuracies."""

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", default=None, help="write the results here")
    args = p.parse_args(argv)
    res = evaluate(dataset_dir("precog"))
    print("imitation space (robot patterns only) on held-out PRECOG strikes")
    print(f"  punch segments recognised as punch: {res['punch_accuracy']:.3f} "
          f"({res['n_punch']} segments)")
    print(f"  kick segments recognised as kick:   {res['kick_accuracy']:.3f} "
          f"({res['n_kick']} segments)")
    print(f"  outcomes: {res['confusion']}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

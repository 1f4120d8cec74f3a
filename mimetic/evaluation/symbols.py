"""``mimetic eval symbols``: how well proto-symbols recognise and regenerate a dataset.

Figures (all on the dataset given with ``--data``, loaded by
:func:`mimetic_robot.datasets.load_dataset`):

* ``loo_accuracy``: cross-validated whole-sequence accuracy. ``--cv sequence`` (default):
  leave one sequence out; ``--cv subject``: leave one subject out (grouping by
  ``SequenceDataset.subjects``). In each fold one proto-symbol per class is trained on the
  remaining data and the whole held-out sequence is classified as by
  ``ProtoSymbolSpace.classify`` (maximum log-likelihood, start in state 1).
* ``window_accuracy``: from every held-out sequence, windows of ``window_frames`` frames at
  *every* start offset (every phase of the motion), each recognised by the free-start
  per-frame scores of the stepwise moving recognition (``StepwiseRecogniser.recognise_window(w)
  .best`` = argmax over symbols of ``HMMBank.score(w, free_start=True)``; the batched bank
  call is used directly, for all windows of a sequence at once); accuracy over all windows.
* ``confusion``: whole-sequence confusion matrix (rows true class, columns predicted), and
  ``window_confusion`` the same over windows.
* ``mds_stress``: stress of the proto-symbol space trained on all data.
* ``generation_rmse`` [rad]: for each symbol, the motion it generates (triple averaging, paper
  Appendix B, ``n_frames`` = the demonstrations' mean length) against the time-normalised mean
  of its demonstrations (each demonstration resampled linearly to the mean length, then
  averaged frame by frame); per symbol and mean. For scale, ``demo_spread_*`` is the mean RMSE
  of the demonstrations themselves to that mean.
* ``--perturb NOISE[,WARP]``: held-out sequences get Gaussian joint noise (std NOISE [rad])
  and a random smooth monotone time warp of strength WARP (see
  :func:`~mimetic.evaluation.perturb.time_warp`) before recognition; training data are never
  perturbed. The report is formatted by :mod:`mimetic.evaluation.report`.

**Fast, exact cross-validation.** The HMM training of :class:`~mimetic.symbols.hmm.LeftRightHMM` is
deterministic (time-split initialisation, no randomness), and a class's proto-symbol depends
only on that class's sequences. So when a fold holds out sequences of some classes only, the
symbols of all other classes are *identical* to those trained on all their data: they are
trained once and reused, and only the classes that lost sequences are retrained. Leave-one-
sequence-out on mimesis_mdb is therefore 7 + 109 single-symbol fits, not 109 x 7 -- with the
same result as refitting everything. The classification needs the symbols' likelihoods only
(not the MDS coordinates), so folds do not rebuild the space.

For ``--cv subject`` the trick does not apply (every subject performs every class, so every
fold retrains all symbols: 12 folds x 8 symbols for PRECOG); ``per_fold`` reports each held-out
subject's whole-sequence and window accuracy. Symbols of the complete data are fitted lazily,
only when a fold reuses them.

**Number of states.** ``--states`` default: ``min(20, max(2, median length // 3))`` frames of
the dataset's sequences (at least three frames per state on a typical sequence; 20 for
mimesis_mdb, whose sequences have 60-100 frames; 12 for PRECOG's strike segments, median 36
frames). The rule uses sequence lengths only, never labels. A left-to-right model with more
states than a segment has frames cannot use its last states, and PRECOG's elbow strikes are
as short as 16 frames.

**Cross-subject recognition on PRECOG** (retargeted strikes, ``mimetic_robot.datasets``; 350
segments of 12 subjects, 8 classes). Whole-segment accuracy under leave-one-subject-out is
flat in the number of states (6-15 states: 0.92-0.94, 20: 0.92, Baum-Welch 10 or 20
iterations alike) and in the relative variance floor (0-0.05). Per-subject normalisation
(subtracting each subject's neutral posture = median pose of its own label-0 frames, no labels
of strikes used) was tried and *lowered* it (0.906 vs 0.937 at 12 states): the retargeted
joint angles depend on limb directions only (not on limb lengths), so body shape leaves little
offset, and the neutral stance between strikes varies more than it tells. Trimming 2 frames
off both segment borders lowered it too (0.903; windows 0.754). Appending joint velocities
[rad/s, times 0.1 or 0.3] left it unchanged (0.929 / 0.931) and raised the 6-frame window
accuracy from 0.737 to 0.771, but would make the proto space a space of angles *and*
velocities; not worth it. So the default stays plain joint angles [rad] (the proto-symbol
space remains a space of robot joint trajectories, generation unchanged), with the
length-based number of states: 0.937 whole-segment, 0.737 window accuracy. Nothing is tuned
on the held-out subject. Figures: ``docs/precog-eval.md``.

Known caveat: datasets can contain identical sequences (mimesis_mdb: punch9 == punch10); they
are kept (they are real files) and listed in ``quirks``; leaving one out leaves its twin in
training.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mimetic.datasets.dataset import SequenceDataset
from mimetic.errors import ConfigError
from mimetic.evaluation.perturb import Perturbation, parse_perturb, perturb_sequence
from mimetic.evaluation.report import format_report
from mimetic.progress import progress
from mimetic.symbols.generation import (
    resample,  # linear resampling on normalised time
    triple_average,
)
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_bank import HMMBank
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = [
    "parse_perturb",
    "perturb_sequence",
    "resample",
    "time_normalised_mean",
    "auto_states",
    "evaluate_symbols",
    "format_report",
]

#: Default number of HMM states per proto-symbol.
DEFAULT_STATES = 20
#: Default Baum-Welch iterations.
DEFAULT_ITER = 20


def auto_states(ds: SequenceDataset, *, cap: int = DEFAULT_STATES) -> int:
    """Default number of states: ``min(cap, max(2, median sequence length // 3))``."""
    med = float(np.median([s.shape[0] for s in ds.sequences]))
    return int(min(cap, max(2, int(med) // 3)))


def time_normalised_mean(seqs: Sequence[np.ndarray], n_frames: int | None = None) -> np.ndarray:
    """Mean of ``seqs`` after resampling each to ``n_frames`` (default: mean length)."""
    if n_frames is None:
        n_frames = int(round(float(np.mean([s.shape[0] for s in seqs]))))
    return np.mean([resample(s, n_frames) for s in seqs], axis=0)


def _windows(x: np.ndarray, w: int) -> np.ndarray:
    """All windows of ``w`` frames of ``x`` (T, D) at every start offset: (T-w+1, w, D)."""
    v = np.lib.stride_tricks.sliding_window_view(x, (w, x.shape[1]))
    return np.ascontiguousarray(v[:, 0])


def _folds(ds: SequenceDataset, cv: str) -> list[list[int]]:
    if cv == "sequence":
        return [[i] for i in range(len(ds))]
    if cv == "subject":
        subjects = sorted(set(ds.subjects))
        if len(subjects) < 2:
            raise ConfigError(
                f"--cv subject needs sequences of at least 2 subjects; the dataset has "
                f"{len(subjects)} ({subjects[0]!r}); use --cv sequence", field="--cv")
        return [[i for i, s in enumerate(ds.subjects) if s == subj] for subj in subjects]
    raise ConfigError(f"unknown cross-validation {cv!r}: expected 'sequence' or 'subject'",
                      field="--cv")


def _fit_symbol(seqs: Sequence[np.ndarray], n_states: int, n_iter: int) -> Any:

    return LeftRightHMM(n_states, n_iter=n_iter).fit(list(seqs))


def evaluate_symbols(
    ds: SequenceDataset,
    *,
    cv: str = "sequence",
    n_states: int | None = None,
    window_frames: int = 6,
    perturb: Perturbation | None = None,
    seed: int = 0,
    n_iter: int = DEFAULT_ITER,
    n_dims: int = 3,
) -> dict[str, Any]:
    """Run the evaluation (see the module docstring) and return the JSON-ready result.

    Args:
        ds: the dataset (at least 2 classes).
        cv: ``"sequence"`` (leave one sequence out) or ``"subject"`` (leave one subject out).
        n_states: HMM states per symbol (default :func:`auto_states`).
        window_frames: window length [frames] for ``window_accuracy``.
        perturb: perturbation of held-out sequences, or None.
        seed: seed of the perturbations, MDS and generation.
        n_iter: Baum-Welch iterations.
        n_dims: dimension of the proto-symbol space (for ``mds_stress``).

    Raises:
        ConfigError: fewer than 2 classes, bad ``cv`` or ``window_frames``.
    """

    t_start = time.perf_counter()
    S = auto_states(ds) if n_states is None else int(n_states)
    if S < 1:
        raise ConfigError(f"expected --states >= 1, got {n_states}", field="--states")
    classes = list(ds.classes)
    if len(classes) < 2:
        raise ConfigError(f"need at least 2 classes to evaluate recognition, got {classes}",
                          field="labels")
    W = int(window_frames)
    if W < 1:
        raise ConfigError(f"expected --window-frames >= 1, got {window_frames}",
                          field="--window-frames")
    folds = _folds(ds, cv)
    cidx = {c: k for k, c in enumerate(classes)}
    by_class = {c: [i for i, lab in enumerate(ds.labels) if lab == c] for c in classes}

    t0 = time.perf_counter()
    full: dict[str, Any] = {}  # symbols trained on all data, fitted when first reused
    n_fits = 0
    N = len(classes)
    conf = np.zeros((N, N), dtype=np.int64)
    wconf = np.zeros((N, N), dtype=np.int64)
    errors: list[dict[str, str]] = []
    predictions: dict[str, str] = {}
    per_fold: list[dict[str, Any]] = []
    for fold in progress(folds, desc=f"eval symbols ({cv} folds)", unit="fold"):
        held = set(fold)
        avail: list[str] = []
        models = []
        for c in classes:
            if not held.intersection(by_class[c]):
                if c not in full:
                    full[c] = _fit_symbol([ds.sequences[i] for i in by_class[c]], S, n_iter)
                    n_fits += 1
                avail.append(c)
                models.append(full[c])
                continue
            rest = [ds.sequences[i] for i in by_class[c] if i not in held]
            if rest:
                avail.append(c)
                models.append(_fit_symbol(rest, S, n_iter))
                n_fits += 1
        bank = HMMBank(models)
        seq_before, win_before = int(np.trace(conf)), int(np.trace(wconf))
        n_win_before = int(wconf.sum())
        for i in fold:
            x = ds.sequences[i]
            if perturb is not None:
                x = perturb_sequence(x, np.random.default_rng([seed, i]), perturb)
            true = cidx[ds.labels[i]]
            pred = cidx[avail[int(np.argmax(bank.score(x, free_start=False)))]]
            conf[true, pred] += 1
            predictions[ds.names[i]] = classes[pred]
            if pred != true:
                errors.append({"name": ds.names[i], "true": classes[true],
                               "predicted": classes[pred]})
            if x.shape[0] >= W:
                best = np.argmax(bank.score(_windows(x, W), free_start=True), axis=1)
                pw = np.array([cidx[avail[b]] for b in best])
                np.add.at(wconf[true], pw, 1)
        if cv == "subject":
            n_w = int(wconf.sum()) - n_win_before
            per_fold.append({
                "subject": ds.subjects[fold[0]],
                "n_sequences": len(fold),
                "accuracy": (int(np.trace(conf)) - seq_before) / len(fold),
                "n_windows": n_w,
                "window_accuracy": ((int(np.trace(wconf)) - win_before) / n_w if n_w
                                    else float("nan")),
            })
    t_cv = time.perf_counter() - t0

    t0 = time.perf_counter()
    space, gen = _space_and_generation(ds, S, n_iter, n_dims, seed)
    t_space = time.perf_counter() - t0

    n_seq = int(conf.sum())
    n_win = int(wconf.sum())
    result: dict[str, Any] = {
        "n_symbols": N,
        "loo_accuracy": float(np.trace(conf) / n_seq) if n_seq else float("nan"),
        "window_accuracy": float(np.trace(wconf) / n_win) if n_win else float("nan"),
        "window_frames": W,
        "confusion": {"labels": classes, "matrix": conf.tolist()},
        "window_confusion": {"labels": classes, "matrix": wconf.tolist()},
        "mds_stress": float(space.stress),
        "generation_rmse": gen,
        "cv": cv,
        "perturb": None if perturb is None else perturb.to_dict(),
        "n_sequences": len(ds),
        "n_windows": n_win,
        "n_folds": len(folds),
        "per_fold": per_fold,
        "n_states": S,
        "n_iter": int(n_iter),
        "seed": int(seed),
        "errors": errors,
        "eigenvalues": [float(v) for v in np.asarray(space.eigenvalues)],
        "quirks": [q.to_dict() for q in ds.quirks],
        "timing_s": {"cross_validation": t_cv, "space_and_generation": t_space,
                     "total": time.perf_counter() - t_start, "hmm_fits": n_fits},
    }
    return result


def _space_and_generation(ds: SequenceDataset, S: int, n_iter: int, n_dims: int,
                          seed: int) -> tuple[Any, dict[str, Any]]:
    """Space on all data (for the stress) and generation RMSE of each of its symbols [rad]."""

    rng = np.random.default_rng(seed)
    by = ds.by_label()
    n_dims = min(n_dims, max(len(by) - 1, 1))
    space = ProtoSymbolSpace.fit(by, dt=ds.dt, n_states=S, n_dims=n_dims, n_iter=n_iter,
                                 rng=rng)
    per: dict[str, float] = {}
    spread: dict[str, float] = {}
    for k, name in enumerate(space.names):
        demos = by[name]
        L = int(round(float(np.mean([d.shape[0] for d in demos]))))
        ref = time_normalised_mean(demos, L)
        out = np.asarray(triple_average(space.models[k], rng, n_frames=L))
        if out.shape[0] != L:
            out = resample(out, L)
        per[name] = float(np.sqrt(np.mean((out - ref) ** 2)))
        spread[name] = float(np.mean([np.sqrt(np.mean((resample(d, L) - ref) ** 2))
                                      for d in demos]))
    return space, {"per_symbol": per, "mean": float(np.mean(list(per.values()))),
                   "demo_spread_per_symbol": spread,
                   "demo_spread_mean": float(np.mean(list(spread.values())))}

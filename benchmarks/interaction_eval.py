"""``mimetic eval interaction``: the meta level on real two-person data, against baselines.

Usage::

    mimetic eval interaction --data ../shared/data/sbu_kinect_interaction --cv sets [--json OUT]
    mimetic eval interaction --train A.txt [B.txt ...] --test C.txt [...] [--label-map MAP.yaml]

``--data DIR`` reads the folder's ``Train.txt`` and ``Test.txt`` (every pair once) and leaves
one two-person set out at a time (``--cv sets``, the default with ``--data``). ``--train`` /
``--test`` take pair lists (``actor_file reactor_file`` per line; lists may come from
different datasets, ``--label-map`` renames classes onto one vocabulary); a test class
unknown to training is reported apart. Loading and retargeting: :mod:`mimetic_robot.
interaction_data` (retargeting cached in ``$MIMETIC_CACHE`` unless ``--no-cache``); the figures:
:mod:`mimetic.evaluation.interaction`.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mimetic_robot.interaction_data import find_pair_lists, load_label_map, load_recordings
from mimetic_scenarios.sweep import ray_map

from mimetic.errors import ConfigError
from mimetic.evaluation.interaction import (
    FoldMap,
    evaluate_interaction,
    folds_by_group,
    serial_folds,
)
from mimetic.evaluation.interaction_report import format_interaction_report
from mimetic.evaluation.interaction_route import RouteSettings
from mimetic.outputs import write_json
from mimetic.progress import progress

__all__ = ["main", "run", "ray_folds"]


def ray_folds(workers: int | None, address: str | None) -> FoldMap:
    """A :data:`~mimetic.evaluation.interaction.FoldMap` that runs each fold as a Ray task
    (:func:`~mimetic_scenarios.sweep.ray_map`: a local Ray of ``workers`` CPUs, or the
    cluster at ``address``)."""

    def run(fn: Callable[..., dict[str, Any]], args: Sequence[tuple[Any, ...]],
            on_fold: Callable[[int, int, str], None] | None) -> list[dict[str, Any]]:
        done = None if on_fold is None else (lambda k, n, i: on_fold(k, n, args[i][1][0]))
        return ray_map(fn, args, workers=workers, address=address, on_done=done)

    return run


def _check_args(args: argparse.Namespace) -> str:
    data, train, test = (getattr(args, k, None) for k in ("data", "train", "test"))
    cv = getattr(args, "cv", None)
    if data is not None and (train or test):
        raise ConfigError("give either --data DIR (with --cv sets) or --train/--test lists, "
                          "not both", field="--data")
    if data is not None:
        return cv or "sets"
    if cv is not None:
        raise ConfigError("--cv sets needs --data DIR", field="--cv")
    if not train or not test:
        raise ConfigError("expected --data DIR --cv sets, or --train LIST [LIST ...] --test "
                          "LIST [LIST ...]", field="--train" if not train else "--test")
    return "train/test"


def run(args: argparse.Namespace) -> dict:
    """Load the data named by ``args``, evaluate and return the result (no printing)."""
    cv = _check_args(args)
    label_map = load_label_map(args.label_map) if getattr(args, "label_map", None) else None
    cache = not getattr(args, "no_cache", False)
    t0 = time.perf_counter()
    if cv == "sets":
        recs = load_recordings(find_pair_lists(args.data), label_map=label_map, cache=cache)
        folds = folds_by_group(recs)
    else:
        train = load_recordings(args.train, label_map=label_map, cache=cache)
        test = load_recordings(args.test, label_map=label_map, cache=cache)
        seen = {(r.source, r.name) for r in train}
        both = [r.name for r in test if (r.source, r.name) in seen]
        if both:
            raise ConfigError(f"{len(both)} test pair(s) are also training pairs (first: "
                              f"{both[0]}); train and test must be disjoint", field="--test")
        folds = [("test", train, test)]
    t_load = time.perf_counter() - t0
    bar = progress(total=len(folds), desc="eval interaction: folds", unit="fold")
    try:
        workers, address = getattr(args, "workers", None), getattr(args, "address", None)
        fold_map = (serial_folds if workers is None and address is None
                    else ray_folds(workers, address))
        result = evaluate_interaction(folds, settings=RouteSettings(), seed=int(args.seed),
                                      cv=cv, on_fold=lambda k, n, name: bar.update(1),
                                      map_folds=fold_map)
    finally:
        bar.close()
    result["timing_s"]["load_and_retarget"] = t_load
    result["data"] = (str(args.data) if cv == "sets"
                      else {"train": list(map(str, args.train)),
                            "test": list(map(str, args.test))})
    result["label_map"] = label_map
    return result


def main(args: argparse.Namespace) -> int:
    """The command body (arguments declared in :mod:`mimetic.cli`)."""
    result = run(args)
    data = result["data"] if isinstance(result["data"], str) else "--train/--test"
    print(format_interaction_report(result, data=data))
    if getattr(args, "json_out", None):
        out = Path(args.json_out)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_json(out, {**result, "status": "ok"})
        print(f"wrote {out}")
    return 0

"""Retarget every clip of the real datasets and tabulate the quality figure per dataset.

Run::

    python -m mimetic_benchmarks.retarget_eval [--out retarget_results.md] [--json OUT]
                                               [--limit N] [--datasets bandai,sbu,sbu_raw,precog]

Datasets (found through :func:`mimetic.paths.dataset_dir`, i.e. ``$MIMETIC_DATA``):

* ``bandai``: every BVH clip of ``bandai_namco_motion_1/data``;
* ``sbu``: every pair of SBU's ``Train.txt`` and ``Test.txt`` (225 pairs), both persons;
* ``sbu_raw``: every raw ``skeleton_pos.txt`` of SBU (both persons);
* ``precog``: every PRECOG CSV sequence.

For each dataset the table gives the number of motions, how many were retargeted, failures
(a motion that raised), empty recordings (no joint measured in any frame: PRECOG holds two
such files, all zeros; :meth:`Retargeter.retarget` refuses them with a clear error), frames,
the median and 95th percentile of the per-frame quality figure (mean over the eight limbs of
``1 - cos`` of the angle between the person's and the robot's limb direction, see
:mod:`mimetic_robot.retarget`), the fraction of frames flagged bridged / outlier /
joint-limit-clamped, and the throughput (frames/s of filtering + IK, loading excluded).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from mimetic_robot.retarget import FLAG_BRIDGED, FLAG_CLAMPED, FLAG_OUTLIER, Retargeter

from mimetic.errors import MimeticError
from mimetic.mocap.pairs import read_pair_list
from mimetic.mocap.registry import load_motion
from mimetic.paths import dataset_dir

__all__ = ["main", "evaluate"]

DATASETS = ("bandai", "sbu", "sbu_raw", "precog")


def _motions(name: str) -> Iterator[tuple[str, object]]:
    """Yield ``(label, SkeletonMotion or Exception)`` for every motion of a dataset."""

    if name == "bandai":
        for f in sorted((dataset_dir("bandai_namco_motion_1") / "data").glob("*.bvh")):
            yield f.name, _try(load_motion, f)
    elif name == "precog":
        for f in sorted((dataset_dir("precog") / "Dataset" / "CSV").glob("*.csv")):
            yield f.name, _try(load_motion, f)
    elif name == "sbu":
        root = dataset_dir("sbu_kinect_interaction")
        for lst in ("Train.txt", "Test.txt"):
            for pa, pb, ln in read_pair_list(root / lst):
                yield f"{lst}:{ln}/actor", _try(load_motion, pa)
                yield f"{lst}:{ln}/reactor", _try(load_motion, pb)
    elif name == "sbu_raw":
        root = dataset_dir("sbu_kinect_interaction") / "sbu"
        for f in sorted(root.rglob("skeleton_pos.txt")):
            for person in (1, 2):
                yield f"{f.parent.relative_to(root)}#p{person}", _try(load_motion, f,
                                                                     person=person)  # fmt: skip
    else:
        raise ValueError(f"unknown dataset {name!r}; choose from {DATASETS}")


def _try(fn, *a, **k):
    try:
        return fn(*a, **k)
    except Exception as exc:  # noqa: BLE001 - a failure is a result here
        return exc


def evaluate(names: Sequence[str] = DATASETS, *, limit: int | None = None,
             verbose: bool = False) -> dict[str, dict[str, object]]:  # fmt: skip
    """Retarget the datasets; returns per-dataset statistics (see the module docstring)."""


    rt = Retargeter()
    table: dict[str, dict[str, object]] = {}
    for name in names:
        try:
            gen = list(_motions(name))
        except MimeticError as exc:
            table[name] = {"skipped": str(exc)}
            continue
        if limit is not None:
            gen = gen[:limit]
        quals, flags, secs, failures, empty, n_ok = [], [], 0.0, [], [], 0
        for label, m in gen:
            if isinstance(m, Exception):
                failures.append(f"{label}: load: {m}")
                continue
            if not np.asarray(m.valid).any():  # the file holds no skeleton at all
                empty.append(label)
                continue
            try:
                t0 = time.perf_counter()
                r = rt.retarget(m)
                secs += time.perf_counter() - t0
            except Exception as exc:  # noqa: BLE001
                failures.append(f"{label}: retarget: {exc}")
                if verbose:
                    traceback.print_exc()
                continue
            if not (np.isfinite(r.q).all() and np.isfinite(r.quality).all()):
                failures.append(f"{label}: non-finite output")
                continue
            n_ok += 1
            quals.append(r.quality)
            flags.append(r.flags)
        q = np.concatenate(quals) if quals else np.zeros(0)
        f = np.concatenate(flags) if flags else np.zeros(0, np.int64)
        table[name] = {
            "motions": len(gen), "ok": n_ok, "failures": failures, "empty": empty,
            "frames": int(q.size),
            "quality_median": float(np.median(q)) if q.size else float("nan"),
            "quality_p95": float(np.percentile(q, 95)) if q.size else float("nan"),
            "quality_mean": float(np.mean(q)) if q.size else float("nan"),
            "bridged_frac": float(np.mean(f & FLAG_BRIDGED > 0)) if f.size else 0.0,
            "outlier_frac": float(np.mean(f & FLAG_OUTLIER > 0)) if f.size else 0.0,
            "clamped_frac": float(np.mean(f & FLAG_CLAMPED > 0)) if f.size else 0.0,
            "fps": q.size / secs if secs > 0 else float("nan"),
        }  # fmt: skip
    return table


def markdown(table: dict[str, dict[str, object]]) -> str:
    """The results as a Markdown table."""
    lines = [
        "| dataset | motions | retargeted | failed | empty | frames | quality median | "
        "quality p95 | bridged | outlier | clamped | frames/s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, r in table.items():
        if "skipped" in r:
            lines.append(f"| {name} | skipped: {r['skipped']} |||||||||||")
            continue
        lines.append(
            f"| {name} | {r['motions']} | {r['ok']} | {len(r['failures'])} | {len(r['empty'])} "
            f"| {r['frames']} | "
            f"{r['quality_median']:.2e} | {r['quality_p95']:.2e} | "
            f"{100 * r['bridged_frac']:.1f}% | {100 * r['outlier_frac']:.1f}% | "
            f"{100 * r['clamped_frac']:.1f}% | {r['fps']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (``python -m mimetic_benchmarks.retarget_eval``)."""
    ap = argparse.ArgumentParser(prog="python -m mimetic_benchmarks.retarget_eval",
                                 description=__doc__.splitlines()[0])  # fmt: skip
    ap.add_argument("--datasets", default=",".join(DATASETS),
                    help=f"comma-separated subset of {','.join(DATASETS)}")  # fmt: skip
    ap.add_argument("--limit", type=int, default=None, help="at most N motions per dataset")
    ap.add_argument("--out", default=None, help="write the Markdown table to this file")
    ap.add_argument("--json", dest="json_out", default=None, help="write the results as JSON")
    ap.add_argument("-v", "--verbose", action="store_true", help="print tracebacks")
    args = ap.parse_args(argv)
    names = [s.strip() for s in args.datasets.split(",") if s.strip()]
    t0 = time.perf_counter()
    table = evaluate(names, limit=args.limit, verbose=args.verbose)
    md = markdown(table)
    print(md, end="")
    for name, r in table.items():
        for fail in r.get("failures", [])[:10]:
            print(f"FAILED {name}: {fail}", file=sys.stderr)
        if r.get("empty"):
            print(
                f"EMPTY {name} (no skeleton in any frame, not retargetable): "
                + ", ".join(r["empty"]),
                file=sys.stderr,
            )
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if args.out:
        Path(args.out).write_text(md)
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(table, indent=2))
    return 1 if any(r.get("failures") for r in table.values()) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

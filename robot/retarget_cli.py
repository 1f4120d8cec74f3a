"""``mimetic retarget INPUT --out OUT.npz [--video OUT.mp4] [--person N] [--rate HZ]``.

INPUT is any motion file :func:`mimetic.mocap.load_motion` reads (BVH, one person's SBU
``.mat``, SBU raw ``skeleton_pos.txt``, PRECOG CSV) or a pair list (lines ``actor_file
reactor_file``, e.g. SBU's ``Train.txt``). A single-person file writes ``OUT.npz``; an SBU raw
text without ``--person`` writes both persons as ``OUT_p1.npz`` and ``OUT_p2.npz``; a pair
list writes both persons of every pair into the folder ``OUT`` (``<pair>_actor.npz``,
``<pair>_reactor.npz``). The run prints the per-frame quality distribution (median and 95th
percentile of the mean ``1 - cos`` limb direction error) and the throughput [frames/s].
``--video`` renders the retargeted robot beside the person's ghost (single-person inputs).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shlex
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from mimetic_robot.ghost import render_video
from mimetic_robot.retarget import Retargeter
from mimetic_robot.retarget_io import save_retargeted
from mimetic_robot.retarget_result import quality_stats

from mimetic.errors import DataFormatError
from mimetic.mocap.pairs import SBU_PAIR_CONFIG, iter_pairs, read_pair_list
from mimetic.mocap.registry import detect_format, load_motion
from mimetic.outputs import check_output_file, check_output_folder, mark_folder

if TYPE_CHECKING:  # pragma: no cover
    from mimetic_robot.retarget import Retargeter, RetargetResult

__all__ = ["main", "is_pair_list", "retarget_file", "retarget_pair_list"]


def is_pair_list(path: str | Path) -> bool:
    """True if ``path`` is a text file whose first entry line holds exactly two file paths."""
    p = Path(path)
    if p.suffix.lower() in (".bvh", ".mat", ".csv", ".npz") or not p.is_file():
        return False
    try:
        with open(p, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                s = line.strip()
                if not s or s.startswith("#"):
                    continue
                try:
                    toks = shlex.split(s)
                except ValueError:
                    return False
                if len(toks) != 2:
                    return False
                try:
                    float(toks[0].rstrip(","))
                    return False
                except ValueError:
                    return all(("/" in t or "." in t) for t in toks)
    except OSError:
        return False
    return False


def _print_stats(tag: str, results: list[RetargetResult], seconds: float) -> None:

    q = np.concatenate([r.quality for r in results]) if results else np.zeros(0)
    f = np.concatenate([r.flags for r in results]) if results else np.zeros(0, int)
    st = quality_stats(q, f)
    fps = st["frames"] / seconds if seconds > 0 else float("nan")
    print(
        f"{tag}: {len(results)} motion(s), {st['frames']} frames, quality (1 - cos) median "
        f"{st['median']:.2e} p95 {st['p95']:.2e} max {st['max']:.2e}; bridged "
        f"{100 * st.get('bridged_frac', 0):.1f}% outlier {100 * st.get('outlier_frac', 0):.1f}% "
        f"clamped {100 * st.get('clamped_frac', 0):.1f}% of frames; {fps:.0f} frames/s"
    )


def retarget_file(
    path: str | Path,
    *,
    person: int | None = None,
    rate: float | None = None,
    retargeter: Retargeter | None = None,
    joint_order: str | None = None,
) -> list[RetargetResult]:
    """Retarget one motion file -> list of :class:`RetargetResult` (two for SBU raw text).

    ``joint_order`` (``"sbu"`` / ``"openni"``, Kinect ``.mat`` / text files only) is the
    file's joint order (:mod:`mimetic.mocap.kinect_joints`).
    """


    rt = retargeter or Retargeter()
    opts: dict[str, object] = {} if person is None else {"person": int(person)}
    if joint_order is not None:
        opts["joint_order"] = joint_order
    try:
        loaded = load_motion(path, **opts)
    except DataFormatError as exc:
        if person is not None and "person" in str(exc) and "unknown option" in str(exc):
            raise DataFormatError("--person applies to SBU raw text files only", path=path,
                                  field="person") from None  # fmt: skip
        if joint_order is not None and "joint_order" in str(exc) and "unknown option" in str(exc):
            raise DataFormatError("--joint-order applies to Kinect .mat / text files only",
                                  path=path, field="joint_order") from None  # fmt: skip
        raise
    motions = loaded if isinstance(loaded, list) else [loaded]
    return [rt.retarget(m, rate=rate) for m in motions]


def retarget_pair_list(
    list_path: str | Path,
    out_dir: str | Path,
    *,
    rate: float | None = None,
    retargeter: Retargeter | None = None,
    joint_order: str | None = None,
) -> list[RetargetResult]:
    """Retarget both persons of every pair of a list; writes ``out_dir/<pair>_<role>.npz``.

    ``joint_order``: the Kinect files' joint order (``"sbu"`` default, ``"openni"``).

    Returns:
        the results, actor then reactor of each pair.
    """


    rt = retargeter or Retargeter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise DataFormatError("for a pair list --out must be a folder", path=out, field="out")
    out.mkdir(parents=True, exist_ok=True)
    results = []
    config = SBU_PAIR_CONFIG if joint_order is None else dataclasses.replace(
        SBU_PAIR_CONFIG, loader_options={"joint_order": joint_order})
    for pair in iter_pairs(list_path, config=config):
        stem = pair.pair_id.replace("|", "__").replace("/", "_").strip("_") or "pair"
        for res in rt.retarget_pair(pair, rate=rate):
            res.meta["pair_list"] = str(list_path)
            target = out / f"{stem}_{res.meta['role']}.npz"
            check_output_file(target, option="--out", inputs=[list_path], owned=True)
            save_retargeted(res, target)
            mark_folder(out, "mimetic retarget", [target.name])
            results.append(res)
    return results


def check_outputs(args: argparse.Namespace, src: Path) -> list[Path]:
    """Check ``--out`` (and ``--video``) before any work (:mod:`mimetic.outputs`: never the
    input, a symlink or a device, an existing file only with ``--force``); returns the files
    checked. A pair list's ``--out`` is a folder (rerunning into it is fine, it gets a marker)."""
    force = bool(getattr(args, "force", False))
    out = Path(args.out)
    if is_pair_list(src):
        inputs = [src, *(f for pa, pb, _ in read_pair_list(src) for f in (pa, pb))]
        check_output_folder(out, inputs=inputs, force=force)
        mark_folder(out, "mimetic retarget", [])
        return []
    paths = [out]
    if args.person is None and detect_format(src) == "sbu_text":  # both persons: _p1, _p2
        paths = [out.with_name(f"{out.stem}_p{k}{out.suffix or '.npz'}") for k in (1, 2)]
    for p in paths:
        check_output_file(p, option="--out", inputs=[src], force=force)
    if args.video:
        check_output_file(args.video, option="--video", inputs=[src, *paths], force=force)
    return paths


def main(args: argparse.Namespace) -> int:
    """Run ``mimetic retarget`` (see the module docstring)."""
    if args.video:  # before MuJoCo is first imported: offscreen rendering without a display
        os.environ.setdefault("MUJOCO_GL", "egl")

    src = Path(args.input)
    if not src.exists():
        raise DataFormatError("input not found", path=src)
    rate = getattr(args, "rate", None)
    if rate is not None and not (np.isfinite(rate) and rate > 0):
        raise DataFormatError(f"--rate must be > 0 Hz, got {rate}", field="rate")
    checked = check_outputs(args, src)  # before any retargeting
    rt = Retargeter()
    t0 = time.perf_counter()
    if is_pair_list(src):
        if args.video:
            raise DataFormatError("--video needs a single-person input file, not a pair list",
                                  path=src, field="video")  # fmt: skip
        results = retarget_pair_list(src, args.out, rate=rate, retargeter=rt,
                                     joint_order=getattr(args, "joint_order", None))
        _print_stats(f"{src} -> {args.out}/", results, time.perf_counter() - t0)
        return 0
    results = retarget_file(src, person=args.person, rate=rate, retargeter=rt,
                            joint_order=getattr(args, "joint_order", None))
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    if len(results) == 1:
        paths = [out]
    else:
        paths = [out.with_name(f"{out.stem}_p{r.meta.get('person') or k + 1}{out.suffix or '.npz'}")
                 for k, r in enumerate(results)]  # fmt: skip
    for res, p in zip(results, paths, strict=True):
        if p not in checked:
            check_output_file(p, option="--out", inputs=[src],
                              force=bool(getattr(args, "force", False)))
        save_retargeted(res, p)
    _print_stats(f"{src} -> {', '.join(str(p) for p in paths)}", results, elapsed)
    if args.video:

        t1 = time.perf_counter()
        n = render_video(results[0], args.video)
        print(f"video {args.video}: {n} frames in {time.perf_counter() - t1:.1f} s",
              file=sys.stderr)  # fmt: skip
    return 0

"""One entry point for every motion file: :func:`load_motion` dispatches on type and content.

Formats (key: loader):

- ``"bvh"``: :func:`mimetic.mocap.bvh.load_bvh` (``*.bvh`` or text starting ``HIERARCHY``).
- ``"bandai"``: :func:`mimetic.mocap.bandai.load_bandai_bvh` (a ``*.bvh`` with a sibling
  ``*.json`` holding ``"content"``, as in Bandai-Namco-Research-Motiondataset): BVH plus label.
- ``"sbu_mat"``: :func:`mimetic.mocap.kinect.load_sbu_mat` (``*.mat``; ``joint_order=`` ``"sbu"``
  or ``"openni"``).
- ``"sbu_text"``: :func:`mimetic.mocap.kinect.load_sbu_text` (lines of 91 comma-separated
  numbers); returns both persons as a list unless ``person=`` is given.
- ``"precog"``: :func:`mimetic.mocap.precog.load_precog` (a header of ``;``-separated joint
  names, then ``x y z;...;label`` rows).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mimetic.errors import DataFormatError
from mimetic.mocap._io import read_text
from mimetic.mocap.bandai import load_bandai_bvh
from mimetic.mocap.bvh import load_bvh
from mimetic.mocap.kinect import load_sbu_mat, load_sbu_text
from mimetic.mocap.precog import load_precog
from mimetic.mocap.skeleton import SkeletonMotion

LOADERS: dict[str, Callable[..., SkeletonMotion]] = {
    "bvh": load_bvh,
    "bandai": load_bandai_bvh,
    "sbu_mat": load_sbu_mat,
    "sbu_text": load_sbu_text,
    "precog": load_precog,
}


def detect_format(path: str | Path, text: str | None = None) -> str:
    """Return the :data:`LOADERS` key for ``path`` (by suffix, then by content)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".bvh":
        return "bandai" if p.with_suffix(".json").is_file() else "bvh"
    if suffix == ".mat":
        return "sbu_mat"
    if text is None:
        text = read_text(p)
    first = next((s.strip() for s in text.splitlines() if s.strip()), "")
    if not first:
        raise DataFormatError("empty file; cannot tell its format", path=p, line=1)
    if first.upper().startswith("HIERARCHY"):
        return "bvh"
    if ";" in first:
        return "precog"
    if first.count(",") >= 90:
        return "sbu_text"
    raise DataFormatError(
        f"unknown motion file format (first line {first[:60]!r}); expected one of "
        f"{', '.join(LOADERS)} (BVH, SBU .mat or skeleton_pos.txt, PRECOG CSV)",
        path=p, line=1,
    )


def load_motion(
    path: str | Path, *, format: str | None = None, **opts: Any
) -> SkeletonMotion | list[SkeletonMotion]:
    """Load any supported motion file.

    Args:
        path: the file.
        format: force a format (a :data:`LOADERS` key) instead of detecting it.
        **opts: passed to the loader (e.g. ``scale=`` for BVH, ``person=`` for SBU text).

    Returns:
        One :class:`SkeletonMotion`, or a list of them for multi-person files (raw SBU text
        without ``person=``).
    """
    p = Path(path)
    if not p.is_file():
        raise DataFormatError("no such file", path=p)
    text = None
    if format is None:
        if p.suffix.lower() not in (".bvh", ".mat"):
            text = read_text(p)
        format = detect_format(p, text)
    if format not in LOADERS:
        raise DataFormatError(f"unknown format {format!r}; expected one of {', '.join(LOADERS)}",
                              path=p, field="format")
    loader = LOADERS[format]
    params = inspect.signature(load_bvh if format == "bandai" else loader).parameters
    unknown = sorted(k for k in opts if k not in params or k in ("path", "text"))
    if unknown:
        allowed = [k for k in params if k not in ("path", "text")]
        raise DataFormatError(f"unknown option(s) {unknown} for format {format!r}; valid: "
                              f"{', '.join(allowed)}", path=p, field="opts")
    if text is not None and "text" in params:
        opts["text"] = text
    if format == "sbu_text" and "person" not in opts:
        return [loader(p, person=k, **opts) for k in (1, 2)]
    return loader(p, **opts)

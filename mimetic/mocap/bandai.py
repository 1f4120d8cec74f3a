"""Bandai-Namco-Research-Motiondataset clips: a BVH file plus its content label.

The dataset (``../shared/data/SOURCES.md``) puts next to each clip ``<name>.bvh`` a
``<name>.json`` holding ``{"content": i, ...}``, the 0-based index of the clip's content in
``../cfg/content_label.txt`` (relative to the clip's folder; one name a line, prefixed
``dataset-1_``). :func:`load_bandai_bvh` reads the clip with
:func:`~mimetic.mocap.bvh.load_bvh` and gives every frame that label.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from mimetic.errors import DataFormatError
from mimetic.mocap._io import read_text
from mimetic.mocap.bvh import load_bvh
from mimetic.mocap.checks import format_labels
from mimetic.mocap.skeleton import SkeletonMotion


def bandai_annotation(path: str | Path) -> tuple[int, dict[int, str]] | None:
    """Content label of a Bandai-Namco clip from its sibling ``.json`` and ``cfg/`` lists.

    Returns ``(label, label_names)`` with ``label`` the 0-based ``"content"`` index of the
    JSON and ``label_names`` read from ``../cfg/content_label.txt`` (the ``dataset-1_`` prefix
    dropped), or None when the clip has no JSON. Label names fall back to numbers when the
    ``cfg`` folder is missing; with it, a ``"content"`` beyond its list is an error.
    """
    p = Path(path)
    js = p.with_suffix(".json")
    if not js.is_file():
        return None
    try:
        ann = json.loads(read_text(js))
        label = ann["content"]
    except (json.JSONDecodeError, KeyError, TypeError):
        raise DataFormatError('expected a JSON object with an integer "content"', path=js,
                              field="content") from None
    if not isinstance(label, int) or isinstance(label, bool) or label < 0:
        raise DataFormatError(f'"content" is {label!r}; expected an integer >= 0', path=js,
                              field="content")
    names: dict[int, str] = {}
    cfg = p.parent.parent / "cfg" / "content_label.txt"
    if cfg.is_file():
        rows = [s.strip() for s in read_text(cfg).splitlines() if s.strip()]
        names = {i: re.sub(r"^dataset-\d+_", "", s) for i, s in enumerate(rows)}
        if label not in names:
            raise DataFormatError(f'"content" is {label}, not one of the {len(names)} labels of '
                                  f"{cfg} (0..{len(names) - 1}: {format_labels(names)})",
                                  path=js, field="content")
    return label, names or {label: str(label)}


def load_bandai_bvh(path: str | Path, **opts: Any) -> SkeletonMotion:
    """:func:`load_bvh` plus the clip's content label (:func:`bandai_annotation`) per frame."""
    ann = bandai_annotation(path)
    if ann is not None:
        opts.setdefault("label", ann[0])
        opts.setdefault("label_names", ann[1])
    return load_bvh(path, **opts)

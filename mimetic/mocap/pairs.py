"""Two-person interaction pairs from list files (``actor_file reactor_file`` per line).

The order on each line is the truth: the first file is the actor (who initiates or attacks),
the second the reactor. Nothing here assumes which file name is which. Paths are relative to
``root`` (default: the list's folder); a line may quote paths holding spaces (shell-style).
Blank lines and lines starting with ``#`` are skipped.

The class label comes from one path component of the actor file (``PairConfig.
label_component``, counted from the end: ``-3`` is the folder two above the file, the class
folder in SBU's ``<set>/<class>/<rep>/skeleton_A.mat``), mapped through ``label_map`` (folder
name -> int) or, without a map, read as a label number (``08``) or a label name
(``punching/3/skeleton_A.mat``, see :func:`~mimetic.mocap.kinect.folder_label`) of
``label_names``. A numbered folder outside ``label_names`` is an error naming the list, the line
and the accepted labels; so is any folder that is not a label when ``require_label`` is set
(the dataset loaders set it), otherwise such a pair is unlabelled.
"""

from __future__ import annotations

import shlex
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mimetic.errors import DataFormatError, MimeticError
from mimetic.mocap._io import read_text
from mimetic.mocap.checks import format_labels
from mimetic.mocap.kinect import SBU_LABELS, folder_label
from mimetic.mocap.registry import load_motion
from mimetic.mocap.skeleton import SkeletonMotion


@dataclass(frozen=True, eq=False)
class InteractionPair:
    """One two-person interaction.

    Attributes:
        actor: the initiating / attacking person's motion.
        reactor: the reacting person's motion.
        label: the interaction class, or None.
        pair_id: identifier unique within a list (the actor's folder relative to the root).
        label_names: label -> name, or None.
    """

    actor: SkeletonMotion
    reactor: SkeletonMotion
    label: int | None
    pair_id: str
    label_names: dict[int, str] | None = None

    @property
    def label_name(self) -> str | None:
        """Name of the label (None if unlabelled)."""
        if self.label is None:
            return None
        if self.label_names and self.label in self.label_names:
            return self.label_names[self.label]
        return str(self.label)


@dataclass(frozen=True)
class PairConfig:
    """How to read labels from the paths of a pair list.

    Attributes:
        label_component: index into the actor path's components (negative: from the end)
            naming the class, or None for unlabelled pairs.
        label_map: folder name -> label; None reads numbered or named class folders
            (numbers and names of ``label_names``).
        label_names: label -> name: the accepted labels.
        require_label: a class folder that is not a label is an error (datasets, which need
            labels); otherwise only a *numbered* folder outside ``label_names`` is, and a
            folder named otherwise leaves the pair unlabelled (``mimetic retarget``).
        loader_options: keyword options passed to :func:`mimetic.mocap.load_motion`.
    """

    label_component: int | None = -3
    label_map: Mapping[str, int] | None = None
    label_names: Mapping[int, str] | None = None
    require_label: bool = False
    loader_options: Mapping[str, Any] = field(default_factory=dict)


#: The configuration for SBU Kinect Interaction's ``Train.txt`` / ``Test.txt``.
SBU_PAIR_CONFIG = PairConfig(label_component=-3, label_names=dict(SBU_LABELS))


def read_pair_list(
    list_path: str | Path, *, root: str | Path | None = None
) -> list[tuple[Path, Path, int]]:
    """Read a list file -> ``[(actor_path, reactor_path, line_number)]``; checks files exist."""
    lp = Path(list_path)
    base = lp.parent if root is None else Path(root)
    out = []
    for ln, line in enumerate(read_text(lp).splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        try:
            toks = shlex.split(s)
        except ValueError as exc:
            raise DataFormatError(f"cannot split line ({exc})", path=lp, line=ln) from None
        if len(toks) != 2:
            raise DataFormatError(f"{len(toks)} paths on the line; expected 'actor_file "
                                  "reactor_file'", path=lp, line=ln)
        pa, pb = (base / t for t in toks)
        for which, pth in (("actor", pa), ("reactor", pb)):
            try:
                exists = pth.is_file()
            except (OSError, ValueError):  # e.g. an embedded NUL byte
                exists = False
            if not exists:
                raise DataFormatError(f"{which} file {pth} not found", path=lp, line=ln,
                                      field=which)
        out.append((pa, pb, ln))
    return out


def _label_for(path: Path, base: Path, config: PairConfig, lp: Path, ln: int) -> int | None:
    if config.label_component is None:
        return None
    parts = path.parts
    try:
        comp = parts[config.label_component]
    except IndexError:
        raise DataFormatError(f"path {path} has no component {config.label_component} for the "
                              "label", path=lp, line=ln, field="label") from None
    if config.label_map is not None:
        if comp not in config.label_map:
            raise DataFormatError(f"label folder {comp!r} not in the label map (valid: "
                                  f"{', '.join(map(str, config.label_map))})", path=lp, line=ln,
                                  field="label")
        return int(config.label_map[comp])
    numbered = comp.isascii() and comp.isdigit() and len(comp) <= 9
    if config.label_names is None:
        if numbered:
            return int(comp)
        if config.require_label:
            raise DataFormatError(f"class folder {comp!r} of {path} is not a number and no "
                                  "label names are declared (PairConfig.label_names / "
                                  "label_map)", path=lp, line=ln, field="label")
        return None
    label = folder_label(comp, config.label_names)
    if label is None and (numbered or config.require_label):
        raise DataFormatError(f"class folder {comp!r} of {path} is not one of the labels "
                              f"({format_labels(config.label_names)}); expected a number or a "
                              "name of these", path=lp, line=ln, field="label")
    return label


def iter_pairs(
    list_path: str | Path,
    *,
    root: str | Path | None = None,
    config: PairConfig = SBU_PAIR_CONFIG,
    loader: Callable[..., Any] | None = None,
) -> Iterator[InteractionPair]:
    """Yield the :class:`InteractionPair` of each line of ``list_path`` (lazily loaded).

    Args:
        list_path: the list file.
        root: folder the paths are relative to (default: the list's folder).
        config: label extraction and loader options.
        loader: ``loader(path, **config.loader_options) -> SkeletonMotion``; default
            :func:`mimetic.mocap.load_motion`.
    """
    if loader is None:
        loader = load_motion
    lp = Path(list_path)
    base = lp.parent if root is None else Path(root)
    for pa, pb, ln in read_pair_list(lp, root=root):
        label = _label_for(pa, base, config, lp, ln)
        try:
            actor = loader(pa, **dict(config.loader_options))
            reactor = loader(pb, **dict(config.loader_options))
        except MimeticError as exc:
            raise DataFormatError(f"pair on this line failed to load: {exc}", path=lp,
                                  line=ln) from exc
        for who, m in (("actor", actor), ("reactor", reactor)):
            if not isinstance(m, SkeletonMotion):
                raise DataFormatError(f"{who} file holds several persons; select one with "
                                      "loader_options={'person': k}", path=lp, line=ln,
                                      field=who)
        names = dict(config.label_names) if config.label_names is not None else None
        if label is not None:
            actor = replace(actor, labels=np.full(actor.n_frames, label),
                            label_names=names or actor.label_names)
            reactor = replace(reactor, labels=np.full(reactor.n_frames, label),
                              label_names=names or reactor.label_names)
        try:
            rel = pa.parent.relative_to(base).as_posix()
        except ValueError:
            rel = pa.parent.as_posix()
        if pb.parent != pa.parent:
            rel = f"{rel}|{pb.parent.as_posix()}"
        yield InteractionPair(actor=actor, reactor=reactor, label=label, pair_id=rel,
                              label_names=names)


def load_pairs(
    list_path: str | Path,
    *,
    root: str | Path | None = None,
    config: PairConfig = SBU_PAIR_CONFIG,
    loader: Callable[..., Any] | None = None,
) -> list[InteractionPair]:
    """All pairs of a list file (see :func:`iter_pairs`)."""
    return list(iter_pairs(list_path, root=root, config=config, loader=loader))

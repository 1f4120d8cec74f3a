"""The robot's retargeted motion-capture datasets: people's motions as robot joint sequences.

Motion capture of people (PRECOG, Bandai-Namco BVH, SBU Kinect Interaction) becomes a
:class:`~mimetic.datasets.dataset.SequenceDataset` of the robot's 20 joint angles: every mocap
source is retargeted with :class:`mimetic_robot.retarget.Retargeter` (placo IK) at the source
rate, through the on-disk cache of :mod:`mimetic_robot.retarget_cache`, and segmented by label.
Importing this module registers four dataset kinds into the loader registry of
:mod:`mimetic.datasets` (nothing else happens on import); its ``load_dataset`` is that room's
function, re-exported here on purpose so that a caller who imports it gets every loader:

``precog``
    A PRECOG folder (``.../precog``, its ``Dataset`` or ``Dataset/CSV`` sub-folder, or one
    ``Seq<K>_<N>.csv``). Each file is retargeted, then split into its per-frame label runs;
    label 0 ("none") is skipped, runs shorter than ``min_frames`` are dropped. Recordings
    without any measured joint (Seq2_10, Seq4_10) are skipped and listed as ``"no_skeleton"``
    quirks.
``bvh-labelled``
    A folder of BVH clips with one label per clip (Bandai-Namco: the sibling ``.json``
    ``"content"`` index named by ``cfg/content_label.txt``; the folder itself or its ``data``
    sub-folder). Every labelled clip is one sequence; unlabelled clips are skipped (quirk
    ``"unlabelled"``). BVH carries no subject: ``"unknown"`` unless the loader finds one.
``sbu-pairs``
    An SBU Kinect Interaction folder (``Train.txt`` and/or ``Test.txt`` beside
    ``Skeletons_Check``; both lists are read, every pair once) or one pair-list file. The label
    is the class (the class folder of the actor file: numbered ``01``..``08`` or named by the
    label, ``punching/3/skeleton_A.mat``); the subject is the SBU set
    (``"sbu_s01s02"``: the two people of the set, the finest grouping the data allow, see
    ``docs/mocap-data-notes.md``). ``roles`` chooses which persons become sequences:
    ``"actor"`` (default: the person who performs the class's action -- a reactor's motion,
    e.g. being pushed, is a different motion and would blur the symbol), ``"split"`` (both,
    labelled ``"<class>:actor"`` / ``"<class>:reactor"``: twice the classes) or ``"both"``
    (both under the class label).
``npz-flat``
    A folder of retargeted ``.npz`` files (``mimetic retarget`` output): label runs as above;
    labels named ``"none"`` and unlabelled frames (-1) are skipped.


``cache=False`` (``mimetic eval symbols --no-cache``) bypasses the cache. Every loader refuses
a frame whose label is not among its source's declared labels (file, frame, accepted labels);
the mocap loaders refuse impossible coordinates (:mod:`mimetic.mocap.checks`).
``joint_order="openni"`` (``--joint-order openni``) reads SBU-layout Kinect files written in
OpenNI joint order.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from mimetic_robot.retarget_cache import (
    RetargetCache,
    cache_dir,
    retarget_config_hash,
    retarget_motions,
)
from mimetic_robot.retarget_cli import is_pair_list
from mimetic_robot.retarget_io import load_retargeted, to_sequence_dataset

from mimetic.datasets.dataset import (
    MIN_FRAMES,
    SequenceDataset,
    _natural_key,
    load_dataset,
    register_loader,
)
from mimetic.datasets.quirks import Quirk
from mimetic.errors import ConfigError, DataFormatError, MimeticError
from mimetic.mocap.checks import check_labels
from mimetic.mocap.kinect_joints import JOINT_ORDERS
from mimetic.mocap.pairs import SBU_PAIR_CONFIG, iter_pairs
from mimetic.mocap.precog import load_precog
from mimetic.mocap.registry import load_motion

if TYPE_CHECKING:  # pragma: no cover
    from mimetic_robot.retarget_result import RetargetResult

__all__ = [
    # defined here
    "DEFAULT_MIN_FRAMES",
    "ROLES",
    "segments_dataset",
    "find_precog_csvs",
    "load_precog_dataset",
    "load_bvh_dataset",
    "load_sbu_dataset",
    "load_npz_dataset",
    # imported from mimetic.datasets (every loader registered) and mimetic_robot.retarget_cache
    "load_dataset",
    "RetargetCache",
    "cache_dir",
    "retarget_config_hash",
]

#: Shortest labelled segment kept [frames] (one 6-frame recognition window).
DEFAULT_MIN_FRAMES = 6
#: Which persons of an SBU pair become sequences (see the module docstring).
ROLES = ("actor", "split", "both")


# -- segmentation -------------------------------------------------------------------------------
def segments_dataset(
    results: Sequence[RetargetResult],
    *,
    skip_labels: Iterable[int] = (),
    skip_names: Iterable[str] = ("none",),
    min_frames: int = DEFAULT_MIN_FRAMES,
    quirks: Sequence[Quirk] = (),
    source: str | Path | None = None,
) -> SequenceDataset:
    """Labelled segments (per-frame label runs) of retargeted motions as a dataset.

    Runs of label -1, of a label in ``skip_labels`` or whose name is in ``skip_names``
    (case-insensitive), and runs shorter than ``min_frames`` frames are left out; see
    :func:`mimetic_robot.retarget_io.to_sequence_dataset` for names and subjects.

    Raises:
        DataFormatError: no segment left (naming ``source``), ``min_frames`` < 2, or a frame
            whose label is not among its motion's ``label_names`` (naming the motion's file,
            the frame and the accepted labels; it would otherwise become a class of its own).
    """
    if int(min_frames) < MIN_FRAMES:
        raise DataFormatError(f"min_frames must be >= {MIN_FRAMES}, got {min_frames}",
                              path=source, field="min_frames")
    if not results:
        raise DataFormatError("no motion could be retargeted", path=source, field="motions")
    for res in results:
        check_labels(res.labels, res.label_names, path=res.meta.get("source") or source,
                     allow=(-1,))
    names = {s.lower() for s in skip_names}
    skip = {int(s) for s in skip_labels}
    for res in results:
        skip.update(k for k, v in res.label_names.items() if v.lower() in names)
    try:
        ds = to_sequence_dataset(results, skip_labels=sorted(skip), min_frames=int(min_frames))
    except DataFormatError as exc:
        if exc.path is None and source is not None:
            raise DataFormatError(exc.detail, path=source, field=exc.field) from None
        raise
    if quirks:
        ds = dataclasses.replace(ds, quirks=tuple(ds.quirks) + tuple(quirks))
    return ds


def _check_roles(roles: str) -> str:
    if roles not in ROLES:
        raise ConfigError(f"unknown roles {roles!r}: expected one of {', '.join(ROLES)}",
                          field="--roles")
    return roles


# -- PRECOG -------------------------------------------------------------------------------------
def _csv_files(d: Path) -> list[Path]:
    try:
        return [f for f in d.iterdir() if f.is_file() and f.suffix.lower() == ".csv"
                and f.stem.lower().startswith("seq")]
    except OSError:
        return []


def find_precog_csvs(path: Path) -> list[Path]:
    """The PRECOG CSV files of ``path`` (a file, the CSV folder or a folder 1-2 levels above),
    in natural order; empty if none."""
    if path.is_file():
        return [path] if path.suffix.lower() == ".csv" else []
    if not path.is_dir():
        return []
    for d in (path, path / "CSV", path / "Dataset" / "CSV", path / "Dataset"):
        found = _csv_files(d) if d.is_dir() else []
        if found:
            return sorted(found, key=lambda f: _natural_key(f.name))
    return []


def _is_precog(path: Path) -> bool:
    try:
        files = find_precog_csvs(path)
        if not files:
            return False
        with open(files[0], encoding="utf-8", errors="replace") as fh:
            head = fh.readline()
        return ";" in head and "HipCenter" in head
    except OSError:
        return False


def load_precog_dataset(path: str | Path, *, cache: bool = True,
                        min_frames: int = DEFAULT_MIN_FRAMES,
                        cache_root: str | Path | None = None) -> SequenceDataset:
    """PRECOG strikes: retargeted label runs (label 0 skipped), subject ``precog_sNN``.

    Args:
        path: see the module docstring.
        cache: use the on-disk retargeting cache.
        min_frames: shortest segment kept [frames].
        cache_root: cache folder (default :func:`cache_dir`).
    """
    p = Path(path)
    files = find_precog_csvs(p)
    if not files:
        raise DataFormatError("no PRECOG Seq<K>_<N>.csv file found", path=p)
    rc = RetargetCache(cache_root, enabled=cache)
    results, quirks = retarget_motions(((load_precog(f), str(f), "") for f in files), cache=rc)
    return segments_dataset(results, skip_labels=(0,), min_frames=min_frames, quirks=quirks,
                            source=p)


# -- BVH ----------------------------------------------------------------------------------------
def _bvh_files(path: Path) -> list[Path]:
    if not path.is_dir():
        return []
    for d in (path, path / "data"):
        try:
            found = [f for f in d.iterdir() if f.is_file() and f.suffix.lower() == ".bvh"]
        except OSError:
            found = []
        if found:
            return sorted(found, key=lambda f: _natural_key(f.name))
    return []


def _is_bvh_labelled(path: Path) -> bool:
    try:
        return any(f.with_suffix(".json").is_file() for f in _bvh_files(path))
    except OSError:
        return False


def load_bvh_dataset(path: str | Path, *, cache: bool = True,
                     min_frames: int = DEFAULT_MIN_FRAMES,
                     cache_root: str | Path | None = None) -> SequenceDataset:
    """Labelled BVH clips (Bandai-Namco ``.json`` content label), one sequence per clip."""
    p = Path(path)
    files = _bvh_files(p)
    quirks: list[Quirk] = []
    motions = []
    for f in files:
        m = load_motion(f)
        assert not isinstance(m, list)
        if m.labels is None:
            quirks.append(Quirk("unlabelled", "BVH clip without a label (.json); skipped",
                                str(f)))
            continue
        motions.append((m, str(f), ""))
    if not motions:
        raise DataFormatError("no labelled BVH clip (a .bvh with a sibling .json holding "
                              '"content")', path=p)
    rc = RetargetCache(cache_root, enabled=cache)
    results, q2 = retarget_motions(motions, cache=rc)
    return segments_dataset(results, skip_names=(), min_frames=min_frames,
                            quirks=quirks + q2, source=p)


# -- SBU pair lists -----------------------------------------------------------------------------
def _pair_lists(path: Path) -> list[Path]:
    if path.is_file():

        return [path] if is_pair_list(path) else []
    if path.is_dir():
        return [path / n for n in ("Train.txt", "Test.txt") if (path / n).is_file()]
    return []


def _is_sbu(path: Path) -> bool:
    try:
        if path.is_dir():
            return bool(_pair_lists(path))
        if path.suffix.lower() != ".txt":
            return False
        return bool(_pair_lists(path))
    except (OSError, MimeticError):
        return False


def load_sbu_dataset(path: str | Path, *, cache: bool = True, roles: str = "actor",
                     min_frames: int = DEFAULT_MIN_FRAMES,
                     cache_root: str | Path | None = None,
                     joint_order: str = "sbu") -> SequenceDataset:
    """SBU Kinect Interaction pairs (see ``roles`` in the module docstring).

    Args:
        path: the SBU folder (``Train.txt`` / ``Test.txt``) or one pair-list file.
        cache: use the on-disk retargeting cache.
        roles: ``"actor"``, ``"split"`` or ``"both"``.
        min_frames: shortest sequence kept [frames].
        cache_root: cache folder (default :func:`cache_dir`).
        joint_order: the Kinect files' joint order, ``"sbu"`` or ``"openni"``
            (:mod:`mimetic.mocap.kinect_joints`; ``mimetic eval symbols --joint-order``).
    """
    _check_roles(roles)
    if joint_order not in JOINT_ORDERS:
        raise ConfigError(f"unknown joint order {joint_order!r}: expected one of "
                          f"{', '.join(JOINT_ORDERS)}", field="--joint-order")
    config = dataclasses.replace(SBU_PAIR_CONFIG, require_label=True,
                                 loader_options={"joint_order": joint_order})
    p = Path(path)
    lists = _pair_lists(p)
    if not lists:
        raise DataFormatError("no pair list (Train.txt / Test.txt, lines 'actor_file "
                              "reactor_file')", path=p)
    motions = []
    seen: set[tuple[str, str]] = set()
    for lp in lists:
        for pair in iter_pairs(lp, config=config):
            key = (pair.actor.source, pair.reactor.source)
            if key in seen:
                continue
            seen.add(key)
            who = ("actor",) if roles == "actor" else ("actor", "reactor")
            for role in who:
                m = getattr(pair, role)
                if roles == "split" and m.labels is not None:
                    names = {k: f"{v}:{role}" for k, v in (m.label_names or {}).items()}
                    for lab in np.unique(m.labels):
                        names.setdefault(int(lab), f"{int(lab)}:{role}")
                    m = dataclasses.replace(m, label_names=names)
                # the joint order changes the positions: part of the cache key (the default
                # keeps the keys of earlier runs)
                variant = f"sbu:{role}" + ("" if joint_order == "sbu" else f":{joint_order}")
                motions.append((m, m.source, variant))
    rc = RetargetCache(cache_root, enabled=cache)
    results, quirks = retarget_motions(motions, cache=rc)
    return segments_dataset(results, skip_names=(), min_frames=min_frames, quirks=quirks,
                            source=p)


# -- retargeted .npz ----------------------------------------------------------------------------
def _npz_files(path: Path) -> list[Path]:
    if not path.is_dir():
        return []
    try:
        found = [f for f in path.iterdir() if f.is_file() and f.suffix.lower() == ".npz"]
    except OSError:
        return []
    return sorted(found, key=lambda f: _natural_key(f.name))


def _is_npz_flat(path: Path) -> bool:
    return bool(_npz_files(path))


def load_npz_dataset(path: str | Path, *, min_frames: int = DEFAULT_MIN_FRAMES
                     ) -> SequenceDataset:
    """A folder of retargeted ``.npz`` files: label runs (``"none"`` and -1 skipped)."""
    p = Path(path)
    files = _npz_files(p)
    if not files:
        raise DataFormatError("no .npz file", path=p)
    results = [load_retargeted(f) for f in files]
    for f, res in zip(files, results, strict=True):
        check_labels(res.labels, res.label_names, path=f, allow=(-1,))
    return segments_dataset(results, min_frames=min_frames, source=p)


register_loader("precog", _is_precog, load_precog_dataset)
register_loader("sbu-pairs", _is_sbu, load_sbu_dataset)
register_loader("bvh-labelled", _is_bvh_labelled, load_bvh_dataset)
register_loader("npz-flat", _is_npz_flat, load_npz_dataset)

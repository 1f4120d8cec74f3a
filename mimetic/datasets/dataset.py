"""Labelled motion sequences for the symbol level, and the built-in folder loaders.

:class:`SequenceDataset` is what every symbol-level tool consumes: a list of (T_i, D) float
arrays (joint angles [rad] in the robot's joint order, or any feature vectors), one label, one
subject and one unique name per sequence, a common frame period ``dt`` [s] and optional
dimension names. It is validated once, at construction (the boundary); the arrays are made
read-only so a dataset cannot be altered behind its validation.

:func:`~mimetic.datasets.registry.load_dataset` (importable from here too) dispatches a path to
the first registered loader whose predicate accepts it (:mod:`mimetic.datasets.registry`). This
module registers the built-in ones:

* ``class-folders``: a folder with one sub-folder per class, each holding ``.beh`` files
  (mimesis-model format) and/or retargeted ``.npz`` files (written by ``mimetic retarget``);
  the label is the sub-folder name.
* ``beh-flat``: a folder of ``.beh`` files; the label is each file's ``#label``.

Other formats plug in with one call to :func:`~mimetic.datasets.registry.register_loader`. The
motion-capture kinds (PRECOG, labelled BVH, SBU pair lists, folders of retargeted ``.npz``;
retargeted to the robot and segmented by label, with an on-disk cache) are registered by
:mod:`mimetic_robot.datasets` when it is imported (it needs the robot, which builds on this
package, never the reverse); ``mimetic_robot.datasets.load_dataset`` is this function with every
loader registered.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mimetic.datasets.beh import read_beh
from mimetic.datasets.quirks import Quirk
from mimetic.datasets.registry import (
    load_dataset,
    loader_for,
    register_loader,
    registered_loaders,
    unregister_loader,
)
from mimetic.errors import DataFormatError, DataNotFoundError

__all__ = [
    "SequenceDataset",
    "load_dataset",
    "register_loader",
    "registered_loaders",
    "loader_for",
    "unregister_loader",
    "read_retargeted_npz",
    "find_duplicates",
]

#: Default minimum sequence length [frames] (an HMM needs at least two frames).
MIN_FRAMES = 2


def _natural_key(text: str) -> list[object]:
    """Sort key that orders ``a2`` before ``a10``."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


@dataclass(frozen=True)
class SequenceDataset:
    """Labelled sequences with a common frame period.

    Attributes:
        sequences: one float array of shape (T_i, D) per sequence (read-only copies).
        labels: class label of each sequence.
        subjects: who performed each sequence (``"unknown"`` when the source does not say).
        names: unique name of each sequence (e.g. ``"punch/punch9"``), used in messages.
        dt: frame period [s], common to all sequences.
        dim_names: name of each of the D dimensions (e.g. joint names), or None.
        quirks: data oddities found while loading (see :mod:`mimetic.datasets.beh`).
        min_frames: shortest accepted sequence [frames].

    Raises:
        DataFormatError: empty dataset, mismatched list lengths, a sequence that is not 2-D,
            shorter than ``min_frames``, with a different D from the first, or holding NaN or
            inf, a non-positive ``dt``, empty or duplicate names, empty labels, or
            ``dim_names`` of the wrong length. The message names the sequence and field.
    """

    sequences: list[np.ndarray]
    labels: list[str]
    subjects: list[str]
    names: list[str]
    dt: float
    dim_names: tuple[str, ...] | None = None
    quirks: tuple[Quirk, ...] = field(default=())
    min_frames: int = MIN_FRAMES

    def __post_init__(self) -> None:
        n = len(self.sequences)
        if n == 0:
            raise DataFormatError("empty dataset: expected at least one sequence",
                                  field="sequences")
        for name in ("labels", "subjects", "names"):
            if len(getattr(self, name)) != n:
                raise DataFormatError(
                    f"{len(getattr(self, name))} {name} for {n} sequences: expected one each",
                    field=name)
        names = [str(s) for s in self.names]
        seen: dict[str, int] = {}
        for i, nm in enumerate(names):
            if not nm:
                raise DataFormatError(f"sequence {i} has an empty name", field="names")
            if nm in seen:
                raise DataFormatError(f"duplicate sequence name {nm!r} (sequences {seen[nm]} "
                                      f"and {i}): names must be unique", field="names")
            seen[nm] = i
        labels = [str(s) for s in self.labels]
        for nm, lab in zip(names, labels, strict=True):
            if not lab:
                raise DataFormatError(f"sequence {nm!r} has an empty label", field="labels")
        dt = float(self.dt)
        if not np.isfinite(dt) or dt <= 0:
            raise DataFormatError(f"expected a positive frame period dt [s], got {self.dt!r}",
                                  field="dt")
        seqs: list[np.ndarray] = []
        dim = None
        for nm, seq in zip(names, self.sequences, strict=True):
            try:
                arr = np.array(seq, dtype=np.float64, copy=True)
            except (TypeError, ValueError) as exc:
                raise DataFormatError(f"sequence {nm!r} is not a numeric array ({exc})",
                                      field="sequences") from None
            if arr.ndim != 2:
                raise DataFormatError(f"sequence {nm!r} has shape {arr.shape}: expected "
                                      f"(T, D)", field="sequences")
            if arr.shape[0] < self.min_frames:
                raise DataFormatError(f"sequence {nm!r} has {arr.shape[0]} frames: expected "
                                      f"at least {self.min_frames}", field="sequences")
            if dim is None:
                dim = arr.shape[1]
                if dim == 0:
                    raise DataFormatError(f"sequence {nm!r} has 0 dimensions",
                                          field="sequences")
            elif arr.shape[1] != dim:
                raise DataFormatError(
                    f"sequence {nm!r} has {arr.shape[1]} dimensions, the first sequence "
                    f"({names[0]!r}) has {dim}: all sequences must share D", field="sequences")
            bad = ~np.isfinite(arr)
            if bad.any():
                t, d = np.argwhere(bad)[0]
                raise DataFormatError(
                    f"sequence {nm!r} holds {int(bad.sum())} non-finite value(s) (first at "
                    f"frame {t}, dimension {d}: {arr[t, d]})", field="sequences")
            arr.flags.writeable = False
            seqs.append(arr)
        dim_names = None if self.dim_names is None else tuple(str(d) for d in self.dim_names)
        if dim_names is not None and len(dim_names) != dim:
            raise DataFormatError(f"{len(dim_names)} dim_names for {dim} dimensions",
                                  field="dim_names")
        object.__setattr__(self, "sequences", seqs)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "subjects", [str(s) for s in self.subjects])
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "dim_names", dim_names)
        object.__setattr__(self, "quirks", tuple(self.quirks))

    # -- views -------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.sequences)

    @property
    def dim(self) -> int:
        """Number of dimensions D of every frame."""
        return int(self.sequences[0].shape[1])

    @property
    def classes(self) -> tuple[str, ...]:
        """The distinct labels, sorted (natural order)."""
        return tuple(sorted(set(self.labels), key=_natural_key))

    def by_label(self) -> dict[str, list[np.ndarray]]:
        """Return ``{label: [sequences]}`` in :attr:`classes` order (dataset order within)."""
        out: dict[str, list[np.ndarray]] = {c: [] for c in self.classes}
        for seq, lab in zip(self.sequences, self.labels, strict=True):
            out[lab].append(seq)
        return out

    def subset(self, indices: Iterable[int]) -> SequenceDataset:
        """Return the dataset of the sequences at ``indices`` (quirks of those names kept)."""
        idx = [int(i) for i in indices]
        for i in idx:
            if not -len(self) <= i < len(self):
                raise IndexError(f"sequence index {i} out of range for {len(self)} sequences")
        keep = {self.names[i] for i in idx}
        return SequenceDataset(
            sequences=[self.sequences[i] for i in idx],
            labels=[self.labels[i] for i in idx],
            subjects=[self.subjects[i] for i in idx],
            names=[self.names[i] for i in idx],
            dt=self.dt,
            dim_names=self.dim_names,
            quirks=tuple(q for q in self.quirks if q.path in keep or not q.path),
            min_frames=self.min_frames,
        )

    def duplicates(self) -> list[list[str]]:
        """Groups (by name) of sequences that are exactly identical (same shape and values)."""
        return find_duplicates(self.names, self.sequences)

    # -- loading -----------------------------------------------------------------------------
    @classmethod
    def from_directory(cls, path: str | Path) -> SequenceDataset:
        """Load a folder with one sub-folder per class of ``.beh`` and/or ``.npz`` files.

        The label is the sub-folder name; the name is ``"<class>/<file stem>"``. Subjects come
        from the ``.npz`` metadata (``meta_json["subject"]``); ``.beh`` files carry none
        (``"unknown"``). Every file must have the same frame period (to 1e-9 s). Byte-identical
        sequences are kept (they are real files of the dataset) but reported as
        ``"duplicate"`` quirks, since they leak between training and test folds.

        Raises:
            DataNotFoundError: the folder does not exist.
            DataFormatError: no class sub-folder with motion files, a malformed file, or
                frame periods that differ.
        """
        root = Path(path)
        if not root.is_dir():
            raise DataNotFoundError(f"{root}: dataset folder not found")
        files: list[tuple[str, Path]] = []
        for sub in sorted((p for p in root.iterdir() if p.is_dir()),
                          key=lambda p: _natural_key(p.name)):
            found = [f for f in sub.iterdir() if f.is_file() and f.suffix in (".beh", ".npz")]
            files.extend((sub.name, f) for f in sorted(found, key=lambda f: _natural_key(f.name)))
        if not files:
            raise DataFormatError("expected one sub-folder per class holding .beh or .npz "
                                  "files; found none", path=root)
        return _build(root, [(label, f) for label, f in files])


def _read_file(path: Path) -> tuple[np.ndarray, float, str | None, str, tuple[str, ...] | None,
                                    tuple[Quirk, ...]]:
    """Read one motion file -> (q, dt, label, subject, dim_names, quirks)."""
    if path.suffix == ".beh":

        m = read_beh(path)
        return m.q, m.dt, m.label, "unknown", None, m.quirks
    if path.suffix == ".npz":
        r = read_retargeted_npz(path)
        return r["q"], r["dt"], None, r["subject"], r["joint_names"], ()
    raise DataFormatError(f"unsupported motion file suffix {path.suffix!r} (expected .beh or "
                          ".npz)", path=path)


def _build(root: Path, items: Sequence[tuple[str | None, Path]]) -> SequenceDataset:
    """Read ``items`` = [(label or None for the file's own, path)] into a dataset."""
    seqs, labels, subjects, names = [], [], [], []
    quirks: list[Quirk] = []
    dt0: float | None = None
    dim_names: tuple[str, ...] | None = None
    first: Path | None = None
    for label, f in items:
        q, dt, own_label, subject, dn, qk = _read_file(f)
        if dt0 is None:
            dt0, first, dim_names = dt, f, dn
        elif abs(dt - dt0) > 1e-9:
            raise DataFormatError(f"frame period {dt} s differs from {dt0} s of {first}: "
                                  "all files of a dataset must share dt", path=f, field="dt")
        lab = label if label is not None else own_label
        if not lab:
            raise DataFormatError("no label: the file has no '#label' header", path=f,
                                  field="label")
        name = f"{f.parent.name}/{f.stem}" if label is not None else f.stem
        seqs.append(q)
        labels.append(lab)
        subjects.append(subject)
        names.append(name)
        quirks.extend(Quirk(k.kind, k.message, name, k.line) for k in qk)
    for group in find_duplicates(names, seqs):
        for other in group[1:]:
            quirks.append(Quirk("duplicate", f"identical to {group[0]} (kept; it leaks "
                                "between cross-validation folds)", other))
    assert dt0 is not None
    return SequenceDataset(sequences=seqs, labels=labels, subjects=subjects, names=names,
                           dt=dt0, dim_names=dim_names, quirks=tuple(quirks))


def find_duplicates(names: Sequence[str], sequences: Sequence[np.ndarray]) -> list[list[str]]:
    """Return groups of names whose arrays are exactly equal (shape, dtype-cast values)."""
    buckets: dict[tuple[tuple[int, ...], bytes], list[str]] = {}
    for nm, seq in zip(names, sequences, strict=True):
        arr = np.ascontiguousarray(seq, dtype=np.float64)
        buckets.setdefault((arr.shape, arr.tobytes()), []).append(nm)
    return [g for g in buckets.values() if len(g) > 1]


def read_retargeted_npz(path: str | Path) -> dict[str, object]:
    """Read a retargeted motion ``.npz`` (written by ``mimetic retarget``).

    Returns a dict with ``q`` (T, J) [rad], ``dt`` [s], ``joint_names`` (tuple or None),
    ``labels`` (T,) int or None, ``label_names`` dict[int, str], ``subject`` str and ``meta``.

    Raises:
        DataFormatError: not an npz archive, missing ``q`` or ``dt``, bad shapes or metadata.
    """
    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise DataFormatError(f"not a readable .npz archive ({exc})", path=p) from None
    with z:
        keys = set(z.files)
        for key in ("q", "dt"):
            if key not in keys:
                raise DataFormatError(f"missing array {key!r} (has {sorted(keys)})", path=p,
                                      field=key)
        q = np.asarray(z["q"], dtype=np.float64)
        if q.ndim != 2:
            raise DataFormatError(f"q has shape {q.shape}: expected (T, J)", path=p, field="q")
        try:
            dt = float(np.asarray(z["dt"]).reshape(()))
        except (TypeError, ValueError):
            raise DataFormatError("dt must be a scalar [s]", path=p, field="dt") from None
        joint_names = tuple(str(s) for s in z["joint_names"]) if "joint_names" in keys else None
        labels = np.asarray(z["labels"]).astype(int) if "labels" in keys else None
        meta: Mapping[str, object] = {}
        label_names: dict[int, str] = {}
        for key in ("meta_json", "label_names_json"):
            if key in keys:
                try:
                    val = json.loads(str(np.asarray(z[key]).reshape(())))
                except (json.JSONDecodeError, ValueError) as exc:
                    raise DataFormatError(f"invalid JSON ({exc})", path=p, field=key) from None
                if key == "meta_json":
                    if not isinstance(val, dict):
                        raise DataFormatError("expected a JSON object", path=p, field=key)
                    meta = val
                elif isinstance(val, dict):
                    label_names = {int(k): str(v) for k, v in val.items()}
    subject = meta.get("subject") if isinstance(meta, dict) else None
    return {"q": q, "dt": dt, "joint_names": joint_names, "labels": labels,
            "label_names": label_names, "subject": str(subject) if subject else "unknown",
            "meta": dict(meta)}


# -- built-in loaders -------------------------------------------------------------------------
def _is_class_folders(p: Path) -> bool:
    if not p.is_dir():
        return False
    return any(sub.is_dir() and any(f.suffix in (".beh", ".npz") for f in sub.iterdir())
               for sub in p.iterdir())


def _is_beh_flat(p: Path) -> bool:
    return p.is_dir() and any(f.suffix == ".beh" for f in p.iterdir())


def _load_beh_flat(p: Path) -> SequenceDataset:
    files = sorted((f for f in p.iterdir() if f.suffix == ".beh"),
                   key=lambda f: _natural_key(f.name))
    return _build(p, [(None, f) for f in files])


register_loader("class-folders", _is_class_folders, SequenceDataset.from_directory)
register_loader("beh-flat", _is_beh_flat, _load_beh_flat)

"""The retargeted-motion file (``.npz``) and its conversion to a :class:`SequenceDataset`.

File format (``format_version`` 1), arrays in one ``.npz`` (no pickle):

=================== ============ ===========================================================
``q``               (T, 20) f8   joint angles [rad], order ``joint_names``
``dt``              () f8        frame period [s]
``joint_names``     (20,) str    :data:`mimetic_robot.model.JOINT_NAMES`
``labels``          (T,) i8      per-frame label, -1 = unlabelled
``label_names_json`` () str      JSON object ``{"<label>": "<name>"}``
``quality``         (T,) f8      mean ``1 - cos`` limb direction error (:mod:`.retarget_result`)
``flags``           (T,) i8      bit flags: 1 bridged, 2 outlier, 4 joint-limit clamped
``limb_error``      (T, 8) f8    per-limb ``1 - cos`` error (:data:`.person_geometry.LIMBS` order)
``root_quat``       (T, 4) f8    trunk orientation in the source world (w, x, y, z)
``root_pos``        (T, 3) f8    trunk position [m], source world scaled to the robot
``meta_json``       () str       JSON object: ``format_version``, ``source``, ``subject``,
                                 ``person`` (+ run information)
=================== ============ ===========================================================

``limb_error``, ``root_quat`` and ``root_pos`` are optional for readers (older or foreign
writers may omit them); the others are required. Files are written atomically: a temporary
file in the same folder, then :func:`os.replace`, so an error never leaves a partial file
under the final name.
"""

from __future__ import annotations

import json
import os
import uuid
import zipfile
import zlib
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.person_geometry import LIMBS
from mimetic_robot.retarget_result import RetargetResult

from mimetic.datasets.dataset import SequenceDataset
from mimetic.errors import DataFormatError, ModelFileError

__all__ = ["FORMAT_VERSION", "save_retargeted", "load_retargeted", "to_sequence_dataset"]

#: Version of the file layout written by :func:`save_retargeted`.
FORMAT_VERSION: int = 1

_REQUIRED = ("q", "dt", "joint_names", "labels", "label_names_json", "quality", "flags",
             "meta_json")  # fmt: skip


def save_retargeted(result: RetargetResult, path: str | Path) -> Path:
    """Write ``result`` to ``path`` (``.npz``) atomically; returns the path written.

    Raises:
        DataFormatError: inconsistent array shapes in ``result`` (nothing is written).
    """
    p = Path(path)
    T = result.q.shape[0]
    for name, arr, shape in (
        ("q", result.q, (T, len(result.joint_names))),
        ("quality", result.quality, (T,)),
        ("flags", result.flags, (T,)),
        ("labels", result.labels, (T,)),
        ("limb_error", result.limb_error, (T, len(LIMBS))),
        ("root_quat", result.root_quat, (T, 4)),
        ("root_pos", result.root_pos, (T, 3)),
    ):
        if np.shape(arr) != shape:
            raise DataFormatError(f"expected shape {shape}, got {np.shape(arr)}", path=p,
                                  field=name)  # fmt: skip
    meta = {"format_version": FORMAT_VERSION, **result.meta}
    meta["format_version"] = FORMAT_VERSION
    arrays = {
        "q": np.asarray(result.q, dtype=np.float64),
        "dt": np.float64(result.dt),
        "joint_names": np.array(result.joint_names, dtype=str),
        "labels": np.asarray(result.labels, dtype=np.int64),
        "label_names_json": np.array(
            json.dumps({str(k): v for k, v in result.label_names.items()})
        ),
        "quality": np.asarray(result.quality, dtype=np.float64),
        "flags": np.asarray(result.flags, dtype=np.int64),
        "limb_error": np.asarray(result.limb_error, dtype=np.float64),
        "root_quat": np.asarray(result.root_quat, dtype=np.float64),
        "root_pos": np.asarray(result.root_pos, dtype=np.float64),
        "meta_json": np.array(json.dumps(meta, default=str)),
    }
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "xb") as fh:  # honours the umask, unlike mkstemp
            np.savez(fh, **arrays)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def _scalar_json(z: np.lib.npyio.NpzFile, key: str, p: Path) -> dict:
    try:
        val = json.loads(str(np.asarray(z[key]).reshape(())))
    except (json.JSONDecodeError, ValueError, TypeError) as exc:
        raise ModelFileError(f"invalid JSON scalar ({exc})", path=p, field=key) from None
    if not isinstance(val, dict):
        raise ModelFileError("expected a JSON object", path=p, field=key)
    return val


def load_retargeted(path: str | Path) -> RetargetResult:
    """Read and validate a retargeted motion file.

    Returns:
        :class:`~mimetic_robot.retarget.RetargetResult` (``positions`` is None).

    Raises:
        ModelFileError: unreadable or not an ``.npz``, unsupported ``format_version``, a
            missing array, wrong shape / dtype, non-finite angles or a bad JSON field; the
            message names the file and the field.
    """
    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
    except FileNotFoundError:
        raise ModelFileError("no such file", path=p) from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ModelFileError(f"not a readable .npz archive ({exc})", path=p) from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise ModelFileError("expected an .npz archive of arrays, got a single array", path=p)
    with z:
        try:
            keys = set(z.files)
            missing = [k for k in _REQUIRED if k not in keys]
            if missing:
                raise ModelFileError(f"missing array(s) {missing} (has {sorted(keys)})",
                                     path=p, field=missing[0])  # fmt: skip
            meta = _scalar_json(z, "meta_json", p)
            version = meta.get("format_version")
            if version != FORMAT_VERSION:
                raise ModelFileError(
                    f"unsupported format_version {version!r}; this reader knows "
                    f"{FORMAT_VERSION}", path=p, field="meta_json",
                )  # fmt: skip
            label_names_raw = _scalar_json(z, "label_names_json", p)
            try:
                label_names = {int(k): str(v) for k, v in label_names_raw.items()}
            except ValueError:
                raise ModelFileError(
                    "label keys must be integers", path=p, field="label_names_json"
                ) from None
            q = np.asarray(z["q"])
            if q.ndim != 2 or q.shape[0] < 1 or not np.issubdtype(q.dtype, np.floating):
                raise ModelFileError(f"expected float (T, 20), got {q.dtype} {q.shape}", path=p,
                                     field="q")  # fmt: skip
            T = q.shape[0]
            if not np.isfinite(q).all():
                raise ModelFileError("joint angles must be finite", path=p, field="q")
            names = tuple(str(s) for s in np.asarray(z["joint_names"]).ravel())
            if len(names) != q.shape[1]:
                raise ModelFileError(f"{len(names)} joint names for {q.shape[1]} columns of q",
                                     path=p, field="joint_names")  # fmt: skip
            try:
                dt = float(np.asarray(z["dt"]).reshape(()))
            except (TypeError, ValueError):
                raise ModelFileError("dt must be a scalar [s]", path=p, field="dt") from None
            if not (np.isfinite(dt) and dt > 0):
                raise ModelFileError(f"dt must be > 0 s, got {dt}", path=p, field="dt")

            def arr(key: str, shape: tuple[int, ...], kind: str, default=None) -> np.ndarray:
                if key not in keys:
                    if default is None:
                        raise ModelFileError("missing array", path=p, field=key)
                    return default
                a = np.asarray(z[key])
                ok_kind = np.issubdtype(a.dtype, np.integer if kind == "i" else np.number)
                if a.shape != shape or not ok_kind:
                    raise ModelFileError(f"expected shape {shape} ({kind}), got {a.dtype} "
                                         f"{a.shape}", path=p, field=key)  # fmt: skip
                return a.astype(np.int64 if kind == "i" else np.float64)

            nan = np.full
            result = RetargetResult(
                q=q.astype(np.float64),
                dt=dt,
                root_quat=arr("root_quat", (T, 4), "f", nan((T, 4), np.nan)),
                root_pos=arr("root_pos", (T, 3), "f", nan((T, 3), np.nan)),
                quality=arr("quality", (T,), "f"),
                limb_error=arr("limb_error", (T, len(LIMBS)), "f", nan((T, len(LIMBS)), np.nan)),
                flags=arr("flags", (T,), "i"),
                labels=arr("labels", (T,), "i"),
                label_names=label_names,
                joint_names=names,
                meta=meta,
            )
        except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            if isinstance(exc, DataFormatError):
                raise
            raise ModelFileError(f"corrupt archive ({exc})", path=p) from None
    return result


def _as_result(item: RetargetResult | str | Path) -> tuple[RetargetResult, str]:
    if isinstance(item, RetargetResult):
        return item, str(item.meta.get("source", ""))
    res = load_retargeted(item)
    return res, str(res.meta.get("source", "") or item)


def to_sequence_dataset(
    items: Iterable[RetargetResult | str | Path],
    *,
    skip_labels: Sequence[int] = (),
    min_frames: int = 2,
    joint_names: Sequence[str] | None = None,
):
    """Labelled segments of retargeted motions as a
    :class:`~mimetic.datasets.dataset.SequenceDataset`.

    Every maximal run of frames with one label ``>= 0`` (not in ``skip_labels``) and at least
    ``min_frames`` frames becomes a sequence of joint angles (T_i, 20) [rad]; its label is the
    label's name (or the number), its subject ``meta["subject"]`` (``"unknown"`` if none) and
    its name ``"<source relative to the common folder>[#p<person>]:<start>-<stop>"``.

    Args:
        items: results or paths of retargeted ``.npz`` files.
        skip_labels: labels to leave out (e.g. ``(0,)`` for PRECOG's "none").
        min_frames: shortest segment kept [frames].
        joint_names: expected joint order (default :data:`mimetic_robot.model.JOINT_NAMES`).

    Raises:
        DataFormatError: no labelled segment, frame periods that differ, or a joint order that
            is not ``joint_names``.
    """

    expect = tuple(joint_names or robot_model.JOINT_NAMES)
    loaded = [_as_result(it) for it in items]
    if not loaded:
        raise DataFormatError("no retargeted motion given", field="items")
    sources = [s for _, s in loaded]
    try:
        common = (
            os.path.commonpath([str(Path(s).parent) for s in sources if s]) if any(sources) else ""
        )
    except ValueError:
        common = ""
    skip = {int(s) for s in skip_labels}
    seqs, labels, subjects, names = [], [], [], []
    dt0: float | None = None
    for res, src in loaded:
        if res.joint_names != expect:
            raise DataFormatError(f"joint order {res.joint_names} is not {expect}", path=src,
                                  field="joint_names")  # fmt: skip
        if dt0 is None:
            dt0 = res.dt
        elif abs(res.dt - dt0) > 1e-9:
            raise DataFormatError(f"frame period {res.dt} s differs from {dt0} s; retarget "
                                  "with one --rate", path=src, field="dt")  # fmt: skip
        rel = os.path.relpath(src, common) if common and src else (src or "motion")
        person = res.meta.get("person")
        base = rel + (f"#p{person}" if person is not None else "")
        lab = res.labels
        edges = np.flatnonzero(np.diff(lab)) + 1
        starts = np.concatenate([[0], edges])
        stops = np.concatenate([edges, [lab.size]])
        for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
            label = int(lab[a])
            if label < 0 or label in skip or b - a < min_frames:
                continue
            seqs.append(res.q[a:b])
            labels.append(res.label_names.get(label, str(label)))
            subj = res.meta.get("subject")
            subjects.append(str(subj) if subj not in (None, "") else "unknown")
            names.append(f"{base}:{a}-{b}")
    if not seqs:
        raise DataFormatError(f"no labelled segment of >= {min_frames} frames found",
                              field="labels")  # fmt: skip
    assert dt0 is not None
    return SequenceDataset(sequences=seqs, labels=labels, subjects=subjects, names=names,
                           dt=dt0, dim_names=expect, min_frames=min_frames)  # fmt: skip

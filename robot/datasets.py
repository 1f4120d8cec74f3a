"""Motion-capture datasets for the symbol level: retargeted, segmented, cached.

This module plugs four dataset kinds into :func:`mimetic.datasets.dataset.load_dataset`
(importing it registers the loaders below, nothing else; its ``load_dataset`` is that
function, re-exported here so that a caller who imports it has every loader):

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
    is the class (the class folder of the actor file); the subject is the SBU set
    (``"sbu_s01s02"``: the two people of the set, the finest grouping the data allow, see
    ``docs/mocap-data-notes.md``). ``roles`` chooses which persons become sequences:
    ``"actor"`` (default: the person who performs the class's action -- a reactor's motion,
    e.g. being pushed, is a different motion and would blur the symbol), ``"split"`` (both,
    labelled ``"<class>:actor"`` / ``"<class>:reactor"``: twice the classes) or ``"both"``
    (both under the class label).
``npz-flat``
    A folder of retargeted ``.npz`` files (``mimetic retarget`` output): label runs as above;
    labels named ``"none"`` and unlabelled frames (-1) are skipped.

Every mocap source is retargeted to the robot's 20 joints with
:class:`mimetic_robot.retarget.Retargeter` (placo IK), at the source rate. Retargeting all of
PRECOG takes about 10 s, so results are cached on disk (:class:`RetargetCache`): one ``.npz``
per source file under ``$MIMETIC_CACHE/retarget`` (default ``~/.cache/mimetic``), keyed by the
file's resolved path, modification time [ns] and size [bytes], the retargeting configuration
(:func:`retarget_config_hash`, which also covers the robot's MJCF file) and a variant tag
(e.g. the SBU role).
Cache files are written atomically (temporary file + :func:`os.replace`); an unreadable cache
file is recomputed. The cache may never lie inside the project checkout. ``cache=False``
(``mimetic eval symbols --no-cache``) bypasses it. Labels, label names and subject are always
taken from the freshly loaded motion (loading is cheap), so a changed annotation (e.g. a
Bandai ``.json``) never comes stale from the cache.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.retarget import RetargetConfig, Retargeter
from mimetic_robot.retarget_cli import is_pair_list
from mimetic_robot.retarget_io import load_retargeted, save_retargeted, to_sequence_dataset

from mimetic.datasets.dataset import (
    MIN_FRAMES,
    SequenceDataset,
    _natural_key,
    load_dataset,
    register_loader,
)
from mimetic.datasets.quirks import Quirk
from mimetic.errors import ConfigError, DataFormatError, MimeticError, ModelFileError
from mimetic.mocap.pairs import iter_pairs
from mimetic.mocap.precog import load_precog
from mimetic.mocap.registry import load_motion
from mimetic.paths import PROJECT_ROOT

if TYPE_CHECKING:  # pragma: no cover
    from mimetic_robot.retarget import RetargetConfig, Retargeter, RetargetResult

    from mimetic.mocap.skeleton import SkeletonMotion

__all__ = [
    "CACHE_ENV",
    "CACHE_VERSION",
    "DEFAULT_MIN_FRAMES",
    "ROLES",
    "RetargetCache",
    "cache_dir",
    "retarget_config_hash",
    "retarget_motions",
    "segments_dataset",
    "find_precog_csvs",
    "load_precog_dataset",
    "load_bvh_dataset",
    "load_sbu_dataset",
    "load_npz_dataset",
    "load_dataset",
]

#: Environment variable naming the cache folder.
CACHE_ENV = "MIMETIC_CACHE"
#: Bumped whenever the cached content or its key changes meaning.
CACHE_VERSION = 1
#: Shortest labelled segment kept [frames] (one 6-frame recognition window).
DEFAULT_MIN_FRAMES = 6
#: Which persons of an SBU pair become sequences (see the module docstring).
ROLES = ("actor", "split", "both")


# -- cache ------------------------------------------------------------------------------------
def cache_dir() -> Path:
    """The cache folder: ``$MIMETIC_CACHE`` or ``~/.cache/mimetic`` (not created here).

    Raises:
        ConfigError: the folder lies inside the project checkout (data-derived files must
            never end up in the repository).
    """
    env = os.environ.get(CACHE_ENV)
    root = Path(env).expanduser() if env else Path.home() / ".cache" / "mimetic"
    root = root.resolve()
    repo = PROJECT_ROOT.resolve()
    if (repo / "pyproject.toml").is_file() and (root == repo or repo in root.parents):
        raise ConfigError(f"cache folder {root} is inside the project checkout {repo}; set "
                          f"{CACHE_ENV} to a folder outside it", field=CACHE_ENV)
    return root


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, float | int | str | bool) or obj is None:
        return obj
    return repr(obj)


def retarget_config_hash(config: RetargetConfig | None = None) -> str:
    """SHA-256 (hex, 16 chars) of a retargeting configuration, the robot MJCF and
    :data:`CACHE_VERSION`: any change to one of them gives a new hash."""

    cfg = config if config is not None else RetargetConfig()
    h = hashlib.sha256()
    h.update(json.dumps({"version": CACHE_VERSION, "config": _jsonable(cfg)},
                        sort_keys=True).encode())
    h.update(Path(robot_model.MJCF_PATH).read_bytes())
    return h.hexdigest()[:16]


class RetargetCache:
    """On-disk cache of retargeted motions, one ``.npz`` per (source file, variant).

    Args:
        root: cache folder (default :func:`cache_dir`); entries go to ``root/retarget``.
        config: retargeting configuration (default :class:`~mimetic_robot.retarget.
            RetargetConfig`); part of every key.
        enabled: False: never read or write (every request recomputes).

    Attributes:
        hits, misses: counters of served and computed requests.
    """

    def __init__(self, root: str | Path | None = None, *, config: RetargetConfig | None = None,
                 enabled: bool = True) -> None:
        self.enabled = bool(enabled)
        self.config = config
        self.root = (Path(root) if root is not None else cache_dir()) if enabled else None
        self._config_hash: str | None = None
        self.hits = 0
        self.misses = 0

    @property
    def config_hash(self) -> str:
        """:func:`retarget_config_hash` of this cache's configuration (computed once)."""
        if self._config_hash is None:
            self._config_hash = retarget_config_hash(self.config)
        return self._config_hash

    def key(self, source: str | Path, variant: str = "") -> str:
        """Key of ``source``: hash of its resolved path, mtime [ns], size, config, variant.

        Raises:
            DataFormatError: the source cannot be stat'ed.
        """
        p = Path(source).resolve()
        try:
            st = p.stat()
        except OSError as exc:
            raise DataFormatError(f"cannot stat the source file ({exc})", path=p) from None
        blob = json.dumps({"path": str(p), "mtime_ns": st.st_mtime_ns, "size": st.st_size,
                           "config": self.config_hash, "variant": variant}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]

    def path_for(self, source: str | Path, variant: str = "") -> Path | None:
        """Cache file of ``source`` (None when the cache is disabled)."""
        if self.root is None:
            return None
        return self.root / "retarget" / f"{self.key(source, variant)}.npz"

    def get_or_compute(self, source: str | Path, compute: Callable[[], RetargetResult], *,
                       variant: str = "") -> RetargetResult:
        """The cached result of ``source``, or ``compute()`` (then stored atomically)."""

        path = self.path_for(source, variant)
        if path is not None and path.is_file():
            try:
                res = load_retargeted(path)
            except ModelFileError:
                res = None  # corrupt or foreign file: recompute and overwrite
            if res is not None:
                self.hits += 1
                return res
        res = compute()
        self.misses += 1
        if path is not None:
            save_retargeted(res, path)  # atomic: temporary file + os.replace
        return res


# -- retargeting and segmentation ---------------------------------------------------------------
def _fresh_labels(res: RetargetResult, motion: SkeletonMotion) -> RetargetResult:
    """``res`` with labels, label names, subject and source of the freshly loaded ``motion``."""
    labels = res.labels
    if motion.labels is not None and motion.labels.shape[0] == res.n_frames:
        labels = np.asarray(motion.labels, dtype=np.int64)
    elif motion.labels is None:
        labels = np.full(res.n_frames, -1, dtype=np.int64)
    meta = dict(res.meta)
    meta.update({"source": str(motion.source), "subject": motion.subject,
                 "person": motion.person})
    return dataclasses.replace(res, labels=labels, label_names=dict(motion.label_names or {}),
                               meta=meta)


def retarget_motions(
    motions: Iterable[tuple[SkeletonMotion, str, str]],
    *,
    cache: RetargetCache,
    retargeter: Retargeter | None = None,
) -> tuple[list[RetargetResult], list[Quirk]]:
    """Retarget motions (at their own rate) through ``cache``.

    Args:
        motions: ``(motion, cache_source_file, variant)`` per motion; the file and variant
            form the cache key (e.g. ``"person=2"`` for one person of a two-person file).
        cache: the cache (possibly disabled).
        retargeter: shared solver (default: created on the first cache miss).

    Returns:
        (results, quirks): a motion without any measured joint is skipped with a
        ``"no_skeleton"`` quirk naming its file.
    """

    out: list[RetargetResult] = []
    quirks: list[Quirk] = []
    rt: list[Retargeter | None] = [retargeter]

    for motion, src, variant in motions:
        valid = np.asarray(motion.valid)
        if not valid.any():
            quirks.append(Quirk("no_skeleton", f"no joint measured in any of the "
                                f"{motion.n_frames} frames; skipped", str(src)))
            continue

        def compute(m: SkeletonMotion = motion) -> RetargetResult:
            if rt[0] is None:
                rt[0] = Retargeter(cache.config)
            return rt[0].retarget(m)

        res = cache.get_or_compute(src, compute, variant=variant)
        if res.n_frames != motion.n_frames:
            raise DataFormatError(f"retargeted motion has {res.n_frames} frames, the source "
                                  f"{motion.n_frames}", path=src, field="q")
        out.append(_fresh_labels(res, motion))
    return out, quirks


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
        DataFormatError: no segment left (naming ``source``), or ``min_frames`` < 2.
    """

    if int(min_frames) < MIN_FRAMES:
        raise DataFormatError(f"min_frames must be >= {MIN_FRAMES}, got {min_frames}",
                              path=source, field="min_frames")
    if not results:
        raise DataFormatError("no motion could be retargeted", path=source, field="motions")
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
                     cache_root: str | Path | None = None) -> SequenceDataset:
    """SBU Kinect Interaction pairs (see ``roles`` in the module docstring).

    Args:
        path: the SBU folder (``Train.txt`` / ``Test.txt``) or one pair-list file.
        cache: use the on-disk retargeting cache.
        roles: ``"actor"``, ``"split"`` or ``"both"``.
        min_frames: shortest sequence kept [frames].
        cache_root: cache folder (default :func:`cache_dir`).
    """

    _check_roles(roles)
    p = Path(path)
    lists = _pair_lists(p)
    if not lists:
        raise DataFormatError("no pair list (Train.txt / Test.txt, lines 'actor_file "
                              "reactor_file')", path=p)
    motions = []
    seen: set[tuple[str, str]] = set()
    for lp in lists:
        for pair in iter_pairs(lp):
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
                motions.append((m, m.source, f"sbu:{role}"))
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
    return segments_dataset([load_retargeted(f) for f in files], min_frames=min_frames,
                            source=p)


register_loader("precog", _is_precog, load_precog_dataset)
register_loader("sbu-pairs", _is_sbu, load_sbu_dataset)
register_loader("bvh-labelled", _is_bvh_labelled, load_bvh_dataset)
register_loader("npz-flat", _is_npz_flat, load_npz_dataset)

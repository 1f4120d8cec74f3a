"""The on-disk cache of retargeted motions (:class:`RetargetCache`) and retargeting through it.

Retargeting all of PRECOG takes about 10 s, so the motion-capture loaders of
:mod:`mimetic_robot.datasets` retarget through this cache (:func:`retarget_motions`): one
``.npz`` per source file under ``$MIMETIC_CACHE/retarget`` (default ``~/.cache/mimetic``), keyed
by the file's resolved path, modification time [ns] and size [bytes], the retargeting
configuration (:func:`retarget_config_hash`, which also covers the robot's MJCF file) and a
variant tag (e.g. the SBU role). Cache files are written atomically (temporary file +
:func:`os.replace`); an unreadable cache file is recomputed. The cache may never lie inside the
project checkout. Labels, label names and subject are always taken from the freshly loaded
motion (loading is cheap), so a changed annotation (e.g. a Bandai ``.json``) never comes stale
from the cache.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable, Iterable, Sized
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.retarget import Retargeter
from mimetic_robot.retarget_config import RetargetConfig
from mimetic_robot.retarget_io import load_retargeted, save_retargeted

from mimetic.datasets.quirks import Quirk
from mimetic.errors import ConfigError, DataFormatError, ModelFileError
from mimetic.paths import PROJECT_ROOT
from mimetic.progress import progress

if TYPE_CHECKING:  # pragma: no cover
    from mimetic_robot.retarget_result import RetargetResult

    from mimetic.mocap.skeleton import SkeletonMotion

__all__ = [
    "CACHE_ENV",
    "CACHE_VERSION",
    "RetargetCache",
    "cache_dir",
    "retarget_config_hash",
    "retarget_motions",
]

#: Environment variable naming the cache folder.
CACHE_ENV = "MIMETIC_CACHE"
#: Bumped whenever the cached content or its key changes meaning.
CACHE_VERSION = 1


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

    total = len(motions) if isinstance(motions, Sized) else None
    for motion, src, variant in progress(motions, desc="retargeting", total=total,
                                         unit="motion"):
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

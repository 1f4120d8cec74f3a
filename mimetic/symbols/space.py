"""The proto-symbol space: one HMM per motion, placed in a Euclidean space by MDS.

File format (``save`` / ``load``): one ``.npz`` archive (never pickle; loaded with
``allow_pickle=False``) holding

- ``meta_json``: 0-d unicode array, a JSON object with ``"format_version": 1``,
  ``"kind": "mimetic.ProtoSymbolSpace"``, ``"names"``, ``"dt"`` [s], ``"n_states"`` (max),
  ``"n_states_per_symbol"``, ``"dims"`` (``{"features": D, "space": k}``), ``"stress"``,
  ``"hyper"`` (training hyper-parameters) and ``"created_by"``;
- ``stay (N, S)`` self-transition probabilities (the rest of the banded transition matrix follows),
  ``means (N, S, D)``, ``vars (N, S, D)``, ``occupancy (N, S)``, ``loglik (N,)``,
  ``n_iter (N,)``, ``coords (N, k)``, ``distance (N, N)`` (symmetric KL pseudo-distance
  [nats/frame]), ``eigenvalues (N,)``. Models with fewer than ``S`` states are zero-padded.

Saving writes a temporary file in the destination folder and ``os.replace``-s it, so an existing
file is never lost if saving fails. Loading checks everything and raises
:class:`~mimetic.errors.ModelFileError` (naming the file and the problem) for a missing,
corrupt, truncated, foreign or newer-version file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mimetic import __version__
from mimetic.errors import DataFormatError, ModelFileError
from mimetic.symbols.checks import check_sequence, check_sequences
from mimetic.symbols.distance import mds_distance, pseudo_distance
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_bank import HMMBank
from mimetic.symbols.mds import classical_mds

__all__ = ["ProtoSymbolSpace", "FORMAT_VERSION", "FILE_KIND"]

FORMAT_VERSION = 1
FILE_KIND = "mimetic.ProtoSymbolSpace"


class ProtoSymbolSpace:
    """A set of proto-symbols (HMMs) with coordinates from classical MDS.

    Build with :meth:`fit` (or :meth:`load`); the constructor takes finished parts.

    Attributes:
        names: symbol names (``N``). models: the HMMs. bank: their :class:`HMMBank`.
        coords: ``(N, k)`` coordinates [sqrt(nats/frame)]. distance: ``(N, N)`` symmetric KL
        pseudo-distance [nats/frame]. eigenvalues: full MDS spectrum. stress: Kruskal stress-1.
        dt: frame period of the training data [s]. hyper: training hyper-parameters.
    """

    def __init__(
        self,
        names: Sequence[str],
        models: Sequence[LeftRightHMM],
        coords: np.ndarray,
        distance: np.ndarray,
        eigenvalues: np.ndarray,
        stress: float,
        dt: float,
        *,
        hyper: Mapping[str, Any] | None = None,
    ) -> None:
        self.names = tuple(str(n) for n in names)
        self.models = list(models)
        if len(self.names) != len(self.models):
            raise DataFormatError(f"{len(self.names)} names for {len(self.models)} models",
                                  field="names")
        if len(set(self.names)) != len(self.names):
            raise DataFormatError("symbol names must be unique", field="names")
        self.coords = np.asarray(coords, dtype=np.float64)
        self.distance = np.asarray(distance, dtype=np.float64)
        self.eigenvalues = np.asarray(eigenvalues, dtype=np.float64)
        self.stress = float(stress)
        self.dt = float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise DataFormatError(f"must be a frame period > 0 [s], got {dt!r}", field="dt")
        self.hyper = dict(hyper or {})
        self.bank = HMMBank(self.models)

    # -- properties -------------------------------------------------------------------------
    @property
    def n_symbols(self) -> int:
        """Number of proto-symbols ``N``."""
        return len(self.names)

    @property
    def dim(self) -> int:
        """Feature dimension ``D`` of the observations."""
        return self.bank.dim

    @property
    def n_dims(self) -> int:
        """Dimension ``k`` of the space."""
        return int(self.coords.shape[1])

    def index(self, name: str) -> int:
        """Index of the symbol ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise DataFormatError(
                f"unknown symbol {name!r}; known: {', '.join(self.names)}", field="name"
            ) from None

    def __repr__(self) -> str:
        return (f"ProtoSymbolSpace(n_symbols={self.n_symbols}, dim={self.dim}, "
                f"n_dims={self.n_dims}, dt={self.dt}, stress={self.stress:.3g})")

    # -- training -------------------------------------------------------------------------------
    @classmethod
    def fit(
        cls,
        sequences_by_name: Mapping[str, Sequence[np.ndarray]],
        *,
        dt: float,
        n_states: int = 20,
        n_dims: int = 3,
        n_iter: int = 20,
        rng: np.random.Generator | None = None,
        tol: float = 1e-4,
        min_var: float = 1e-4,
        rel_var_floor: float = 0.0,
        end_in_last: bool = False,
        distance_samples: int = 0,
    ) -> ProtoSymbolSpace:
        """Train one HMM per name, the pseudo-distance matrix and the MDS coordinates.

        Args:
            sequences_by_name: ``{name: [(T_i, D) arrays]}`` demonstrations per motion.
            dt: frame period of the data [s].
            n_states, n_iter, tol, min_var, rel_var_floor, end_in_last: see
                :class:`LeftRightHMM`.
            n_dims: dimension ``k`` of the space.
            rng: random generator; used only when ``distance_samples > 0``.
            distance_samples: sequences sampled from each model and added to its training
                data when estimating the pseudo-distance (0 = training data only).

        Raises:
            DataFormatError: empty mapping, a symbol without sequences, bad arrays (the field
                is named like ``sequences_by_name['punch'][2]``) or different ``D``.
        """
        if not isinstance(sequences_by_name, Mapping) or not sequences_by_name:
            raise DataFormatError("expected a non-empty mapping {name: [sequences]}",
                                  field="sequences_by_name")
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise DataFormatError(f"must be a frame period > 0 [s], got {dt!r}", field="dt")
        if distance_samples > 0 and rng is None:
            rng = np.random.default_rng(0)
        names: list[str] = []
        data: list[list[np.ndarray]] = []
        D: int | None = None
        for name, seqs in sequences_by_name.items():
            if not isinstance(name, str) or not name:
                raise DataFormatError(f"symbol names must be non-empty str, got {name!r}",
                                      field="sequences_by_name")
            checked = check_sequences(seqs, f"sequences_by_name[{name!r}]", dim=D)
            D = checked[0].shape[1]
            names.append(name)
            data.append(checked)
        models = [
            LeftRightHMM(n_states, n_iter=n_iter, tol=tol, min_var=min_var,
                         rel_var_floor=rel_var_floor, end_in_last=end_in_last).fit(seqs)
            for seqs in data
        ]
        bank = HMMBank(models)
        dist = pseudo_distance(models, data, n_samples=distance_samples, rng=rng, bank=bank)
        res = classical_mds(mds_distance(dist), n_dims)
        hyper = {"n_states": n_states, "n_iter": n_iter, "tol": tol, "min_var": min_var,
                 "rel_var_floor": rel_var_floor, "end_in_last": end_in_last,
                 "distance_samples": distance_samples,
                 "n_dims": n_dims}
        return cls(names, models, res.coords, dist, res.eigenvalues, res.stress, float(dt),
                   hyper=hyper)

    # -- use --------------------------------------------------------------------------------
    def score(self, window: np.ndarray, *, free_start: bool = True) -> np.ndarray:
        """Per-frame log-likelihood of ``window (W, D)`` under every symbol (``(N,)``)."""
        return self.bank.score(window, free_start=free_start)

    def classify(self, seq: np.ndarray) -> int:
        """Index of the most likely symbol for a whole sequence ``(T, D)`` (start in state 1)."""
        X = check_sequence(seq, "seq", dim=self.dim)
        return int(np.argmax(self.bank.score(X, free_start=False)))

    # -- files ------------------------------------------------------------------------------
    def _arrays(self) -> dict[str, np.ndarray]:
        N, S, D = self.n_symbols, self.bank.n_states, self.dim
        stay = np.ones((N, S))
        means = np.zeros((N, S, D))
        variances = np.ones((N, S, D))
        occ = np.zeros((N, S))
        for n, m in enumerate(self.models):
            s = m.n_states_
            stay[n, :s] = m.stay_
            means[n, :s] = m.means_
            variances[n, :s] = m.vars_
            occ[n, :s] = m.occupancy_
        meta = {
            "format_version": FORMAT_VERSION,
            "kind": FILE_KIND,
            "names": list(self.names),
            "dt": self.dt,
            "n_states": int(S),
            "n_states_per_symbol": [int(m.n_states_) for m in self.models],
            "dims": {"features": int(D), "space": int(self.n_dims)},
            "stress": self.stress,
            "hyper": self.hyper,
            "created_by": f"mimetic {__version__}",
        }
        return {
            "meta_json": np.array(json.dumps(meta)),
            "stay": stay,
            "means": means,
            "vars": variances,
            "occupancy": occ,
            "loglik": np.array([m.loglik_ for m in self.models], dtype=np.float64),
            "n_iter": np.array([m.n_iter_ for m in self.models], dtype=np.int64),
            "coords": self.coords,
            "distance": self.distance,
            "eigenvalues": self.eigenvalues,
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the space to ``path`` (``.npz``; the name is used as given).

        Atomic: written to a temporary file in the same folder, then ``os.replace``-d.
        """
        path = Path(path)
        arrays = self._arrays()
        folder = path.parent if str(path.parent) else Path(".")
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(f, **arrays)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ProtoSymbolSpace:
        """Read a space written by :meth:`save`.

        Raises:
            ModelFileError: missing, unreadable, corrupt, truncated, foreign (not a
                proto-symbol space) or newer-version file; the message names the file.
        """
        arrays = _read_npz(path)
        return _from_arrays(arrays, path)


# --------------------------------------------------------------------------------------------
# loading and checking
# --------------------------------------------------------------------------------------------

_MAX_UNCOMPRESSED = 1 << 30  # refuse archives that would inflate beyond 1 GiB

_REQUIRED = ("stay", "means", "vars", "occupancy", "loglik", "n_iter", "coords", "distance",
             "eigenvalues")


def _read_npz(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    p = Path(path)
    if not p.is_file():
        raise ModelFileError("no such file (expected a proto-symbol space .npz)", path=p)
    try:
        data = np.load(p, allow_pickle=False)
    except Exception as exc:  # any decoder failure means a corrupt or foreign file
        raise ModelFileError(
            f"not a readable .npz archive ({type(exc).__name__}: {exc})", path=p
        ) from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ModelFileError("foreign file: a single .npy array, not an .npz archive", path=p)
    try:
        infos = data.zip.infolist() if getattr(data, "zip", None) is not None else []
        size = sum(i.file_size for i in infos)
        if size > _MAX_UNCOMPRESSED:
            raise ModelFileError(f"archive claims {size} bytes uncompressed (limit "
                                 f"{_MAX_UNCOMPRESSED}); not a proto-symbol space", path=p)
        return {k: np.asarray(data[k]) for k in data.files}
    except ModelFileError:
        raise
    except Exception as exc:  # CRC errors, truncated members, pickled members ...
        raise ModelFileError(
            f"corrupt or truncated .npz archive ({type(exc).__name__}: {exc})", path=p
        ) from None
    finally:
        data.close()


def _fail(path: Any, msg: str) -> ModelFileError:
    return ModelFileError(msg, path=path)


def _float_array(arrays: dict[str, np.ndarray], key: str, shape: tuple[int, ...],
                 path: Any) -> np.ndarray:
    a = arrays[key]
    if a.dtype.kind not in "fiu":
        raise _fail(path, f"array {key!r} has dtype {a.dtype}, expected float")
    if a.shape != shape:
        raise _fail(path, f"array {key!r} has shape {a.shape}, expected {shape}")
    a = a.astype(np.float64)
    if not np.isfinite(a).all():
        raise _fail(path, f"array {key!r} contains NaN or inf")
    return a


def _from_arrays(arrays: dict[str, np.ndarray], path: Any) -> ProtoSymbolSpace:
    if "meta_json" not in arrays:
        raise _fail(path, "foreign .npz: no 'meta_json' entry (not a proto-symbol space)")
    mj = arrays["meta_json"]
    if mj.dtype.kind != "U" or mj.shape != ():
        raise _fail(path, "'meta_json' is not a JSON string")
    try:
        meta = json.loads(str(mj))
    except ValueError as exc:
        raise _fail(path, f"'meta_json' is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise _fail(path, "'meta_json' is not a JSON object")
    version = meta.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise _fail(path, f"missing or invalid 'format_version' ({version!r})")
    if version > FORMAT_VERSION:
        raise _fail(path, f"format_version {version} is newer than this mimetic supports "
                          f"({FORMAT_VERSION}); upgrade mimetic")
    if version < 1:
        raise _fail(path, f"unknown format_version {version}")
    if meta.get("kind") != FILE_KIND:
        raise _fail(path, f"foreign file: kind {meta.get('kind')!r}, expected {FILE_KIND!r}")
    missing = [k for k in _REQUIRED if k not in arrays]
    if missing:
        raise _fail(path, f"missing arrays: {', '.join(missing)}")
    names = meta.get("names")
    if (not isinstance(names, list) or not names
            or not all(isinstance(n, str) for n in names) or len(set(names)) != len(names)):
        raise _fail(path, "'names' must be a non-empty list of unique strings")
    N = len(names)
    try:
        dt = float(meta["dt"])
        S = int(meta["n_states"])
        per = [int(s) for s in meta["n_states_per_symbol"]]
        D = int(meta["dims"]["features"])
        k = int(meta["dims"]["space"])
        stress = float(meta.get("stress", float("nan")))
    except (KeyError, TypeError, ValueError) as exc:
        raise _fail(path, f"incomplete metadata ({type(exc).__name__}: {exc})") from None
    if not (np.isfinite(dt) and dt > 0):
        raise _fail(path, f"'dt' must be > 0 [s], got {dt}")
    if S < 1 or D < 1 or k < 1 or len(per) != N or any(s < 1 or s > S for s in per):
        raise _fail(path, "inconsistent 'n_states' / 'n_states_per_symbol' / 'dims'")
    stay = _float_array(arrays, "stay", (N, S), path)
    means = _float_array(arrays, "means", (N, S, D), path)
    variances = _float_array(arrays, "vars", (N, S, D), path)
    occ = _float_array(arrays, "occupancy", (N, S), path)
    loglik_a = arrays["loglik"]
    if loglik_a.shape != (N,) or loglik_a.dtype.kind not in "fiu":
        raise _fail(path, f"array 'loglik' must be float ({N},)")
    n_iter = arrays["n_iter"]
    if n_iter.shape != (N,) or n_iter.dtype.kind not in "iu":
        raise _fail(path, f"array 'n_iter' must be int ({N},)")
    coords = _float_array(arrays, "coords", (N, k), path)
    distance = _float_array(arrays, "distance", (N, N), path)
    eig = _float_array(arrays, "eigenvalues", (N,), path)
    if (stay < 0).any() or (stay > 1).any():
        raise _fail(path, "self-transition probabilities outside [0, 1]")
    models = []
    for n in range(N):
        s = per[n]
        if (variances[n, :s] <= 0).any():
            raise _fail(path, f"symbol {names[n]!r}: variances must be > 0")
        o = occ[n, :s]
        if (o < 0).any() or o.sum() <= 0:
            raise _fail(path, f"symbol {names[n]!r}: invalid state occupancy")
        hyper = meta.get("hyper") if isinstance(meta.get("hyper"), dict) else {}
        kw = {key: hyper[key] for key in ("n_iter", "tol", "min_var", "rel_var_floor",
                                          "end_in_last")
              if key in hyper and isinstance(hyper[key], (int, float))}
        try:
            m = LeftRightHMM.from_params(stay[n, :s], means[n, :s], variances[n, :s],
                                         occupancy=o, **kw)
        except DataFormatError as exc:
            raise _fail(path, f"symbol {names[n]!r}: {exc}") from None
        m.loglik_ = float(loglik_a[n])
        m.n_iter_ = int(n_iter[n])
        models.append(m)
    try:
        return ProtoSymbolSpace(names, models, coords, distance, eig, stress, dt,
                                hyper=meta.get("hyper") if isinstance(meta.get("hyper"), dict)
                                else None)
    except DataFormatError as exc:
        raise _fail(path, str(exc)) from None

"""A trained interaction model: the two proto spaces, the meta space, and their files.

:class:`InteractionModel` holds what a decision step needs: the robot's and the person's
proto-symbol spaces with their sparseness compensations, the robot's generator (its symbols'
triple-averaged patterns), and the meta space. :meth:`InteractionModel.save` writes a folder

- ``model.json``: format version, kind, symbol names, dimensions, the training settings
  (whatever the trainer passes as ``info``);
- ``robot_space.npz``, ``person_space.npz``, ``meta_space.npz``: the three spaces
  (:meth:`ProtoSymbolSpace.save`);
- ``generation.npz``: the compensation Gaussians of the three spaces and the generated patterns
  of the robot and meta generators, so a loaded model generates exactly what the saved one did.

No pickle anywhere (``allow_pickle=False``). The folder is written beside the target and
renamed into place; an existing target is never replaced unless it is a model folder and
``overwrite=True``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mimetic import __version__
from mimetic.errors import ModelFileError
from mimetic.interaction.meta import MetaSpace
from mimetic.symbols.generation import MotionGenerator
from mimetic.symbols.recognition import SparsenessCompensation
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["InteractionModel", "FORMAT_VERSION", "FILE_KIND"]

FORMAT_VERSION = 1
FILE_KIND = "mimetic.InteractionModel"
_SPACES = ("robot", "person", "meta")


@dataclass
class InteractionModel:
    """Everything the interaction level learned (see module doc).

    Attributes:
        robot_space, person_space: the proto-symbol spaces of the two parties.
        robot_compensation, person_compensation: their Eq. 3-5 Gaussians.
        robot_generator: generation in the robot's space (Eq. 6-7).
        meta: the meta space over ``[x_R; x_H]``.
        info: JSON-serialisable training settings and figures.
    """

    robot_space: ProtoSymbolSpace
    person_space: ProtoSymbolSpace
    robot_compensation: SparsenessCompensation
    person_compensation: SparsenessCompensation
    robot_generator: MotionGenerator
    meta: MetaSpace
    info: dict[str, Any] = field(default_factory=dict)

    def save(self, folder: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the model folder (see module doc); returns its path."""
        out = Path(folder)
        if out.exists() and not (overwrite and (out / "model.json").is_file()):
            raise ModelFileError("exists; refusing to replace it (choose a new folder, or "
                                 "pass overwrite for a model folder)", path=out)
        parent = out.parent if str(out.parent) else Path(".")
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
        try:
            for name, space in zip(_SPACES, (self.robot_space, self.person_space,
                                             self.meta.space), strict=True):
                space.save(tmp / f"{name}_space.npz")
            arrays: dict[str, np.ndarray] = {}
            comps = (self.robot_compensation, self.person_compensation, self.meta.compensation)
            for name, comp in zip(_SPACES, comps, strict=True):
                arrays[f"{name}_means"] = comp.means
                arrays[f"{name}_covs"] = comp.covs
                arrays[f"{name}_counts"] = comp.counts
            for name, gen in (("robot", self.robot_generator), ("meta", self.meta.generator)):
                arrays[f"{name}_patterns"] = gen.patterns
                arrays[f"{name}_natural_frames"] = gen.natural_frames
            np.savez_compressed(tmp / "generation.npz", **arrays)
            meta = {
                "format_version": FORMAT_VERSION, "kind": FILE_KIND,
                "created_by": f"mimetic {__version__}",
                "robot_symbols": list(self.robot_space.names),
                "person_symbols": list(self.person_space.names),
                "meta_symbols": list(self.meta.names),
                "robot_dims": self.meta.robot_dims, "meta_span_frames": self.meta.span_frames,
                "meta_robot_scale": self.meta.robot_scale,
                "n_frames": {"robot": self.robot_generator.n_frames,
                             "meta": self.meta.generator.n_frames},
                "info": self.info,
            }
            (tmp / "model.json").write_text(json.dumps(meta, indent=2) + "\n")
            if out.exists():
                shutil.rmtree(out)
            os.replace(tmp, out)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return out

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> InteractionModel:
        """Read a folder written by :meth:`save`.

        Raises:
            ModelFileError: missing folder or file, foreign or newer format, inconsistent
                arrays; the message names the file.
        """
        root = Path(folder)
        meta_path = root / "model.json"
        if not meta_path.is_file():
            raise ModelFileError("no model.json here (not an interaction model folder)",
                                 path=root)
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise ModelFileError(f"unreadable JSON ({exc})", path=meta_path) from None
        if not isinstance(meta, dict) or meta.get("kind") != FILE_KIND:
            raise ModelFileError(f"not a {FILE_KIND} file", path=meta_path)
        version = meta.get("format_version")
        if not isinstance(version, int) or version > FORMAT_VERSION or version < 1:
            raise ModelFileError(f"format_version {version!r} is not supported (this mimetic "
                                 f"reads 1..{FORMAT_VERSION})", path=meta_path)
        spaces = {n: ProtoSymbolSpace.load(root / f"{n}_space.npz") for n in _SPACES}
        gen_path = root / "generation.npz"
        try:
            with np.load(gen_path, allow_pickle=False) as z:
                arrays = {k: np.asarray(z[k]) for k in z.files}
        except Exception as exc:  # missing, truncated, foreign
            raise ModelFileError(f"unreadable ({type(exc).__name__}: {exc})",
                                 path=gen_path) from None
        try:
            comps = {n: SparsenessCompensation(arrays[f"{n}_means"], arrays[f"{n}_covs"],
                                               arrays[f"{n}_counts"]) for n in _SPACES}
            nf: Mapping[str, int] = meta["n_frames"]
            rgen = MotionGenerator(spaces["robot"], comps["robot"],
                                   rng=np.random.default_rng(0), n_frames=int(nf["robot"]),
                                   patterns=arrays["robot_patterns"],
                                   natural_frames=arrays["robot_natural_frames"])
            mgen = MotionGenerator(spaces["meta"], comps["meta"], rng=np.random.default_rng(0),
                                   n_frames=int(nf["meta"]), patterns=arrays["meta_patterns"],
                                   natural_frames=arrays["meta_natural_frames"])
            ms = MetaSpace(spaces["meta"], int(meta["robot_dims"]), comps["meta"], mgen,
                           int(meta["meta_span_frames"]), float(meta["meta_robot_scale"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFileError(f"inconsistent model ({type(exc).__name__}: {exc})",
                                 path=root) from None
        except ModelFileError:
            raise
        except Exception as exc:  # DataFormatError from the constructors
            raise ModelFileError(f"inconsistent model ({exc})", path=root) from None
        return cls(spaces["robot"], spaces["person"], comps["robot"], comps["person"], rgen,
                   ms, dict(meta.get("info") or {}))

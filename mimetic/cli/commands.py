"""Command bodies that wire several rooms together: ``mimetic eval symbols`` and
``mimetic plot space``.

Each one reads its inputs (a dataset through every registered loader, including the
motion-capture loaders of :mod:`mimetic_robot.datasets`; a saved space; the robot's procedural
library through :mod:`mimetic_scenarios.demo`), calls the room that does the work
(:mod:`mimetic.evaluation.symbols`, :mod:`mimetic.plotting.space`) and prints or writes the
result. The CLI is the top of the import graph; nothing imports it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_robot.datasets import load_dataset
from mimetic_robot.model import N_JOINTS
from mimetic_robot.motions import PATTERN_NAMES
from mimetic_scenarios.demo import DemoConfig, procedural_stream, train_procedural_space

from mimetic.datasets.beh import read_beh
from mimetic.datasets.dataset import read_retargeted_npz
from mimetic.datasets.registry import loader_for
from mimetic.errors import ConfigError, DataFormatError
from mimetic.evaluation.symbols import DEFAULT_ITER, evaluate_symbols, format_report, parse_perturb
from mimetic.outputs import atomic_path, atomic_write_text, check_output_folder, mark_folder
from mimetic.plotting.space import plot_space
from mimetic.symbols.recognition import SparsenessCompensation, StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["eval_symbols_main", "plot_space_main"]


def eval_symbols_main(args: argparse.Namespace) -> int:
    """``mimetic eval symbols --data PATH [--json OUT] [--cv ...] [--states N] ...``.

    ``PATH`` is anything :func:`mimetic_robot.datasets.load_dataset` reads (class folders of
    ``.beh`` / ``.npz``, PRECOG, labelled BVH, SBU pair lists, a folder of retargeted
    ``.npz``); ``--no-cache``, ``--roles``, ``--min-frames`` and ``--joint-order`` go to the
    mocap loaders.
    """
    options: dict[str, Any] = {"cache": not getattr(args, "no_cache", False)}
    if getattr(args, "roles", None) is not None:
        options["roles"] = args.roles
    if getattr(args, "min_frames", None) is not None:
        options["min_frames"] = args.min_frames
    if getattr(args, "joint_order", None) is not None:
        kind = loader_for(args.data)
        if kind != "sbu-pairs":
            raise ConfigError(f"--joint-order applies to Kinect .mat / text data (SBU pair "
                              f"lists), not to {kind or 'this'} data", field="--joint-order")
        options["joint_order"] = args.joint_order
    ds = load_dataset(args.data, **options)
    n_iter = getattr(args, "iter", None)
    result = evaluate_symbols(
        ds,
        cv=args.cv,
        n_states=args.states,
        window_frames=args.window_frames,
        perturb=parse_perturb(args.perturb),
        seed=args.seed,
        n_iter=DEFAULT_ITER if n_iter is None else int(n_iter),
    )
    result["data"] = str(args.data)
    print(format_report(result, data=str(args.data)))
    if args.json_out:  # checked before the work (mimetic.cli.options); atomic
        out = Path(args.json_out)
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out, json.dumps({**result, "status": "ok"}, indent=2) + "\n")
        print(f"wrote {out}")
    return 0


def _read_stream(path: str | Path) -> np.ndarray:
    """Joint trajectory (T, D) [rad] of a ``.beh`` or retargeted ``.npz`` motion file."""
    p = Path(path)
    if p.suffix == ".beh":

        return read_beh(p).q
    if p.suffix == ".npz":

        return np.asarray(read_retargeted_npz(p)["q"])
    raise DataFormatError(f"unsupported stream file {p.suffix!r}: expected .beh or .npz",
                          path=p)

def plot_space_main(args: argparse.Namespace) -> int:
    """``mimetic plot space [--space S.npz | --data DIR] [--stream FILE] [--out PNG]``.

    Without ``--out`` the PNG goes to the run folder ``runs/space-<seed>/`` (marked by
    :func:`mimetic.outputs.mark_folder`, so a rerun replaces it), never the current folder."""
    if args.out is None:
        folder = Path("runs") / f"space-{args.seed}"
        check_output_folder(folder, files=["space.png"],
                            inputs=[x for x in (args.space, args.stream) if x],
                            force=bool(getattr(args, "force", False)))
        mark_folder(folder, "mimetic plot space", ["space.png"])
        args.out = str(folder / "space.png")
    rng = np.random.default_rng(args.seed)
    stream = None
    source = ""
    if args.space:
        space = ProtoSymbolSpace.load(args.space)
        source = f"space {args.space}"
    elif args.data:

        ds = load_dataset(args.data)
        space = ProtoSymbolSpace.fit(ds.by_label(), dt=ds.dt, rng=rng)
        source = f"trained on {args.data}"
        if not args.stream:
            by = ds.by_label()
            stream = np.concatenate([seqs[0] for seqs in by.values()], axis=0)
    else:

        cfg = DemoConfig(seed=args.seed)
        space, _ = train_procedural_space(cfg)
        source = "trained on the procedural motion library"
        if not args.stream:
            stream = procedural_stream(cfg, list(space.names))[0]
    if args.stream:
        stream = _read_stream(args.stream)
    elif stream is None and args.space:
        # a space of the robot's own patterns: draw a held-out procedural stream

        if set(space.names) <= set(PATTERN_NAMES) and space.dim == N_JOINTS:
            stream = procedural_stream(DemoConfig(seed=args.seed), list(space.names))[0]
    trace = comp = None
    if stream is not None:
        if stream.shape[1] != space.bank.dim:
            raise DataFormatError(f"stream has {stream.shape[1]} dimensions, the space "
                                  f"{space.bank.dim}", field="--stream")
        trace = StepwiseRecogniser(space).run(stream)
        comp = SparsenessCompensation.from_trace(space, trace)
    out = Path(args.out)  # checked before the work (mimetic.cli.options); written atomically
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        plot_space(space, tmp, trace=trace, compensation=comp,
                   title=f"proto-symbol space ({source})")
    print(f"wrote {out}")
    return 0

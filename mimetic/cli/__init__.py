"""The ``mimetic`` command line.

Arguments of every sub-command are declared here (cheap to import); each command's work lives
in its own module, imported only when that command runs (``module:function`` below), so
``mimetic --help`` never pays for importing placo or MuJoCo. Logging is configured here, and
only here.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from mimetic.errors import MimeticError


def _add_seed(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def build_parser() -> argparse.ArgumentParser:
    """Return the full argument parser (no heavy imports)."""
    parser = argparse.ArgumentParser(
        prog="mimetic",
        description="Mimetic communication for humanoid robots (proto-symbol spaces, "
        "whole-body control, MuJoCo closed loop).",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    # -- demo ---------------------------------------------------------------------------
    p = sub.add_parser("demo", help="the main job: the virtual fight on the embedded "
                       "procedural default (no external data)")
    p.add_argument("--out", default="runs/demo", help="run folder to write (default runs/demo)")
    p.add_argument("--duration", type=float, default=30.0, help="fight length [s] (default 30)")
    p.add_argument("--no-video", action="store_true", help="do not render fight.mp4")
    p.add_argument("--symbols", action="store_true",
                   help="the symbol-level demo instead (proto-symbol space and recognition of "
                   "the robot's procedural patterns, no robot)")
    _add_seed(p)
    p.set_defaults(target="mimetic_scenarios.fight.session:demo_main")

    # -- train --------------------------------------------------------------------------
    p = sub.add_parser("train", help="learn the fight's proto spaces and meta space and save "
                       "them (procedural fights)")
    p.add_argument("config", nargs="?", default=None,
                   help="training YAML (FightTrainingConfig fields; default: the defaults)")
    p.add_argument("--out", required=True, help="model folder to write")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing model folder (never anything else)")
    p.set_defaults(target="mimetic_scenarios.fight.session:train_main")

    # -- eval ---------------------------------------------------------------------------
    p_eval = sub.add_parser("eval", help="evaluations").add_subparsers(
        dest="eval_what", required=True, metavar="WHAT"
    )
    p = p_eval.add_parser("symbols", help="proto-symbol recognition accuracy on a dataset")
    p.add_argument("--data", required=True, help="dataset folder (one sub-folder per class, "
                   "or any folder/file the loaders read)")
    p.add_argument("--json", dest="json_out", default=None, help="write the results as JSON")
    p.add_argument("--cv", choices=["sequence", "subject"], default="sequence",
                   help="leave-one-sequence-out (default) or leave-one-subject-out")
    p.add_argument("--states", type=int, default=None, help="HMM states per symbol "
                   "(default min(20, median sequence length // 3))")
    p.add_argument("--window-frames", type=int, default=6, help="window length [frames]")
    p.add_argument("--iter", type=int, default=None, help="Baum-Welch iterations (default 20)")
    p.add_argument("--no-cache", action="store_true",
                   help="retarget mocap data afresh (bypass $MIMETIC_CACHE)")
    p.add_argument("--roles", choices=["actor", "split", "both"], default=None,
                   help="SBU pairs: actors only (default), both persons with actor/reactor "
                   "in the label (split), or both under the class label")
    p.add_argument("--min-frames", type=int, default=None,
                   help="mocap loaders: shortest labelled segment kept [frames] (default 6)")
    p.add_argument("--perturb", default=None, metavar="NOISE[,WARP]",
                   help="perturb held-out sequences: joint noise std [rad] and random time "
                   "warp strength (e.g. 0.05,0.2)")
    _add_seed(p)
    p.set_defaults(target="mimetic.cli.commands:eval_symbols_main")

    # -- eval interaction (issue 12) ----------------------------------------------------
    p = p_eval.add_parser("interaction", help="meta-space recognition of two-person "
                          "interactions and the robot's generated replies, against baselines")
    p.add_argument("--data", default=None, help="two-person dataset folder (SBU layout: "
                   "sets/classes/sequences) for --cv sets")
    p.add_argument("--cv", choices=["sets"], default=None,
                   help="leave one two-person set out (with --data)")
    p.add_argument("--train", nargs="+", default=None, metavar="LIST",
                   help="pair lists ('actor reactor' per line) to train on")
    p.add_argument("--test", nargs="+", default=None, metavar="LIST",
                   help="pair lists to test on")
    p.add_argument("--label-map", default=None, metavar="FILE",
                   help="YAML mapping class names / folder numbers of one dataset onto another's")
    p.add_argument("--json", dest="json_out", default=None, help="write the results as JSON")
    p.add_argument("--no-cache", action="store_true",
                   help="retarget mocap data afresh (bypass $MIMETIC_CACHE)")
    _add_seed(p)
    p.set_defaults(target="mimetic_benchmarks.interaction_eval:main")

    # -- eval fight (issue 12) ----------------------------------------------------------
    p = p_eval.add_parser("fight", help="the virtual fight against real attackers "
                          "(held-out subjects' strikes streamed into the closed loop)")
    p.add_argument("--data", required=True, help="PRECOG folder (or another strike dataset)")
    p.add_argument("--cv", choices=["subject"], default="subject",
                   help="leave one subject out (default)")
    p.add_argument("--json", dest="json_out", default=None, help="write the results as JSON")
    p.add_argument("--no-cache", action="store_true",
                   help="retarget mocap data afresh (bypass $MIMETIC_CACHE)")
    _add_seed(p)
    p.set_defaults(target="mimetic_benchmarks.fight_real:main")

    # -- check (issue 8) ----------------------------------------------------------------
    p = sub.add_parser("check", help="rerun the stored stability baselines and fail on a "
                       "regression beyond the tolerance written next to each figure")
    p.add_argument("--quick", action="store_true", help="the quick set (what the tests run)")
    p.add_argument("--update", action="store_true",
                   help="rewrite the baselines from this run (only when asked)")
    p.add_argument("--only", nargs="+", default=None, metavar="NAME",
                   help="only these baseline entries (scenario names)")
    p.add_argument("--json", dest="json_out", default=None, help="write the results as JSON")
    p.set_defaults(target="mimetic_scenarios.check:main")

    # -- sweep (issue 8) ----------------------------------------------------------------
    p = sub.add_parser("sweep", help="grid or random search over controller YAML keys x "
                       "scenarios x seeds on Ray (local by default)")
    p.add_argument("sweep", help="sweep YAML")
    p.add_argument("--address", default=None,
                   help="join an existing Ray cluster (default: start a local Ray)")
    p.add_argument("--out", default=None, help="results folder (default runs/sweep-<name>)")
    p.add_argument("--workers", type=int, default=None,
                   help="local Ray: CPUs to use (default all)")
    p.set_defaults(target="mimetic_scenarios.sweep:main")

    # -- plot ---------------------------------------------------------------------------
    p_plot = sub.add_parser("plot", help="figures").add_subparsers(
        dest="plot_what", required=True, metavar="WHAT"
    )
    p = p_plot.add_parser("space", help="PNG of a proto-symbol space with a recognised trajectory")
    p.add_argument("--space", default=None, help="saved space (.npz); default: train on --data")
    p.add_argument("--data", default=None, help="dataset folder to train on (if no --space)")
    p.add_argument("--stream", default=None, help="motion file to recognise and draw as a "
                   "trajectory (default: a held-out procedural stream)")
    p.add_argument("--out", default="space.png", help="PNG to write")
    _add_seed(p)
    p.set_defaults(target="mimetic.cli.commands:plot_space_main")

    # -- bench --------------------------------------------------------------------------
    p_bench = sub.add_parser("bench", help="benchmarks (ratios against references)").add_subparsers(
        dest="bench_what", required=True, metavar="WHAT"
    )
    for name, target, helptext in (
        ("symbols", "mimetic_benchmarks.symbols:main", "HMM scoring, recognition, fit vs hmmlearn"),
        ("control", "mimetic_benchmarks.control:main", "WBC solve, MuJoCo step, loop RTF"),
        ("retarget", "mimetic_benchmarks.retarget:main", "retargeting throughput and latency"),
        ("fight", "mimetic_benchmarks.fight:main", "decision step vs hmmlearn, fight RTF"),
    ):
        p = p_bench.add_parser(name, help=helptext)
        p.add_argument("--json", dest="json_out", default=None, help="write results as JSON")
        p.add_argument("--quick", action="store_true", help="fewer repetitions (smoke test)")
        p.set_defaults(target=target)

    # -- run ----------------------------------------------------------------------------
    p = sub.add_parser("run", help="run a scenario YAML in the MuJoCo closed loop")
    p.add_argument("scenario", help="scenario YAML (e.g. scenarios/stand.yaml) or its name")
    _add_seed(p)
    p.add_argument("--json", dest="json_out", default=None, help="also write metrics here")
    p.add_argument("--video", default=None, help="render an MP4 offscreen (MUJOCO_GL=egl)")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's interactive viewer")
    p.add_argument("--out", default=None, help="run folder (default runs/<scenario>-<seed>)")
    p.add_argument("--duration", type=float, default=None, help="override duration [s]")
    p.add_argument("--source", default=None,
                   help="imitate scenarios: person file (abs. or under $MIMETIC_DATA) or udp:PORT")
    p.set_defaults(target="mimetic_scenarios.run_cli:main")

    # -- retarget -----------------------------------------------------------------------
    p = sub.add_parser("retarget", help="motion capture -> robot joint trajectory (placo IK)")
    p.add_argument("input", help="BVH, Kinect .mat, SBU raw text, PRECOG CSV or a pair list")
    p.add_argument("--out", required=True, help="output .npz (a folder for pair lists)")
    p.add_argument("--video", default=None, help="MP4 of the robot beside the person's ghost")
    p.add_argument("--person", type=int, default=None, help="person (1 or 2) in SBU raw text")
    p.add_argument("--rate", type=float, default=None, help="output rate [Hz] (default source)")
    p.set_defaults(target="mimetic_robot.retarget_cli:main")

    # -- stream -------------------------------------------------------------------------
    p_stream = sub.add_parser("stream", help="live skeleton stream on loopback").add_subparsers(
        dest="stream_what", required=True, metavar="WHAT"
    )
    p = p_stream.add_parser("serve", help="replay a recording in real time as UDP packets")
    p.add_argument("file", help="motion file to replay")
    p.add_argument("--rate", type=float, default=None, help="frame rate [Hz] (default source)")
    p.add_argument("--port", type=int, default=47800, help="UDP port on 127.0.0.1")
    p.add_argument("--host", default="127.0.0.1", help="destination host (loopback)")
    p.add_argument("--loop", action="store_true", help="replay forever")
    p.add_argument("--allow-non-loopback", action="store_true",
                   help="allow a destination that is not a loopback address")
    p.set_defaults(target="mimetic.stream.cli:serve_main")
    p = p_stream.add_parser("receive", help="receive a stream and print its counters")
    p.add_argument("--port", type=int, default=47800, help="UDP port on 127.0.0.1")
    p.add_argument("--seconds", type=float, default=10.0, help="how long to listen [s]")
    p.add_argument("--until-bye", action="store_true", help="stop early when a BYE arrives")
    p.set_defaults(target="mimetic.stream.cli:receive_main")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mimetic`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(levelname)s %(name)s: %(message)s",
    )
    # MuJoCo picks its OpenGL platform when it is first imported: an offscreen video needs
    # MUJOCO_GL before the command's module (which imports MuJoCo) is loaded
    video = (args.command == "demo" and not getattr(args, "no_video", True)
             and not getattr(args, "symbols", False)) or bool(getattr(args, "video", None))
    if video and not getattr(args, "viewer", False):
        os.environ.setdefault("MUJOCO_GL", "egl")
    module_name, func_name = args.target.split(":")
    func = getattr(importlib.import_module(module_name), func_name)
    try:
        return int(func(args) or 0)
    except MimeticError as exc:
        print(f"mimetic: error: {exc}", file=sys.stderr)
        return 2


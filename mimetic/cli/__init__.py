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
import typing
from collections.abc import Sequence

from mimetic.cli.options import DURATION, ITER, PORT, SEED, STATES, number
from mimetic.cli.options import check_numbers as _check_numbers
from mimetic.cli.options import check_outputs as _check_outputs
from mimetic.errors import MimeticError
from mimetic.outputs import record_status
from mimetic.progress import set_quiet


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``mimetic: error: ...``, exit 2), as every other error."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"mimetic: error: {message} (see '{self.prog} --help')\n")


def _add_seed(p: argparse.ArgumentParser) -> None:
    number(p, "--seed", SEED, type=int, default=0, help="random seed, 0 <= N < 2**32 "
           "(default 0)")


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="replace existing files (or write "
                   "into a folder) that mimetic did not write; never an input, a symlink or "
                   "a device")


def _add_json(p: argparse.ArgumentParser, helptext: str = "write the results as JSON",
              *, inputs: tuple[str, ...] = ()) -> None:
    """``--json`` (checked before the work: :mod:`mimetic.cli.options`) and ``--force``."""
    p.add_argument("--json", dest="json_out", default=None, help=helptext)
    _add_force(p)
    p.set_defaults(outputs=(("json_out", "--json"),), inputs=inputs)


def add_fight_eval_options(p: argparse.ArgumentParser) -> None:
    """The options of ``mimetic eval fight`` beyond ``--data``/``--cv``."""
    p.add_argument("--subjects", nargs="+", metavar="S",
                   help="hold out only these subjects (default: every subject in turn)")
    number(p, "--max-per-subject", "max_per_subject", type=int, default=None,
           help="at most N strikes per held-out subject")
    p.add_argument("--clips", nargs="+", metavar="CLIP", default=None,
                   help="unlabelled clips (Bandai-Namco BVH) held out in turn: their strikes "
                        "are found from the clip's kinematics (implies --cross-dataset)")
    p.add_argument("--no-train-clips", action="store_true",
                   help="with --clips: train on --data only, not on the other clips' strikes")
    p.add_argument("--no-whole", action="store_true",
                   help="with --clips: strike episodes only, no whole-clip run")
    p.add_argument("--cross-dataset", action="store_true",
                   help="observe the person relative to their rest posture, 0.03 rad^2 HMM "
                        "variance floor (CROSS_DATASET; for people of other datasets)")
    p.add_argument("--save-model", metavar="DIR", default=None,
                   help="only train on every subject of --data (and the --clips' strikes) and "
                        "save the model folder (for `model: DIR` in a fight scenario; --force "
                        "replaces a model folder)")
    p.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override a number field of RealFightConfig (before/after runs), e.g. "
                        "rest_s=1 person_min_var=0.03")
    number(p, "--workers", "workers", type=int, default=None,
           help="run the held-out subjects as Ray tasks on a local Ray of N CPUs (default: "
                "one after the other in this process)")
    p.add_argument("--address", default=None,
                   help="run the held-out subjects as Ray tasks on this Ray cluster")


def build_parser() -> argparse.ArgumentParser:
    """Return the full argument parser (no heavy imports)."""
    parser = _Parser(
        prog="mimetic",
        description="Mimetic communication for humanoid robots (proto-symbol spaces, "
        "whole-body control, MuJoCo closed loop).",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bars (also: MIMETIC_QUIET=1)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    # -- demo ---------------------------------------------------------------------------
    p = sub.add_parser("demo", help="the main job: the virtual fight on the embedded "
                       "procedural default (no external data)")
    p.add_argument("--out", default="runs/demo", help="run folder to write (default runs/demo)")
    number(p, "--duration", DURATION, type=float, default=30.0,
           help="fight length [s] (default 30)")
    _add_force(p)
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
    p.add_argument("--overwrite", "--force", dest="overwrite", action="store_true",
                   help="replace an existing model folder (never anything else)")
    p.set_defaults(target="mimetic_scenarios.fight.session:train_main")

    # -- eval ---------------------------------------------------------------------------
    p_eval = sub.add_parser("eval", help="evaluations").add_subparsers(
        dest="eval_what", required=True, metavar="WHAT"
    )
    p = p_eval.add_parser("symbols", help="proto-symbol recognition accuracy on a dataset")
    p.add_argument("--data", required=True, help="dataset folder (one sub-folder per class, "
                   "or any folder/file the loaders read)")
    _add_json(p, inputs=("data",))
    p.set_defaults(status_outputs=("json_out",))
    p.add_argument("--cv", choices=["sequence", "subject"], default="sequence",
                   help="leave-one-sequence-out (default) or leave-one-subject-out")
    number(p, "--states", STATES, type=int, default=None, help="HMM states per symbol "
           "(default min(20, median sequence length // 3))")
    number(p, "--window-frames", "window_frames", type=int, default=6,
           help="window length [frames]")
    number(p, "--iter", ITER, type=int, default=None, help="Baum-Welch iterations (default 20)")
    p.add_argument("--no-cache", action="store_true",
                   help="retarget mocap data afresh (bypass $MIMETIC_CACHE)")
    p.add_argument("--roles", choices=["actor", "split", "both"], default=None,
                   help="SBU pairs: actors only (default), both persons with actor/reactor "
                   "in the label (split), or both under the class label")
    number(p, "--min-frames", "min_frames", type=int, default=None,
           help="mocap loaders: shortest labelled segment kept [frames] (default 6)")
    p.add_argument("--joint-order", choices=["sbu", "openni"], default=None,
                   help="Kinect .mat / text files (SBU pairs): joint order of the files "
                   "(default sbu)")
    p.add_argument("--perturb", default=None, metavar="NOISE[,WARP]",
                   help="perturb held-out sequences: joint noise std [rad] and random time "
                   "warp strength (e.g. 0.05,0.2)")
    _add_seed(p)
    p.set_defaults(target="mimetic.cli.commands:eval_symbols_main")

    # -- eval interaction (issue 12) ----------------------------------------------------
    p = p_eval.add_parser("interaction", help="meta-space recognition of two-person "
                          "interactions and the robot's generated replies, against baselines")
    p.set_defaults(status_outputs=("json_out",))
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
    number(p, "--workers", "workers", type=int, default=None,
           help="run the folds as Ray tasks on a local Ray of N CPUs (default: one after the "
                "other in this process; the same figures)")
    p.add_argument("--address", default=None,
                   help="run the folds as Ray tasks on this Ray cluster")
    _add_json(p, inputs=("data", "train", "test", "label_map"))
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
    add_fight_eval_options(p)
    _add_json(p, inputs=("data", "clips"))
    p.set_defaults(status_outputs=("json_out",))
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
    _add_json(p)
    p.set_defaults(target="mimetic_scenarios.check:main")

    # -- sweep (issue 8) ----------------------------------------------------------------
    p = sub.add_parser("sweep", help="grid or random search over controller YAML keys x "
                       "scenarios x seeds on Ray (local by default)")
    p.add_argument("sweep", help="sweep YAML")
    p.add_argument("--address", default=None,
                   help="join an existing Ray cluster (default: start a local Ray)")
    p.add_argument("--out", default=None, help="results folder (default runs/sweep-<name>)")
    number(p, "--workers", "workers", type=int, default=None,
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
    p.add_argument("--out", default=None, help="PNG to write (default "
                   "runs/space-<seed>/space.png, never the current folder)")
    _add_force(p)
    p.set_defaults(outputs=(("out", "--out"),), inputs=("space", "data", "stream"))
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
        _add_json(p, "write results as JSON")
        p.add_argument("--quick", action="store_true", help="fewer repetitions (smoke test)")
        p.set_defaults(target=target)

    # -- run ----------------------------------------------------------------------------
    p = sub.add_parser("run", help="run a scenario YAML in the MuJoCo closed loop")
    p.add_argument("scenario", help="scenario YAML (e.g. scenarios/stand.yaml) or its name")
    _add_seed(p)
    p.add_argument("--json", dest="json_out", default=None, help="also write metrics here")
    _add_force(p)
    p.add_argument("--video", default=None, help="render an MP4 offscreen (MUJOCO_GL=egl)")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's interactive viewer")
    p.add_argument("--out", default=None, help="run folder (default runs/<scenario>-<seed>)")
    number(p, "--duration", DURATION, type=float, default=None, help="override duration [s]")
    p.add_argument("--source", default=None,
                   help="imitate scenarios: person file (abs. or under $MIMETIC_DATA) or udp:PORT")
    number(p, "--connect-s", "mimetic_scenarios.schema:ImitateStreamSpec.connect_s",
           type=float, default=None, help="udp: sources: wait this long for the sender [s] "
           "(default imitate.stream.connect_s, else 10)")
    p.set_defaults(target="mimetic_scenarios.run_cli:main")

    # -- retarget -----------------------------------------------------------------------
    p = sub.add_parser("retarget", help="motion capture -> robot joint trajectory (placo IK)")
    p.add_argument("input", help="BVH, Kinect .mat, SBU raw text, PRECOG CSV or a pair list")
    p.add_argument("--out", required=True, help="output .npz (a folder for pair lists)")
    p.add_argument("--video", default=None, help="MP4 of the robot beside the person's ghost")
    number(p, "--person", "person", type=int, default=None,
           help="person (1 or 2) in SBU raw text")
    p.add_argument("--joint-order", choices=["sbu", "openni"], default=None,
                   help="Kinect .mat / text files: joint order of the file (default sbu)")
    number(p, "--rate", "rate", type=float, default=None,
           help="output rate [Hz] (default source)")
    _add_force(p)
    p.set_defaults(target="mimetic_robot.retarget_cli:main")

    # -- stream -------------------------------------------------------------------------
    p_stream = sub.add_parser("stream", help="live skeleton stream (UDP; loopback unless "
                              "signed with a shared key)").add_subparsers(
        dest="stream_what", required=True, metavar="WHAT"
    )
    key_help = ("file holding the shared stream key (default $MIMETIC_STREAM_KEY_FILE, or the "
                "key in $MIMETIC_STREAM_KEY; never on the command line); with a key every "
                "packet is signed / must be signed")
    p = p_stream.add_parser("serve", help="replay a recording in real time as UDP packets")
    p.add_argument("file", help="motion file to replay")
    number(p, "--rate", "rate", type=float, default=None,
           help="frame rate [Hz] (default source)")
    number(p, "--port", "send_port", type=int, default=47800, help="destination UDP port")
    p.add_argument("--host", default="127.0.0.1",
                   help="destination host (default 127.0.0.1; another needs a key or --insecure)")
    p.add_argument("--loop", action="store_true", help="replay forever")
    p.add_argument("--key-file", default=None, help=key_help)
    p.add_argument("--insecure", "--allow-non-loopback", dest="insecure", action="store_true",
                   help="send unsigned packets to a host that is not loopback")
    p.set_defaults(target="mimetic.stream.cli:serve_main")
    p = p_stream.add_parser("receive", help="receive a stream and print its counters")
    number(p, "--port", PORT, type=int, default=47800, help="UDP port to listen on")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default "
                   "127.0.0.1; another, e.g. 0.0.0.0, needs a key or --insecure)")
    number(p, "--seconds", "seconds", type=float, default=10.0,
           help="how long to listen [s]")
    p.add_argument("--until-bye", action="store_true", help="stop early when a BYE arrives")
    p.add_argument("--key-file", default=None, help=key_help)
    p.add_argument("--insecure", action="store_true",
                   help="listen on a network address without a key (anyone there can send)")
    p.add_argument("--max-age", type=float, default=None, help="with a key: reject packets "
                   "whose send time is further than this from this clock [s] (default 10)")
    p.set_defaults(target="mimetic.stream.cli:receive_main")
    p = p_stream.add_parser("keygen", help="write a new random shared key file (mode 0600)")
    p.add_argument("--out", required=True, help="key file to create (never overwritten)")
    p.set_defaults(target="mimetic.stream.cli:keygen_main")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mimetic`` console script.

    Exit codes: 0 done, 1 the command's own verdict (e.g. a broken expectation), 2 bad input
    (one line ``mimetic: error: ...``: a :class:`~mimetic.errors.MimeticError`, a bad option,
    an output that may not be written, an OS error such as a full disk), 130 Ctrl-C (one line
    ``mimetic: interrupted``). ``-v`` shows the traceback of an OS error.
    """
    args = None
    try:
        args = build_parser().parse_args(argv)
        logging.basicConfig(
            level=logging.WARNING - 10 * min(args.verbose, 2),
            format="%(levelname)s %(name)s: %(message)s",
        )
        if args.quiet:
            set_quiet()
        # MuJoCo picks its OpenGL platform when it is first imported: an offscreen video needs
        # MUJOCO_GL before the command's module (or a range check's) imports MuJoCo
        video = (args.command == "demo" and not getattr(args, "no_video", True)
                 and not getattr(args, "symbols", False)) or bool(getattr(args, "video", None))
        if video and not getattr(args, "viewer", False):
            os.environ.setdefault("MUJOCO_GL", "egl")
        # numbers and outputs are checked before the (slow) command module is imported
        _check_numbers(args)
        _check_outputs(args)
        module_name, func_name = args.target.split(":")
        func = getattr(importlib.import_module(module_name), func_name)
        status = [getattr(args, d, None) for d in getattr(args, "status_outputs", ())]
        with record_status(status, {"command": f"mimetic {_command_name(args)}"}):
            return int(func(args) or 0)
    except MimeticError as exc:
        print(f"mimetic: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # on a terminal, end the line of a progress bar (and the "^C") first
        print(("\n" if sys.stderr.isatty() else "") + "mimetic: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        if args is not None and args.verbose:
            raise
        print(f"mimetic: error: {exc}", file=sys.stderr)
        return 2


def _command_name(args: argparse.Namespace) -> str:
    """``eval symbols``, ``run``, ...: the sub-command words of ``args``."""
    words = [args.command]
    for key in ("eval_what", "plot_what", "bench_what", "stream_what"):
        if getattr(args, key, None):
            words.append(getattr(args, key))
    return " ".join(words)

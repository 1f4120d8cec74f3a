"""``mimetic stream serve`` and ``mimetic stream receive``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TextIO

from mimetic.errors import DataNotFoundError
from mimetic.mocap.registry import load_motion
from mimetic.stream.packets import frame_packet_size
from mimetic.stream.receiver import StreamReceiver
from mimetic.stream.sender import MotionLike, StreamSender
from mimetic.stream.skeleton_npz import is_skeleton_npz, load_skeleton_npz


def load_stream_motion(path: str | Path) -> MotionLike:
    """Load a motion to replay: a skeleton ``.npz`` of this package, else ``load_motion``.

    Raises:
        DataNotFoundError: the file does not exist.
        DataFormatError: no loader reads it.
    """
    p = Path(path)
    if not p.exists():
        raise DataNotFoundError(f"{p}: no such file")
    if is_skeleton_npz(p):
        return load_skeleton_npz(p)
    motion = load_motion(p)
    if isinstance(motion, list | tuple):  # multi-person recordings: stream every person
        return motion  # type: ignore[return-value]
    return motion


def _print(out: TextIO, msg: str) -> None:
    out.write(msg + "\n")
    out.flush()


def serve_main(args: argparse.Namespace, *, out: TextIO | None = None) -> int:
    """Replay ``args.file`` in real time to ``args.host:args.port`` (UDP)."""
    out = sys.stdout if out is None else out
    motion = load_stream_motion(args.file)
    sender = StreamSender(
        motion, port=args.port, host=args.host, rate=args.rate, loop=args.loop,
        allow_non_loopback=getattr(args, "allow_non_loopback", False),
    )
    p0 = sender.persons[0]
    _print(out, (
        f"serving {args.file}: {len(sender.persons)} person(s), {p0.n_joints} joints, "
        f"{sender.n_frames} frames at {sender.fps:g} Hz -> udp://{args.host}:{args.port} "
        f"at {sender.rate:g} Hz, session {sender.session:#010x}"
        f"{', looping' if args.loop else ''}; {frame_packet_size(p0.n_joints)} bytes a frame"
    ))
    next_report = [0.0]

    def on_frame(k: int, index: int, lateness: float) -> None:
        t = k / sender.rate
        if t >= next_report[0]:
            s = sender.summary
            _print(out, f"t={t:7.2f} s  seq={(s.next_seq - 1) & 0xFFFFFFFF:>8d}  "
                   f"frame={index:>6d}  pass={s.passes}  late={s.late_frames}  "
                   f"max_late={s.max_lateness_s * 1e3:.1f} ms")
            next_report[0] += 1.0

    code = 0
    with sender:
        try:
            summary = sender.run(on_frame=on_frame)
        except KeyboardInterrupt:
            summary = sender.summary
            code = 130
    errors = getattr(sender.transport, "send_errors", 0)
    _print(out, (
        f"sent {summary.frames_sent} frames ({summary.packets_sent} packets, "
        f"{summary.bytes_sent} bytes, {summary.hellos_sent} HELLO, {summary.byes_sent} BYE) "
        f"in {summary.duration_s:.2f} s; late frames {summary.late_frames}, max lateness "
        f"{summary.max_lateness_s * 1e3:.1f} ms, send errors {errors}"
    ))
    _print(out, json.dumps({"summary": summary.as_dict(), "send_errors": errors}))
    return code


def _counters_line(st: dict, t: float) -> str:
    lat = st["latency_ms"]
    med = "-" if lat["median"] is None else f"{lat['median']:.2f}"
    return (f"t={t:6.1f} s  accepted={st['frames_accepted']}  lost={st['lost']}  "
            f"dup={st['duplicates']}  stale={st['reordered_stale']}  "
            f"rejected={st['rejected_total']}  restarts={st['restarts']}  latency_med={med} ms")


def receive_main(args: argparse.Namespace, *, out: TextIO | None = None) -> int:
    """Listen on ``127.0.0.1:args.port`` for ``args.seconds`` s; print counters and JSON."""
    out = sys.stdout if out is None else out
    until_bye = bool(getattr(args, "until_bye", False))
    with StreamReceiver(args.port) as rx:
        _print(out, f"listening on udp://{rx.host}:{rx.port} for {args.seconds:g} s"
               f"{' (or until BYE)' if until_bye else ''}")
        start = time.monotonic()
        next_report = start + 1.0
        try:
            while True:
                now = time.monotonic()
                if now - start >= args.seconds or (until_bye and rx.ended()):
                    break
                time.sleep(min(0.05, max(0.0, next_report - now)))
                if time.monotonic() >= next_report:
                    _print(out, _counters_line(rx.stats(), time.monotonic() - start))
                    next_report += 1.0
        except KeyboardInterrupt:
            pass
        elapsed = time.monotonic() - start
    st = rx.stats()
    st["seconds"] = elapsed
    _print(out, _counters_line(st, elapsed))
    _print(out, json.dumps(st))
    return 0

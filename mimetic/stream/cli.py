"""``mimetic stream serve``, ``mimetic stream receive`` and ``mimetic stream keygen``.

``--seconds`` and ``--max-age`` are range-checked here too (:func:`mimetic.config.check_value`:
one ``mimetic: error: option --seconds: ...`` line and exit 2; the command line checks the
numbers first, :mod:`mimetic.cli.options`), so a listen never runs forever. The key comes from
``--key-file`` or the environment (:func:`mimetic.stream.auth.load_key`), never from the
command line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from mimetic.config import check_value, spec
from mimetic.errors import DataNotFoundError
from mimetic.mocap.registry import load_motion
from mimetic.stream.auth import KEY_FILE_ENV, load_key, write_new_key
from mimetic.stream.packets import frame_packet_size
from mimetic.stream.receiver import StreamReceiver
from mimetic.stream.sender import MotionLike, StreamSender
from mimetic.stream.skeleton_npz import is_skeleton_npz, load_skeleton_npz

#: ranges of ``--seconds`` (as in :data:`mimetic.cli.options.RANGES`) and ``--max-age``
SECONDS = spec(gt=0.0, hi=86400.0, unit="s")
MAX_AGE = spec(gt=0.0, hi=3600.0, unit="s")


def _option(args: argparse.Namespace, name: str, tp: type, meta: dict[str, Any]) -> Any:
    value = getattr(args, name, None)
    if value is None:
        return None
    return check_value(value, tp, meta, "--" + name.replace("_", "-"))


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
    port = args.port
    key = load_key(getattr(args, "key_file", None))
    motion = load_stream_motion(args.file)
    sender = StreamSender(
        motion, port=port, host=args.host, rate=args.rate, loop=args.loop, key=key,
        insecure=getattr(args, "insecure", False),
    )
    p0 = sender.persons[0]
    _print(out, (
        f"serving {args.file}: {len(sender.persons)} person(s), {p0.n_joints} joints, "
        f"{sender.n_frames} frames at {sender.fps:g} Hz -> udp://{args.host}:{port} "
        f"at {sender.rate:g} Hz, session {sender.session:#010x}"
        f"{', looping' if args.loop else ''}; "
        f"{frame_packet_size(p0.n_joints, signed=key is not None)} bytes a frame, "
        f"{'signed (HMAC-SHA256)' if key is not None else 'unsigned'}"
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
    rej = st["rejected"]
    auth = (f"  unsigned={rej.get('unsigned', 0)}  bad_sig={rej.get('bad_signature', 0)}  "
            f"replayed={rej.get('replayed', 0)}  clock_skew={rej.get('clock_skew', 0)}"
            if st["signed"] else f"  no_key={rej.get('no_key', 0)}")
    return (f"t={t:6.1f} s  accepted={st['frames_accepted']}  lost={st['lost']}  "
            f"dup={st['duplicates']}  stale={st['reordered_stale']}  "
            f"rejected={st['rejected_total']}{auth}  restarts={st['restarts']}  "
            f"latency_med={med} ms")


def receive_main(args: argparse.Namespace, *, out: TextIO | None = None) -> int:
    """Listen on ``args.host:args.port`` for ``args.seconds`` s; print counters and JSON."""
    out = sys.stdout if out is None else out
    until_bye = bool(getattr(args, "until_bye", False))
    seconds = _option(args, "seconds", float, SECONDS)
    port = args.port
    max_age = _option(args, "max_age", float, MAX_AGE)
    key = load_key(getattr(args, "key_file", None))
    extra = {} if max_age is None else {"max_age_s": max_age}
    with StreamReceiver(port, host=getattr(args, "host", "127.0.0.1"), key=key,
                        insecure=getattr(args, "insecure", False), **extra) as rx:
        _print(out, f"listening on udp://{rx.host}:{rx.port} for {seconds:g} s"
               f"{' (or until BYE)' if until_bye else ''}, "
               f"{'signed packets only' if key is not None else 'unsigned packets'}")
        start = time.monotonic()
        next_report = start + 1.0
        try:
            while True:
                now = time.monotonic()
                if now - start >= seconds or (until_bye and rx.ended()):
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


def keygen_main(args: argparse.Namespace, *, out: TextIO | None = None) -> int:
    """Write a new random stream key to ``args.out`` (mode 0600, never over a file)."""
    out = sys.stdout if out is None else out
    path = write_new_key(args.out)
    _print(out, f"wrote a new 256-bit stream key to {path}; copy it to the sender's and the "
           f"receiver's machines and give both --key-file {path} (or {KEY_FILE_ENV}={path})")
    return 0

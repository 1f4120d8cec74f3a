"""Shared-key signing of the ``MMSK`` stream: keys, tags, who may bind where, replay checks.

Bound to a network address (a motion-capture room), a receiver would take frames from anyone
on that network, and those frames move the robot. So a sender and a receiver that share a
key sign and verify every packet (version 2 of the wire format, :mod:`mimetic.stream.packets`:
an HMAC-SHA256 tag over the whole packet):

- :func:`load_key` reads the key from ``--key-file``, else from the file named by
  ``$MIMETIC_STREAM_KEY_FILE``, else from ``$MIMETIC_STREAM_KEY`` (the key itself); never from
  the command line (it would show in ``ps`` and in the shell history). A key is at least
  :data:`MIN_KEY_BYTES` bytes; surrounding whitespace is not part of it; a key file must not be
  readable by other users. :func:`write_new_key` makes a random one.
- :func:`sign` / :func:`verify` compute and check the tag.
- :func:`check_peer` refuses a non-loopback address without a key unless ``insecure``.
- :class:`ReplayGuard` is the receiver's session and freshness bookkeeping for signed
  packets (the per-sequence-number part is :class:`~mimetic.stream.tracking.SequenceTracker`).
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import os
import secrets
import stat
from collections.abc import Container, Mapping
from pathlib import Path

from mimetic.errors import ConfigError, DataNotFoundError
from mimetic.stream.packets import TAG_SIZE, Header, PacketType, RejectReason

KEY_ENV = "MIMETIC_STREAM_KEY"
KEY_FILE_ENV = "MIMETIC_STREAM_KEY_FILE"
MIN_KEY_BYTES = 16
MAX_KEY_BYTES = 4096
DEFAULT_MAX_AGE_S = 10.0
"""A signed packet whose ``send_time`` is further than this from the receiver's clock [s] is
rejected (``clock_skew``): the sender's and receiver's clocks must agree this well."""

KEYGEN_HINT = "make one with: mimetic stream keygen --out FILE"
KEY_HINT = (f"--key-file FILE, ${KEY_FILE_ENV}=FILE or ${KEY_ENV}=KEY, the same on the sender "
            "and the receiver")


def _check_key(raw: bytes, where: str) -> bytes:
    key = raw.strip()
    if len(key) < MIN_KEY_BYTES:
        raise ConfigError(f"stream key of {len(key)} bytes is too short: at least "
                          f"{MIN_KEY_BYTES} bytes are needed ({KEYGEN_HINT})", field=where)
    return key


def read_key_file(path: str | Path) -> bytes:
    """The key stored in ``path`` (whitespace around it stripped).

    Raises:
        DataNotFoundError: no such file.
        ConfigError: not a regular file, readable or writable by other users (chmod 600),
            larger than :data:`MAX_KEY_BYTES`, or a key shorter than :data:`MIN_KEY_BYTES`.
    """
    p = Path(path).expanduser()
    try:
        st = p.stat()
    except FileNotFoundError:
        raise DataNotFoundError(f"{p}: no such key file") from None
    except OSError as exc:
        raise ConfigError(f"cannot read key file: {exc.strerror}", path=p) from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError("key file is not a regular file", path=p)
    if os.name == "posix" and st.st_mode & 0o077:
        raise ConfigError(f"key file is accessible by other users (mode "
                          f"{stat.S_IMODE(st.st_mode):04o}): run chmod 600 {p}", path=p)
    if st.st_size > MAX_KEY_BYTES:
        raise ConfigError(f"key file of {st.st_size} bytes: a key is at most {MAX_KEY_BYTES} "
                          "bytes (is this the right file?)", path=p)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read key file: {exc.strerror}", path=p) from None
    return _check_key(raw, str(p))


def load_key(key_file: str | Path | None = None, *,
             environ: Mapping[str, str] | None = None) -> bytes | None:
    """The shared stream key: ``key_file``, else ``$MIMETIC_STREAM_KEY_FILE``, else
    ``$MIMETIC_STREAM_KEY``; None when none is set (an empty variable counts as unset).

    Raises:
        ConfigError: both variables are set, or the key is unusable (:func:`read_key_file`).
        DataNotFoundError: the key file does not exist.
    """
    env = os.environ if environ is None else environ
    if key_file is not None:
        return read_key_file(key_file)
    file_var, key_var = env.get(KEY_FILE_ENV, ""), env.get(KEY_ENV, "")
    if file_var and key_var:
        raise ConfigError(f"both ${KEY_FILE_ENV} and ${KEY_ENV} are set: set only one",
                          field=KEY_ENV)
    if file_var:
        return read_key_file(file_var)
    if key_var:
        return _check_key(key_var.encode("utf-8"), f"${KEY_ENV}")
    return None


def write_new_key(path: str | Path) -> Path:
    """Write a new random key (256 bits as 64 hex digits) to a new file of mode 0600.

    Raises:
        ConfigError: the file exists (never overwritten) or cannot be created.
    """
    p = Path(path).expanduser()
    try:
        fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise ConfigError("exists: a key file is never overwritten (remove it first)",
                          path=p) from None
    except OSError as exc:
        raise ConfigError(f"cannot create key file: {exc.strerror}", path=p) from None
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(secrets.token_hex(32) + "\n")
    return p


def sign(data: bytes, key: bytes) -> bytes:
    """HMAC-SHA256 tag (:data:`~mimetic.stream.packets.TAG_SIZE` bytes) of ``data``."""
    return hmac.new(key, data, hashlib.sha256).digest()


def verify(data: bytes, tag: bytes, key: bytes) -> bool:
    """True if ``tag`` is the HMAC-SHA256 of ``data`` under ``key`` (constant time)."""
    return len(tag) == TAG_SIZE and hmac.compare_digest(sign(data, key), tag)


def is_loopback(addr: str) -> bool:
    """True for an IPv4 loopback address (127.0.0.0/8)."""
    return ipaddress.ip_address(addr).is_loopback


def check_peer(addr: str, host: str, port: int, *, key: bytes | None, insecure: bool,
               role: str, remedy: str = "") -> None:
    """Refuse a non-loopback ``addr`` without a key unless ``insecure``.

    Args:
        addr: the resolved IPv4 address; host: as the user gave it; port: UDP port.
        role: ``"listen"`` (a receiver binding) or ``"send"`` (a sender's destination).
        remedy: what to do, the end of the message (default: set a key or --insecure).

    Raises:
        ConfigError: naming the address, the risk and the two ways out.
    """
    if key is not None or insecure or is_loopback(addr):
        return
    what = (f"listen on udp://{addr}:{port} ({host!r})" if role == "listen"
            else f"send unsigned packets to udp://{addr}:{port} ({host!r})")
    raise ConfigError(
        f"refusing to {what} without a stream key: it is not a loopback address, so anyone "
        "on that network could send frames that move the robot; "
        + (remedy or f"set a key ({KEY_HINT}), or pass --insecure to accept that"),
        field="host")


class ReplayGuard:
    """Which signed packets of which session a receiver with a key still accepts.

    Rules (all in addition to a valid tag; a FRAME's sequence number is checked by the
    receiver's :class:`~mimetic.stream.tracking.SequenceTracker`):

    - ``|receive wall time - send_time| <= max_age_s``, else ``clock_skew`` (an old capture
      replayed to a receiver that just started, or clocks that disagree);
    - a packet of a session other than the current one is accepted (a sender restart) only
      if its ``send_time`` is later than every packet accepted of the current session and
      the session was not retired before, else ``replayed``;
    - a HELLO or BYE of the current session must be later (``send_time``) than the last one
      accepted of the same type and person, else ``replayed``.

    Args:
        max_age_s: freshness bound [s] (> 0).
    """

    def __init__(self, max_age_s: float = DEFAULT_MAX_AGE_S) -> None:
        if not 0 < max_age_s < float("inf"):
            raise ConfigError(f"max_age_s must be a finite number > 0 s, got {max_age_s}",
                              field="max_age_s")
        self.max_age_s = float(max_age_s)
        self.newest_send: float | None = None  # newest send_time of the current session
        self._control: dict[tuple[int, int], float] = {}  # (type, person) -> newest send_time

    def check(self, header: Header, *, current: int | None, retired: Container[int],
              wall: float) -> RejectReason | None:
        """The reject reason of a verified packet with ``header``, or None if it may be
        applied (``current``: the receiver's session; ``retired``: sessions it left)."""
        h = header
        if abs(wall - h.send_time) > self.max_age_s:
            return RejectReason.CLOCK_SKEW
        if h.session != current:
            if h.session in retired:
                return RejectReason.REPLAYED
            if self.newest_send is not None and h.send_time <= self.newest_send:
                return RejectReason.REPLAYED
        elif h.ptype is not PacketType.FRAME:
            last = self._control.get((h.ptype, h.person))
            if last is not None and h.send_time <= last:
                return RejectReason.REPLAYED
        return None

    def new_session(self) -> None:
        """The receiver switched to a new session: forget the old one's times."""
        self.newest_send = None
        self._control.clear()

    def accepted(self, header: Header) -> None:
        """Record a packet applied to the current session."""
        t = header.send_time
        if self.newest_send is None or t > self.newest_send:
            self.newest_send = t
        if header.ptype is not PacketType.FRAME:
            self._control[(header.ptype, header.person)] = t

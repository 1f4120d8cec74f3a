"""Where the sender's datagrams go: the :class:`Transport` interface and UDP on loopback.

:func:`resolve_host` refuses non-loopback addresses unless asked (the sender and the receiver
allow them with a key or ``insecure``, :func:`mimetic.stream.auth.check_peer`);
:class:`UdpTransport` sends each datagram to one ``(host, port)``.
"""

from __future__ import annotations

import ipaddress
import logging
import socket
from typing import Protocol

from mimetic.errors import ConfigError

log = logging.getLogger(__name__)

DEFAULT_PORT = 47800


class Transport(Protocol):
    """Something that puts one datagram on the wire."""

    def send(self, data: bytes) -> None: ...

    def close(self) -> None: ...


def resolve_host(host: str, *, allow_non_loopback: bool = False) -> str:
    """Resolve ``host`` to an IPv4 address, refusing non-loopback addresses.

    Raises:
        ConfigError: unknown host, or not loopback and ``allow_non_loopback`` is False.
    """
    try:
        infos = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise ConfigError(f"cannot resolve host {host!r}: {exc}", field="host") from None
    addr = infos[0][4][0]
    if not ipaddress.ip_address(addr).is_loopback and not allow_non_loopback:
        raise ConfigError(
            f"host {host!r} ({addr}) is not a loopback address (use 127.0.0.1, or set a "
            "stream key or pass --insecure on purpose)",
            field="host",
        )
    return addr


class UdpTransport:
    """Unconnected UDP socket sending to ``(host, port)``.

    Args:
        host: destination (loopback unless ``allow_non_loopback``).
        port: destination UDP port.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, *,
                 allow_non_loopback: bool = False) -> None:
        if not 1 <= port <= 65535:
            raise ConfigError(f"port must be 1..65535, got {port}", field="port")
        self.address = (resolve_host(host, allow_non_loopback=allow_non_loopback), port)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.send_errors = 0

    def send(self, data: bytes) -> None:
        """Send one datagram (an OS error is counted in ``send_errors``, not raised)."""
        try:
            self._sock.sendto(data, self.address)
        except OSError as exc:  # e.g. ENOBUFS; UDP is best effort
            self.send_errors += 1
            log.debug("send failed: %s", exc)

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()

"""What listens where, as ``ss -ltn`` shows it (free ports to bind are conftest's :func:`free_ports`)."""

from __future__ import annotations

import socket

LOOPBACK = {"127.0.0.1", "[::1]"}


def listening(port: int) -> set[str]:
    """The local addresses TCP sockets listen on at ``port``, as ``ss -ltn`` shows them (``127.0.0.1``,
    ``0.0.0.0``, ``[::1]``, ``[::]``), read from /proc/net/tcp and tcp6."""
    found = set()
    for name, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            with open(name) as table:
                rows = table.read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            host, hexport = local.rsplit(":", 1)
            if state == "0A" and int(hexport, 16) == port:
                found.add(_address(host, width))
    return found


def _address(hexed: str, width: int) -> str:
    raw = bytes.fromhex(hexed)
    if width == 8:
        return ".".join(str(b) for b in raw[::-1])
    words = [raw[i:i + 4][::-1] for i in range(0, 16, 4)]
    return f"[{socket.inet_ntop(socket.AF_INET6, b''.join(words))}]"

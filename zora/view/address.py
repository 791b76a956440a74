"""Whether the GUI can serve on a host and port, checked before any work starts.

viser, given an address this machine does not have, waits forever, and given a busy
port, quietly takes the next one; so the address is tried here first and a failure is
one line that says what is wrong.
"""

from __future__ import annotations

import errno
import socket


class AddressError(OSError):
    """The GUI cannot serve on the address asked for."""


def check_address(host: str, port: int, next_free: bool = False) -> None:
    """Raise ``AddressError`` unless a server can listen on ``host``:``port``.

    A busy port is an error unless ``next_free`` (the server then takes the next free
    one); port 0 means any free port.
    """
    if not 0 <= port <= 65535:
        raise AddressError(f"--port {port}: a TCP port is 0..65535")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror:
        raise AddressError(f"--host {host}: not a known host name or address") from None
    family, _, _, _, address = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRNOTAVAIL:
                raise AddressError(f"--host {host}: not an address of this machine (give "
                                   f"127.0.0.1, or one of its network addresses)") from None
            if exc.errno == errno.EADDRINUSE:
                if next_free:
                    return
                raise AddressError(f"--port {port}: already in use on {host} (another "
                                   f"zora view?); give another --port, --port 0 for any "
                                   f"free one, or --next-free-port") from None
            if exc.errno == errno.EACCES:
                raise AddressError(f"--port {port}: needs more rights on {host} (ports "
                                   f"under 1024 are for the system); give a port of 1024 "
                                   f"or more") from None
            raise AddressError(f"cannot serve on {host}:{port}: "
                               f"{exc.strerror or exc}") from None

"""Local TCP ports for the viewer: is a port free on this machine, and a free one when it is not."""

from __future__ import annotations

import socket

__all__ = ["free_port", "port_is_free"]


def port_is_free(port: int, host: str = "127.0.0.1") -> bool:
    """Whether a server could listen on ``host:port`` now (nothing else is bound to it).

    Parameters
    ----------
    port : int
        TCP port, 1-65535.
    host : str
        The interface to try; a server on all interfaces (0.0.0.0) occupies 127.0.0.1 too.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def free_port(host: str = "127.0.0.1") -> int:
    """A port the system reports free on ``host`` (it may be taken again before it is used; the viewer then says so)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])

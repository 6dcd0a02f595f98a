"""A Dask scheduler reached with bounded waits: the address checked, the scheduler's handshake probed, workers awaited.

``distributed.Client`` trusts whatever answers on an address: on a dashboard's HTTP port it waits for good, an HTTP
answer is read as a frame of exabytes, a ``tls://`` or ``ucx://`` address without their configuration ends in a
traceback. So before a client is made, :func:`probe` opens a plain TCP connection and reads the first frame: a
Dask scheduler sends its handshake (a small msgpack map with ``python`` and ``pickle-protocol``) as soon as it
accepts a connection, and anything else — silence, a banner, an HTTP answer, a closed connection — is refused
within :data:`CONNECT_S` seconds with one line. A scheduler without workers is reported after
:data:`WORKERS_WAIT_S` seconds. While the client lives, distributed's own log lines are held back: the study
reports a lost scheduler or lost workers itself, in one line.
"""

from __future__ import annotations

import logging
import socket
import struct

from . import StudyError

__all__ = ["CONNECT_S", "DEFAULT_PORT", "GONE_S", "WORKERS_WAIT_S", "ClusterError", "connect", "gone", "parse_address",
           "probe"]

CONNECT_S = 10.0  #: seconds for the TCP connection, and again for the scheduler's handshake
WORKERS_WAIT_S = 10.0  #: seconds a scheduler without workers is given to get one
DEFAULT_PORT = 8786  #: Dask's scheduler port when an address names none
#: seconds :func:`gone` waits for a refusal: a live host refuses a closed port at once, a dead one stays silent
GONE_S = 0.5
IN_PROCESS = "inproc"  #: the scheme of a cluster inside this process (Python use: ``LocalCluster(processes=False)``)
_MAX_HANDSHAKE = 1 << 16  # a scheduler's handshake is about 60 bytes; a length beyond this is not one
_LOGGERS = ("distributed", "tornado", "asyncio")


class ClusterError(StudyError):
    """The scheduler cannot be reached, is not a Dask scheduler, has no workers, or was lost mid-study."""


def parse_address(address: str) -> tuple[str, int]:
    """(host, port) of ``tcp://HOST:PORT`` (or ``HOST:PORT``, ``HOST``; IPv6 hosts in brackets).

    Raises
    ------
    ClusterError
        Another scheme (``tls``, ``ucx``, ``ws``, ``inproc``, ``http``) or a malformed address.
    """
    text = str(address).strip()
    scheme, rest = _scheme(text)
    if scheme != "tcp":
        why = {"tls": "a TLS scheduler needs certificates, which this command does not take",
               "ucx": "UCX needs a communication backend this installation does not have"}.get(
            scheme, "Dask schedulers listen on tcp://")
        raise ClusterError(f"--scheduler {address}: the {scheme}:// scheme is not supported ({why}); "
                           f"give the scheduler's tcp://HOST:PORT address")
    rest = rest.rstrip("/")
    if rest.startswith("["):
        host, closed, tail = rest[1:].partition("]")
        host = host if closed else ""
        port_text = tail.removeprefix(":") if tail.startswith(":") else ("" if not tail else None)
    else:
        host, _, port_text = rest.rpartition(":") if ":" in rest else (rest, "", "")
    if not host or port_text is None or "/" in rest or (port_text and not port_text.isdigit()):
        raise ClusterError(f"--scheduler {address}: expected tcp://HOST:PORT (e.g. tcp://127.0.0.1:{DEFAULT_PORT})")
    port = int(port_text) if port_text else DEFAULT_PORT
    if not 0 < port < 65536:
        raise ClusterError(f"--scheduler {address}: port {port} is not from 1 to 65535")
    return host, port


def _scheme(address: str) -> tuple[str, str]:
    scheme, sep, rest = str(address).strip().partition("://")
    return (scheme, rest) if sep else ("tcp", scheme)


def _read(sock: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def probe(address: str, timeout: float | None = None) -> None:
    """Refuse ``address`` unless a Dask scheduler answers there: connect, read its handshake frame, close.

    Raises
    ------
    ClusterError
        Within about 2 × ``timeout`` (default :data:`CONNECT_S`) seconds whatever listens there (or nothing), with
        one line.
    """
    timeout = CONNECT_S if timeout is None else timeout
    host, port = parse_address(address)
    where = f"--scheduler {address}"
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except socket.gaierror as exc:
        raise ClusterError(f"{where}: cannot resolve the host {host!r} ({exc.strerror or exc})") from None
    except ConnectionRefusedError:
        raise ClusterError(f"{where}: nothing listens on {host}:{port} (connection refused); "
                           "is the scheduler running?") from None
    except (socket.timeout, TimeoutError):
        raise ClusterError(f"{where}: no answer from {host}:{port} within {timeout:g} s") from None
    except OSError as exc:
        raise ClusterError(f"{where}: cannot connect to {host}:{port} ({exc.strerror or exc})") from None
    with sock:
        sock.settimeout(timeout)
        try:
            head = _read(sock, 8)
            size = struct.unpack("<Q", head)[0] if len(head) == 8 else 0
            body = _read(sock, size) if 0 < size <= _MAX_HANDSHAKE else b""
        except (socket.timeout, TimeoutError):
            raise ClusterError(f"{where}: {host}:{port} accepts connections but sends no Dask handshake within "
                               f"{timeout:g} s (a dashboard or another service? a scheduler listens on "
                               f"{DEFAULT_PORT} unless told otherwise)") from None
        except OSError as exc:
            raise ClusterError(f"{where}: {host}:{port} broke the connection ({exc.strerror or exc})") from None
    if not head:
        raise ClusterError(f"{where}: {host}:{port} closed the connection without a Dask handshake")
    if not (b"pickle-protocol" in body and b"python" in body):
        shown = head.decode("latin-1").encode("unicode_escape").decode("ascii")
        raise ClusterError(f"{where}: {host}:{port} answers, but not as a Dask scheduler (its answer begins "
                           f"'{shown}')")


def gone(address: str, timeout: float = GONE_S) -> bool:
    """Whether the host of ``address`` refuses a TCP connection to its port: nothing listens there any more (the
    scheduler process has ended). False for anything else — an answer, silence (a host that is down sends no
    refusal: the client's own timeout finds that), an address this module cannot probe (``inproc``).
    """
    try:
        host, port = parse_address(address)
        socket.create_connection((host, port), timeout=timeout).close()
    except ConnectionRefusedError:
        return True
    except (ClusterError, OSError):
        return False
    return False


class _Quiet:
    """Holds back the log lines of distributed (and its event loop) while a client lives; restores them after."""

    def __init__(self):
        names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] in _LOGGERS] + list(_LOGGERS)
        self._levels = {name: logging.getLogger(name).level for name in dict.fromkeys(names)}
        for name in self._levels:  # distributed sets levels on its child loggers too: hold each back
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)

    def restore(self) -> None:
        for name, level in self._levels.items():
            logging.getLogger(name).setLevel(level)


def connect(address: str):
    """``(client, quiet)``: a ``distributed.Client`` on ``address`` with at least one worker, and the log hold
    to :meth:`_Quiet.restore` when the client is closed.

    Raises
    ------
    ClusterError
        The address is refused by :func:`probe`, the client cannot connect, or no worker joins within
        :data:`WORKERS_WAIT_S` seconds.
    """
    if _scheme(address)[0] != IN_PROCESS:  # an in-process cluster (LocalCluster(processes=False)) needs no probe
        probe(address)
    from distributed import Client

    quiet = _Quiet()
    client = None
    try:
        client = Client(address, timeout=f"{CONNECT_S:g}s", set_as_default=False)
        try:
            client.wait_for_workers(1, timeout=WORKERS_WAIT_S)
        except (TimeoutError, OSError):
            raise ClusterError(f"--scheduler {address}: the scheduler has no workers (waited {WORKERS_WAIT_S:g} s); "
                               f"start some with `dask worker {address}`") from None
        return client, quiet
    except ClusterError:
        close(client, quiet)
        raise
    except Exception as exc:  # whatever distributed raises on a connection it cannot make
        close(client, quiet)
        first = str(exc).splitlines()[0] if str(exc) else "no answer"
        raise ClusterError(f"--scheduler {address}: cannot connect ({type(exc).__name__}: {first})") from None


def close(client, quiet: _Quiet | None) -> None:
    """Close ``client`` within a few seconds whatever state its scheduler is in, then restore the log levels."""
    try:
        if client is not None:
            client.close(timeout=2)
    except Exception:  # a lost scheduler: the client is closed as far as it can be  # noqa: S110
        pass
    finally:
        if quiet is not None:
            quiet.restore()

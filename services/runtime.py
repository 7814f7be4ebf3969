"""What every service process shares: bus arguments, its session and liveliness token, shutdown."""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import faulthandler
import fcntl
import logging
import os
import signal
import socket
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import NoReturn

import zenoh

from services.bus.config import BusConfig, Credentials
from services.bus.watch import RouterWatch
from services.logs import add_log_arguments
from shared import keys
from shared.errors import InvalidInput
from shared.limits import Limits, limits_from

log = logging.getLogger("prefleet")
PARENT_ENV = "PREFLEET_PARENT_PID"  # set by the launcher: the process that started this one
PR_SET_PDEATHSIG = 1  # linux/prctl.h
STOP_GRACE_S = 10.0  # a process still stopping this long after SIGTERM (or its parent's death) exits at once
BACKSTOP_S = 3.0  # and one whose interpreter lock is held then, this much later (faulthandler, exit code 1)


def add_bus_arguments(p: argparse.ArgumentParser, *, metrics: bool = True) -> None:
    """The arguments of every process on the bus; ``metrics``: it serves Prometheus metrics on a
    port of its own (the gateway serves them on its HTTP port, the robots and imports none)."""
    p.add_argument("--site", default="default", help="site id, the site segment of every key")
    p.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="Zenoh router to connect to (repeatable; default tls/127.0.0.1:7447 with --credentials)",
    )
    p.add_argument(
        "--credentials",
        type=Path,
        default=None,
        metavar="FILE",
        help="this service's bus user: a credentials file made by `prefleet secrets init` (mTLS + password)",
    )
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT", help="Zenoh endpoint to listen on")
    p.add_argument("--mode", default="client", choices=("client", "peer", "router"))
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for a reply")
    if metrics:
        p.add_argument("--metrics-port", type=int, default=0, help="serve Prometheus metrics on this port (0: off)")
        p.add_argument(
            "--metrics-host",
            default="127.0.0.1",
            help="address the metrics port listens on (0.0.0.0: every interface, for a Prometheus on another host)",
        )
    add_log_arguments(p)
    p.add_argument(
        "--limit",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a size limit (shared/limits.py; also PREFLEET_LIMIT_<NAME>), e.g. map_cells=4000000",
    )


def limits_of(args: argparse.Namespace) -> Limits:
    """The process's limits: defaults, then ``PREFLEET_LIMIT_*`` variables, then ``--limit`` flags."""
    return limits_from(os.environ, getattr(args, "limit", []))


CHECKED_BY_SUPERVISOR = "PREFLEET_CREDENTIALS_CHECKED"
"""The secrets folder whose bundles ``prefleet up`` checked before it started its children: a child
whose credentials file is in it does not check them again (the check loads the X.509 library,
about 9 MiB in every process)."""


def checked_credentials(path: Path) -> Credentials:
    """A credentials file and the files it names, checked before a session opens; a certificate
    due for renewal (within 30 days of its end) is logged as a warning. Skipped for the children of
    a ``prefleet up`` that checked their folder (:data:`CHECKED_BY_SUPERVISOR`)."""
    credentials = Credentials.load(path)
    if os.environ.get(CHECKED_BY_SUPERVISOR) == str(path.resolve().parent):
        return credentials
    from services.bus import security  # noqa: PLC0415 (the X.509 library, only where a bundle is checked)

    end = security.check_bundle(credentials)
    if security.expiring_soon(end):
        log.warning(
            "bus certificate %s expires %s UTC: rotate it (prefleet secrets rotate --certificates)",
            credentials.cert,
            f"{end:%Y-%m-%d %H:%M}",
        )
    return credentials


def bus_config(args: argparse.Namespace) -> BusConfig:
    credentials = checked_credentials(args.credentials) if args.credentials is not None else None
    scheme = "tcp" if credentials is None else "tls"
    connect = tuple(args.connect) if args.connect else (f"{scheme}/127.0.0.1:7447",)
    return BusConfig(
        site=args.site,
        mode=args.mode,
        connect=connect,
        listen=tuple(args.listen),
        timeout_s=args.timeout,
        credentials=credentials,
    )


def check_free(ports: dict[str, list[int]], host: str = "127.0.0.1") -> None:
    """Refuse, before anything starts, a port something already listens on (another fleet, most
    likely), naming its flag: a router that cannot listen would fail with a trace, and a gateway
    that cannot would leave ``http://127.0.0.1:<port>`` answering for the other fleet while this
    one says it is up. ``host``: the address the ports are for."""
    try:
        family = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)[0][0]
    except socket.gaierror:
        return  # an address this host cannot resolve: the server's own error says so
    for flag, numbers in ports.items():
        for port in numbers:
            with socket.socket(family) as s:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the servers do: TIME_WAIT is free
                try:
                    s.bind((host, port))
                except OSError as exc:
                    expected = f"a free port on {host} (another fleet may be running: choose other ports with {flag})"
                    raise InvalidInput(flag, expected, f"{port} ({exc.strerror})") from None


def hold_folder(folder: Path, flag: str, holder: str, advice: str = "give this one a folder of its own") -> int:
    """Create ``folder`` if need be and lock it for ``holder`` (``up``, ``spec_store``) for the
    life of this process; refuse, naming ``flag``, a folder this process cannot write or one that
    another running ``holder`` locked (two fleets on one SQLite file answer for each other's
    sessions). Returns the lock's descriptor, which the process keeps open (not inherited)."""
    path = folder / f".{holder}.lock"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError as exc:
        raise InvalidInput(flag, f"a folder this process can write ({exc.strerror})", str(folder)) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        pid = os.read(fd, 32).decode(errors="replace").strip() or "?"
        os.close(fd)
        expected = f"a folder no other {holder} uses (process {pid} runs on it: {advice})"
        raise InvalidInput(flag, expected, str(folder)) from None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def follow_parent() -> None:
    """A process started by the launcher gets SIGTERM when its parent dies, even by SIGKILL.

    Linux delivers the signal when the *thread* that started this process exits (prctl
    ``PR_SET_PDEATHSIG``), so the launcher starts children from its main thread. A parent that
    died before the call is caught by comparing the parent pid afterwards. Elsewhere the
    parent watch of :class:`Shutdown` does the same, once a second.
    """
    parent = os.environ.get(PARENT_ENV, "")
    if not parent.isdigit():
        return
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) != 0:
            log.warning("prctl(PR_SET_PDEATHSIG) failed: errno %d", ctypes.get_errno())
    if os.getppid() != int(parent):
        os.kill(os.getpid(), signal.SIGTERM)


@contextmanager
def service_session(cfg: BusConfig, on_return: Callable[[], object] | None = None) -> Iterator[zenoh.Session]:
    """The process's one Zenoh session (:func:`open_session`), closed at the end; the loss and
    return of its router are logged (:class:`~services.bus.watch.RouterWatch`), and ``on_return``
    is called when the router is back after a loss."""
    with open_session(cfg) as session:
        watch = RouterWatch(session, cfg.connect, on_return=on_return)
        try:
            yield session
        finally:
            watch.close()


def open_session(cfg: BusConfig) -> zenoh.Session:
    """A Zenoh session; a router it cannot reach is an :class:`InvalidInput` naming ``--connect``
    (or ``--listen``, an endpoint it cannot listen on), not a Zenoh traceback."""
    try:
        return zenoh.open(cfg.zenoh_config())
    except zenoh.ZError as exc:
        if cfg.listen and "connect" not in str(exc).lower():
            raise InvalidInput("--listen", "an endpoint this process can listen on", ", ".join(cfg.listen)) from None
        expected = "a Zenoh router that is up and accepts this process"
        if cfg.credentials is None:
            expected += " (a fleet's router takes TLS only: add --credentials, e.g. .prefleet/secrets/admin.json)"
        else:
            expected += " with these --credentials (a CA and password of its own secrets folder)"
        raise InvalidInput("--connect", expected, ", ".join(cfg.connect)) from None


@contextmanager
def alive(session: zenoh.Session, site: str, service: str, instance: str) -> Iterator[None]:
    """The liveliness token saying ``service/instance`` serves; declare it once serving."""
    token = session.liveliness().declare_token(keys.alive(site, service, instance))
    try:
        yield
    finally:
        token.undeclare()  # type: ignore[no-untyped-call]


def exit_now(code: int) -> NoReturn:
    """End a service process once it has closed its resources: flush logs and output, ``_exit``.

    Skips the interpreter's teardown of the numerical libraries, which takes a second or more
    per process on a loaded machine and would make stopping a fleet slow.
    """
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed or broken stream: nothing to flush
            stream.flush()
    os._exit(code)


class Shutdown:
    """Set on SIGTERM or SIGINT; ``wait()`` blocks the main thread until then.

    ``wake`` is set with ``event`` and by whatever else the main thread waits for (the
    supervisor of ``prefleet up`` sets it when a child exits). Stopping is bounded: a process
    that has not exited ``grace_s`` seconds after the signal (a request still being served, a
    bus that went away with its router) ends with exit code 70 and a line on stderr saying so.

    The signal handler only writes a byte to a pipe; a thread reading it starts the stop. A
    handler runs on the main thread between two bytecodes, also while that thread holds the lock
    inside ``event.wait()`` or ``event.set()``, so a handler that set the event itself could wait
    for a lock its own thread holds, for ever (a second signal during the first one's ``set()``
    did: a planner outlived its parent).
    """

    def __init__(self, grace_s: float = STOP_GRACE_S) -> None:
        self.event = threading.Event()
        self.wake = threading.Event()
        self._grace_s = grace_s
        self._deadline: threading.Timer | None = None
        self._once = threading.Lock()
        self._armed = False
        self._signals_r, self._signals_w = os.pipe()
        os.set_blocking(self._signals_w, False)  # a handler never blocks: one byte pending is enough
        threading.Thread(target=self._read_signals, daemon=True, name="shutdown-signals").start()
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, self._on_signal)
        parent = os.environ.get(PARENT_ENV)
        if parent and parent.isdigit():
            threading.Thread(target=self._watch_parent, args=(int(parent),), daemon=True).start()

    def _watch_parent(self, parent: int) -> None:
        """A process started by ``prefleet up`` stops when ``up`` is gone (killed), leaving no orphan."""
        while not self.event.wait(1.0):
            if os.getppid() != parent:
                log.warning("parent process %d is gone: shutting down", parent)
                self._begin()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        with contextlib.suppress(OSError):  # full: a byte is waiting already
            os.write(self._signals_w, bytes([signum]))
        self._backstop()  # here too: the thread that starts the stop needs the interpreter lock

    def _backstop(self) -> None:
        """Arm faulthandler's watchdog once: a C thread that needs no interpreter lock. If the process
        still runs BACKSTOP_S after the grace period (its lock held by a native call that blocks, so
        the grace timer cannot fire), it writes every thread's stack to stderr, the child's log says
        where it hung, and exits with code 1."""
        if self._armed:
            return
        self._armed = True
        with contextlib.suppress(OSError, ValueError, RuntimeError):  # stderr closed: the timer alone
            faulthandler.dump_traceback_later(self._grace_s + BACKSTOP_S, exit=True)

    def _read_signals(self) -> None:
        while True:
            got = os.read(self._signals_r, 64)
            if not got:
                return
            log.info("signal %d: shutting down", got[0])
            self._begin()

    def _begin(self) -> None:
        self.event.set()
        self.wake.set()
        with self._once:
            if self._deadline is not None:
                return
            self._deadline = threading.Timer(self._grace_s, self._give_up)
            self._deadline.daemon = True
            self._deadline.start()
            self._backstop()

    def _give_up(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            sys.stderr.write(f"prefleet: still stopping {self._grace_s:g} s after the signal; exiting now\n")
            sys.stderr.flush()
        os._exit(70)

    def wait(self) -> None:
        while not self.event.wait(0.5):
            pass

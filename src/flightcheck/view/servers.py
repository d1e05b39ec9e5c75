"""Every Rerun process flightcheck starts, listening on loopback unless the user says otherwise.

Rerun 0.41's SDK serves from inside this process on every interface (``serve_grpc`` and
``serve_web_viewer`` take no bind address, and ``rr.spawn`` starts a viewer whose gRPC server
listens on 0.0.0.0), so flightcheck never calls them: it starts the ``rerun`` executable itself
with ``--bind`` (127.0.0.1 by default), waits until it accepts connections, and streams the
recordings to it. ``serve`` is ``view --serve`` (the web viewer and its gRPC server),
``native_viewer`` the viewer ``view`` opens, ``headless_viewer`` the screenshot's. The URLs they
return name the address actually bound.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from ..errors import UsageError
from ..net import LOOPBACK

READY_TIMEOUT_S = 120.0  # for a started viewer to accept connections (a loaded machine is slow)


class ServeError(UsageError):
    """A Rerun process could not be started or did not come up."""


def rerun_executable() -> str:
    """The ``rerun`` viewer of this environment (beside the interpreter), else the one on PATH."""
    beside = Path(sys.executable).with_name("rerun")
    if beside.exists():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise UsageError("no rerun viewer executable found (install rerun-sdk)")
    return found


def check_bind(address: str) -> str:
    """``address`` as an IP address to bind (refused in one line when it is none)."""
    try:
        return str(ipaddress.ip_address(address))
    except ValueError:
        raise UsageError(
            f"--bind {address}: not an IP address (e.g. 127.0.0.1, ::1, 0.0.0.0)"
        ) from None


def url_host(bind: str) -> str:
    """The host to put in a URL for a server bound to ``bind``: the address itself, or this
    machine's name when it listens on every interface."""
    ip = ipaddress.ip_address(bind)
    if ip.is_unspecified:
        return socket.gethostname()
    return f"[{ip}]" if ip.version == 6 else str(ip)


def free_port(bind: str) -> int:
    """A port nothing listens on at ``bind`` now."""
    family = socket.AF_INET6 if ipaddress.ip_address(bind).version == 6 else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.bind((bind, 0))
        return int(s.getsockname()[1])


def _connect_host(bind: str) -> str:
    """Where to reach a server bound to ``bind`` from this machine."""
    ip = ipaddress.ip_address(bind)
    if ip.is_unspecified:
        return "::1" if ip.version == 6 else LOOPBACK
    return str(ip)


def _in_url(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def accepts(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=1.0):
            return True
    except OSError:
        return False


@dataclass
class RerunProcess:
    """A started ``rerun`` process and the gRPC URL its recordings go to."""

    proc: subprocess.Popen[bytes]
    grpc_url: str
    stderr: IO[bytes]

    def stop(self) -> None:
        """End the process and everything it started (``rerun`` is a launcher that runs the
        viewer binary as its child: the whole process group goes)."""
        for sig in (signal.SIGTERM, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(timeout=10)
                break
            except subprocess.TimeoutExpired:
                continue
        self.stderr.close()

    def last_error(self) -> str:
        self.stderr.seek(0)
        lines = self.stderr.read().decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else ""


def start_rerun(
    options: Sequence[str],
    *,
    bind: str,
    grpc_port: int,
    wait_ports: Sequence[int],
    env: dict[str, str] | None = None,
) -> RerunProcess:
    """Start ``rerun --bind BIND --port GRPC_PORT OPTIONS…`` in a process group of its own and
    wait until every one of ``wait_ports`` accepts connections; ``ServeError`` (one line) if it
    dies or never does."""
    cmd = [rerun_executable(), "--bind", bind, "--port", str(grpc_port), *options]
    err = tempfile.TemporaryFile()  # noqa: SIM115 - closed by RerunProcess.stop
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=err,
        start_new_session=True,  # a process group of its own, stopped as one (``stop``)
        env=None if env is None else {**os.environ, **env},
    )
    host = _connect_host(bind)
    rp = RerunProcess(proc, f"rerun+http://{_in_url(host)}:{grpc_port}/proxy", err)
    deadline = time.monotonic() + READY_TIMEOUT_S
    waiting = list(wait_ports)
    while waiting:
        if proc.poll() is not None:
            why = rp.last_error()
            rp.stop()
            raise ServeError(f"rerun on {bind}: exited ({why or f'exit code {proc.returncode}'})")
        if time.monotonic() > deadline:
            rp.stop()
            raise ServeError(f"rerun on {bind}: not listening after {READY_TIMEOUT_S:.0f} s")
        if accepts(host, waiting[0]):
            waiting.pop(0)
        else:
            time.sleep(0.1)
    return rp


@dataclass(frozen=True)
class Served:
    """``serve``'s result: the web viewer's URL (with its gRPC server in it) and the process."""

    url: str
    grpc_url: str
    process: RerunProcess


def serve(bind: str, web_port: int, grpc_port: int) -> Served:
    """The web viewer and its gRPC server on ``bind`` (port 0: a free one), ready."""
    web_port = web_port or free_port(bind)
    grpc_port = grpc_port or free_port(bind)
    rp = start_rerun(
        ["--serve-web", "--web-viewer-port", str(web_port)],
        bind=bind,
        grpc_port=grpc_port,
        wait_ports=[grpc_port, web_port],
    )
    public = f"rerun+http://{url_host(bind)}:{grpc_port}/proxy"
    url = f"http://{url_host(bind)}:{web_port}/?url={urllib.parse.quote(public, safe='')}"
    return Served(url=url, grpc_url=rp.grpc_url, process=rp)


def native_viewer(*, bind: str = LOOPBACK, port: int = 9876) -> str:
    """The gRPC URL of a native viewer on ``port``: the one already listening there, else a new
    one (detached: it stays open after flightcheck exits)."""
    host = _connect_host(bind)
    if accepts(host, port):
        return f"rerun+http://{_in_url(host)}:{port}/proxy"
    rp = start_rerun(
        ["--hide-welcome-screen", "--expect-data-soon"],
        bind=bind,
        grpc_port=port,
        wait_ports=[port],
        env={"RERUN_APP_ONLY": "true"},
    )
    rp.stderr.close()  # it lives on alone (its own process group: not stopped with us)
    return rp.grpc_url


@contextlib.contextmanager
def headless_viewer(*, memory_limit: str = "75%") -> Iterator[str]:
    """A headless viewer on a free loopback port for the life of the block; its gRPC URL."""
    port = free_port(LOOPBACK)
    rp = start_rerun(
        ["--headless", "--hide-welcome-screen", "--memory-limit", memory_limit],
        bind=LOOPBACK,
        grpc_port=port,
        wait_ports=[port],
        env={"RERUN_APP_ONLY": "true"},
    )
    try:
        yield rp.grpc_url
    finally:
        rp.stop()

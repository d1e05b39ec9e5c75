"""Nothing listens beyond loopback unless asked: ``view --serve`` (web viewer and the recording's
gRPC server) and the local Dask cluster, checked on the sockets the processes really hold."""

from __future__ import annotations

import signal
import subprocess
import sys
import urllib.parse
from pathlib import Path

import psutil
import pytest

from _runs import flown
from conftest import SCENARIOS_DIR
from flightcheck.batch.engine import dask_client
from flightcheck.cli import main

FLIGHTCHECK = Path(sys.executable).with_name("flightcheck")
RERUN = Path(sys.executable).with_name("rerun")


def listening(root: psutil.Process) -> set[tuple[str, int]]:
    """(address, port) of every TCP socket ``root`` and its descendants listen on."""
    out = set()
    for p in [root, *root.children(recursive=True)]:
        try:
            conns = p.net_connections(kind="inet")
        except psutil.Error:  # a process that ended meanwhile
            continue
        out |= {(c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN}
    return out


@pytest.mark.slow
@pytest.mark.skipif(not RERUN.exists(), reason="rerun CLI not installed")
def test_view_serve_listens_on_loopback_and_prints_the_real_url() -> None:
    log = flown(SCENARIOS_DIR / "direct-line.toml").log_path
    assert log is not None
    proc = subprocess.Popen(
        [FLIGHTCHECK, "view", log, "--serve", "--port", "0", "--grpc-port", "0"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        line = next((ln for ln in proc.stdout if ln.startswith("serving")), "")  # once up
        assert line, f"view --serve ended (exit {proc.poll()}) without serving"
        url = urllib.parse.urlsplit(line.split()[-1])
        grpc = urllib.parse.urlsplit(urllib.parse.parse_qs(url.query)["url"][0])
        tree = psutil.Process(proc.pid).children(recursive=True)
        held = listening(psutil.Process(proc.pid))
        assert held and {ip for ip, _ in held} == {"127.0.0.1"}, held
        assert (url.hostname, url.port) in held and (grpc.hostname, grpc.port) in held
        assert grpc.scheme == "rerun+http" and grpc.path == "/proxy"
    finally:
        proc.send_signal(signal.SIGINT)  # what Ctrl-C does: the servers go with it
        proc.wait(timeout=60)
        if proc.stdout is not None:
            proc.stdout.close()
    assert proc.returncode == 0
    _, alive = psutil.wait_procs(tree, timeout=60)  # the servers went with it
    assert not alive, [p.cmdline() for p in alive]


def test_a_bad_bind_address_is_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    log = tmp_path / "x.mcap"
    log.write_bytes(b"")
    assert main(["view", str(log), "--serve", "--bind", "localhost:80"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == ["error: --bind localhost:80: not an IP address (e.g. 127.0.0.1, ::1, 0.0.0.0)"]
    assert main(["regress", str(SCENARIOS_DIR), "--bind", "nowhere"]) == 2
    assert capsys.readouterr().err.startswith("error: --bind nowhere: not an IP address")


def test_the_local_dask_cluster_listens_on_loopback_only() -> None:
    me = psutil.Process()
    before = listening(me)
    with dask_client(jobs=1) as client:
        client.wait_for_workers(1)
        held = listening(me) - before
        assert len(held) >= 3  # scheduler, nanny, worker (and their HTTP routes)
        assert {ip for ip, _ in held} == {"127.0.0.1"}, held

"""Many runs on Dask: the engine under ``regress`` and ``sweep``, and the flat run summary.

``run_tasks`` sends each ``Task`` (an importable function and a picklable payload) to a Dask
cluster — a ``LocalCluster`` of ``jobs`` single-threaded processes by default, or an existing
scheduler — and returns one ``Outcome`` per task, sorted by task index whatever the backend.

Isolation: a Dask worker never runs a flight itself. Each worker keeps one long-lived *run
process* (a plain subprocess that has imported flightcheck once) and hands it one task at a
time over a pipe. So a run that hangs past its wall-clock limit is killed (and the process
replaced) while the worker survives; a hard crash (segfault, ``os._exit``) is reported with its
signal and the tail of the run's stderr; a Python exception comes back as its one line and
traceback. A worker that is lost (killed, out of memory) surfaces as Dask's ``KilledWorker``:
also a failed case with its reason. The other tasks go on in every case.

Nothing here knows about flights: ``flights.fly_job`` is the task regress and sweep send.
``task_ref`` names a task's function by the object itself, so a moved function cannot leave a
stale "module:function" string behind.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import math
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import IO, TYPE_CHECKING, Any

from ..errors import UsageError
from ..net import LOOPBACK
from . import DEFAULT_TIMEOUT_S

if TYPE_CHECKING:
    from distributed import Client

STARTUP_TIMEOUT_S = 300.0  # for a run process to import flightcheck (not counted as run time)
_HEADER = struct.Struct("!Q")  # length prefix of every pickle on the run-process pipe
_STDERR_TAIL = 400  # characters of a crashed run's stderr kept in its reason


# ---------------------------------------------------------------------------------------------
# Records


def task_ref(func: Callable[[Any], Any]) -> str:
    """The "package.module:function" name a ``Task`` carries for a module-level function."""
    if "." in func.__qualname__ or func.__module__ == "__main__":
        raise ValueError(f"{func.__qualname__}: a task runs a module-level function of a package")
    return f"{func.__module__}:{func.__qualname__}"


@dataclass(frozen=True)
class Task:
    """One unit of work: ``func`` ("package.module:function", see ``task_ref``) is called as
    ``func(payload)`` in a run process."""

    index: int
    func: str
    payload: Any
    cost: float = 0.0  # expected run time, any unit: costlier tasks are started first


@dataclass(frozen=True)
class Outcome:
    """What came back for one task: ``value`` when it returned, else ``error`` says why not."""

    index: int
    value: Any
    error: str = ""  # "" when the task returned; else one line
    run_s: float = 0.0  # wall time spent inside the run process on the call
    detail: str = ""  # the traceback of a task that raised (for reports)
    cpu_s: float = 0.0  # CPU time of the run process on the call (run_s ≫ cpu_s: a busy machine)

    @property
    def ok(self) -> bool:
        return not self.error


# ---------------------------------------------------------------------------------------------
# The run process (child of a worker): reads (func, payload) pickles, writes (status, …) back.


def serve_run_process(warm_modules: Sequence[str] = ()) -> None:  # pragma: no cover - subprocess
    """Serve tasks on stdin/stdout until stdin closes. Anything the run prints goes nowhere.

    ``warm_modules`` (the modules of the tasks to come) are imported once, before the parent's
    clock starts, so a run's time is not its imports'."""
    _die_with_parent()
    proto_in = os.fdopen(os.dup(0), "rb")
    proto_out = os.fdopen(os.dup(1), "wb")
    devnull = os.open(os.devnull, os.O_RDWR)
    os.dup2(devnull, 0)
    os.dup2(devnull, 1)  # JSBSim and friends write to fd 1; keep it off the protocol pipe
    sys.stdout = sys.stderr
    for module in warm_modules:  # a module that fails to import fails its tasks, with why
        with contextlib.suppress(Exception):
            importlib.import_module(module)
    ready = pickle.dumps("ready")
    proto_out.write(_HEADER.pack(len(ready)) + ready)  # the parent's clock starts after this
    proto_out.flush()
    while True:
        header = proto_in.read(_HEADER.size)
        if len(header) < _HEADER.size:
            return
        func_ref, payload = pickle.loads(proto_in.read(_HEADER.unpack(header)[0]))
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            module, _, name = func_ref.partition(":")
            value = getattr(importlib.import_module(module), name)(payload)
            reply: tuple[Any, ...] = ("ok", value, "")
        except BaseException as exc:  # every failure of a run is reported
            reply = ("error", _one_line(exc), traceback.format_exc(limit=-8))
        reply += (time.perf_counter() - t0, time.process_time() - c0)
        try:
            data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # an unpicklable result is the task's
            data = pickle.dumps(("error", f"result not picklable: {_one_line(exc)}", "", 0.0, 0.0))
        proto_out.write(_HEADER.pack(len(data)) + data)
        proto_out.flush()


def _die_with_parent() -> None:  # pragma: no cover - runs in the subprocess
    """Never outlive the worker: a watchdog thread exits when the parent process is gone.

    (Not PR_SET_PDEATHSIG: it fires when the *thread* that started us ends, and Dask may start
    the run process from a thread that does not live as long as the worker.)
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _one_line(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class _RunProcess:
    """The worker's handle on one run process; ``call`` runs one task with a time limit."""

    def __init__(self, warm_modules: Sequence[str] = ()) -> None:
        self._stderr: IO[bytes] = tempfile.TemporaryFile()  # noqa: SIM115 - closed in close()
        serve = serve_run_process
        code = f"import sys; from {serve.__module__} import {serve.__name__}; "
        code += f"{serve.__name__}(sys.argv[1:])"
        cmd = [sys.executable, "-c", code, *warm_modules]
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr, bufsize=0
        )
        self.ready = False

    def wait_ready(self) -> str:
        """Wait for the start-up imports to finish; "" when ready, else why not."""
        if self.ready:
            return ""
        assert self.proc.stdout is not None
        if not select.select([self.proc.stdout], [], [], STARTUP_TIMEOUT_S)[0]:
            self.close()
            return f"run process not ready after {STARTUP_TIMEOUT_S:g} s"
        header = _read_exact(self.proc.stdout, _HEADER.size)
        if len(header) < _HEADER.size:
            return self._death("run process died at start-up")
        _read_exact(self.proc.stdout, _HEADER.unpack(header)[0])
        self.ready = True
        return ""

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self) -> None:
        if self.alive:
            self.proc.kill()
        self.proc.wait()
        for f in (self.proc.stdin, self.proc.stdout, self._stderr):
            if f is not None:
                f.close()

    def call(self, task: Task, timeout_s: float) -> Outcome:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        not_ready = self.wait_ready()  # start-up is not the run's time
        if not_ready:
            return Outcome(task.index, None, not_ready)
        self._stderr.seek(0)
        self._stderr.truncate()
        data = pickle.dumps((task.func, task.payload), protocol=pickle.HIGHEST_PROTOCOL)
        t0 = time.perf_counter()
        try:
            self.proc.stdin.write(_HEADER.pack(len(data)) + data)
            self.proc.stdin.flush()
        except BrokenPipeError:
            return Outcome(task.index, None, self._death("run process died before the run"))
        out = self.proc.stdout
        ready, _, _ = select.select([out], [], [], timeout_s)
        if not ready:
            self.close()
            return Outcome(
                task.index,
                None,
                f"timeout: still running after {timeout_s:g} s (killed)",
                timeout_s,
            )
        header = _read_exact(out, _HEADER.size)
        body = _read_exact(out, _HEADER.unpack(header)[0]) if len(header) == _HEADER.size else b""
        if not body:
            return Outcome(task.index, None, self._death("run crashed"), time.perf_counter() - t0)
        reply = pickle.loads(body)
        status, value, tb, run_s, cpu_s = reply
        if status == "ok":
            return Outcome(task.index, value, "", run_s, cpu_s=cpu_s)
        return Outcome(task.index, None, value, run_s, detail=tb, cpu_s=cpu_s)

    def _death(self, what: str) -> str:
        code = self.proc.wait()
        how = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
        self._stderr.seek(0)
        tail = self._stderr.read().decode(errors="replace").strip()[-_STDERR_TAIL:]
        last = tail.splitlines()[-1] if tail else ""
        return f"{what}: {how}" + (f" ({last})" if last else "")


def _read_exact(f: IO[bytes], n: int) -> bytes:
    chunks, got = [], 0
    while got < n:
        chunk = f.read(n - got)
        if not chunk:
            break
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


# A worker process keeps its idle run processes here (one per worker thread at most).
_POOL: list[_RunProcess] = []
_POOL_LOCK = threading.Lock()


def _modules_of(tasks: Sequence[Task]) -> list[str]:
    """The modules the tasks' functions live in (what a new run process imports first)."""
    return sorted({t.func.partition(":")[0] for t in tasks})


@contextlib.contextmanager
def _run_process(warm_modules: Sequence[str] = ()) -> Iterator[_RunProcess]:
    with _POOL_LOCK:
        rp = _POOL.pop() if _POOL else None
    if rp is not None and not rp.alive:
        rp.close()
        rp = None
    if rp is None:
        rp = _RunProcess(warm_modules)
    try:
        yield rp
    finally:
        if rp.alive:
            with _POOL_LOCK:
                _POOL.append(rp)
        else:
            rp.close()


def execute(task: Task, timeout_s: float = DEFAULT_TIMEOUT_S) -> Outcome:
    """Run one task in this process's run process (the function a Dask worker executes)."""
    with _run_process(_modules_of([task])) as rp:
        return rp.call(task, timeout_s)


def _warm(warm_modules: Sequence[str]) -> int:
    """Start this worker's run process ahead of the first task (so start-up is not run time)."""
    with _run_process(warm_modules) as rp:
        rp.wait_ready()
        return rp.proc.pid


# ---------------------------------------------------------------------------------------------
# The client side


def _quiet_logs() -> None:
    for name in ("distributed", "distributed.worker", "distributed.nanny", "distributed.scheduler"):
        logging.getLogger(name).setLevel(logging.ERROR)


@contextlib.contextmanager
def dask_client(
    jobs: int | None = None, scheduler: str | None = None, bind: str = LOOPBACK
) -> Iterator[Client]:
    """A Dask client: on ``scheduler`` (``tcp://HOST:PORT``) or on a fresh local cluster whose
    scheduler, nannies and workers (and their HTTP routes) listen on ``bind`` only."""
    import dask
    from distributed import Client, LocalCluster

    _quiet_logs()
    if scheduler:
        try:
            client = Client(scheduler, timeout=20)
        except (OSError, TimeoutError) as exc:
            raise UsageError(
                f"--scheduler {scheduler}: cannot connect ({_one_line(exc)})"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    n = jobs if jobs is not None else (os.cpu_count() or 1)
    if n < 1:
        raise UsageError(f"--jobs {n}: must be at least 1")
    # A task on a worker that dies fails at once (KilledWorker); run_tasks resubmits it once.
    # Saturation 1.0: a worker holds only the task it runs, so a death takes no queued task.
    # Dask's diagnostic logs (no dashboard reads them here) kept short: at their defaults they
    # grow by ~8 MB over the first 2000 tasks of a campaign before they are full.
    config = {
        "distributed.scheduler.allowed-failures": 0,
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.admin.log-length": 100,
        "distributed.admin.low-level-log-length": 100,
        "distributed.diagnostics.computations.max-history": 5,
    }
    with dask.config.set(config):
        host = f"[{bind}]" if ":" in bind else bind
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host=bind,
            # no dashboard (it needs bokeh), and its HTTP routes on a free port of ``bind``
            dashboard_address=None,
            scheduler_kwargs={"dashboard": False, "dashboard_address": f"{host}:0"},
            silence_logs=logging.ERROR,
        )
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()


def run_tasks(
    tasks: Sequence[Task],
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    progress: bool = False,
    on_outcome: Callable[[Outcome], None] | None = None,
    client: Client | None = None,
    bind: str = LOOPBACK,
) -> list[Outcome]:
    """Run every task on Dask; one ``Outcome`` per task, sorted by index.

    ``client`` reuses an open client (``dask_client``); otherwise one is made from ``jobs`` /
    ``scheduler`` / ``bind`` and closed at the end. ``on_outcome`` is called in completion order.
    """
    check_timeout(timeout_s)
    if not tasks:
        return []
    if client is None:
        with dask_client(jobs, scheduler, bind) as own:
            return run_tasks(
                tasks, timeout_s=timeout_s, progress=progress, on_outcome=on_outcome, client=own
            )
    from tqdm import tqdm

    stream = TaskStream(client, timeout_s=timeout_s, warm_modules=_modules_of(tasks))
    # Longest first (LPT): a long run started last would leave the other workers idle.
    order = sorted(tasks, key=lambda t: (-t.cost, t.index))
    for rank, task in enumerate(order):
        stream.submit(task, priority=len(order) - rank)
    outcomes: dict[int, Outcome] = {}
    bar = tqdm(
        total=len(tasks),
        file=sys.stderr,
        disable=not (progress and sys.stderr.isatty()),
        unit="run",
        leave=False,
    )
    try:
        while stream.pending:
            _, outcome = stream.next()
            outcomes[outcome.index] = outcome
            bar.update(1)
            if on_outcome is not None:
                on_outcome(outcome)
    finally:
        bar.close()
        stream.cancel()
    return [outcomes[t.index] for t in sorted(tasks, key=lambda t: t.index)]


def check_timeout(timeout_s: float) -> None:
    if timeout_s <= 0 or not math.isfinite(timeout_s):
        raise UsageError(f"--timeout {timeout_s:g}: must be a positive number of seconds")


LOST = "worker lost"
LOST_RETRIES = 1  # resubmissions of a task whose worker died (after Dask's own retries)


class TaskStream:
    """Tasks submitted as one goes, outcomes taken as they complete (``next``): what
    ``run_tasks`` and a campaign, which decides what to submit from what came back, share.

    Each task carries a ``tag`` (anything) handed back with its outcome; a task whose worker
    died is resubmitted once (``LOST_RETRIES``), alone, so only the one that takes its worker
    down is failed.
    """

    def __init__(
        self, client: Client, *, timeout_s: float, warm_modules: Sequence[str] = ()
    ) -> None:
        from distributed import as_completed

        check_timeout(timeout_s)
        self.client, self.timeout_s = client, timeout_s
        client.run(_warm, list(warm_modules))
        self._batch = uuid.uuid4().hex[:8]
        self._count = 0
        self._done = as_completed()
        self._futures: dict[Any, tuple[Task, Any, int, int]] = {}  # (task, tag, priority, try)

    @property
    def pending(self) -> int:
        """Tasks submitted and not yet handed back."""
        return len(self._futures)

    def tags(self) -> list[Any]:
        """The tags of the pending tasks."""
        return [tag for _, tag, _, _ in self._futures.values()]

    def submit(self, task: Task, tag: Any = None, priority: int = 0) -> None:
        """Submit ``task`` (higher ``priority`` first, among those queued)."""
        self._submit(task, tag, priority, 0)

    def _submit(self, task: Task, tag: Any, priority: int, attempt: int) -> None:
        self._count += 1
        key = f"flightcheck-{self._batch}-{self._count}"
        fut = self.client.submit(execute, task, self.timeout_s, key=key, priority=priority)
        self._futures[fut] = (task, tag, priority, attempt)
        self._done.add(fut)

    def next(self) -> tuple[Any, Outcome]:
        """The next outcome to complete, with its task's tag (blocks; needs ``pending``)."""
        while True:
            fut = next(self._done)
            if fut not in self._futures:  # cancelled meanwhile
                continue
            task, tag, priority, attempt = self._futures.pop(fut)
            outcome = _collect(fut, task)
            if outcome.error.startswith(LOST) and attempt < LOST_RETRIES:
                # Every task queued on a worker that died is charged with its death: give each
                # one more go, alone, so only the one that takes its worker down is failed.
                self._submit(task, tag, priority, attempt + 1)
                continue
            return tag, outcome

    def cancel(self, which: Callable[[Any], bool] = lambda tag: True) -> None:
        """Forget the pending tasks whose tag ``which`` accepts (and cancel them on Dask)."""
        gone = [fut for fut, (_, tag, _, _) in self._futures.items() if which(tag)]
        for fut in gone:
            del self._futures[fut]
        if gone:
            self.client.cancel(gone)


def _collect(fut: Any, task: Task) -> Outcome:
    from distributed import KilledWorker

    try:
        outcome: Outcome = fut.result()
    except KilledWorker:
        return Outcome(task.index, None, f"{LOST}: every worker that ran it died")
    except Exception as exc:  # what Dask raises for one task fails it
        return Outcome(task.index, None, f"dask: {_one_line(exc)}")
    return outcome

"""A PNG of an .rrd as the Rerun viewer shows it, taken once every sample is in the viewer.

Why not ``rerun x.rrd --screenshot-to out.png``: in 0.41 that option takes the picture a fixed
ten frames after start-up, whatever has loaded, and a file opened by path goes through the
viewer catalog, which fetches chunks lazily, so large files come out with "Loading…" placeholders.
Here the viewer runs headless (no window, no X server; it needs a Vulkan driver, e.g. Mesa's
lavapipe), the file is streamed into it over gRPC (so it is held in memory in full), and the
picture is taken through the viewer's control API once every entity of the file is in the
viewer, its timelines have stopped growing and nothing is still loading.
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import rerun as rr
from rerun.chunk import RrdReader
from rerun.experimental import ViewerClient

from ..errors import UsageError
from .servers import ServeError, headless_viewer

VULKAN_ICD_GLOBS = ("/usr/share/vulkan/icd.d/*.json", "/etc/vulkan/icd.d/*.json")
TOAST_S = 10.0  # the viewer's start-up notices (toasts) fade within this time after start


class ScreenshotError(RuntimeError):
    """The viewer could not be started or did not load the recording in time."""


def vulkan_available() -> bool:
    """A Vulkan driver is installed (the headless viewer renders with it)."""
    return any(glob.glob(g) for g in VULKAN_ICD_GLOBS)


def _progress(
    client: ViewerClient, recording_id: str, entities: frozenset[str]
) -> tuple[tuple[str, int, int], ...] | None:
    """The recording's timeline ranges once every entity of the file is in the viewer, else None."""
    state = client.get_state()
    if state.loading:
        return None
    for r in state.recordings:
        if r.store_id.endswith(f":{recording_id}") and r.timelines:
            schema = client.get_recording_schema(r.store_id, paths_only=True)
            if not entities <= {e.entity_path for e in schema.entities}:
                return None
            return tuple(sorted((t.name, t.start or 0, t.end or 0) for t in r.timelines))
    return None


@contextlib.contextmanager
def _viewer_env() -> Iterator[None]:
    """The spawned viewer inherits the environment: console to errors, a private runtime dir."""
    saved = {k: os.environ.get(k) for k in ("RUST_LOG", "XDG_RUNTIME_DIR")}
    runtime = None
    os.environ["RUST_LOG"] = saved["RUST_LOG"] or "error"  # no tile-fetch warnings offline
    if saved["XDG_RUNTIME_DIR"] is None:  # else one warning line per start
        runtime = tempfile.mkdtemp(prefix="rerun-xdg-")
        os.environ["XDG_RUNTIME_DIR"] = runtime
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if runtime is not None:
            shutil.rmtree(runtime, ignore_errors=True)


def _render(rrd_path: Path, png_path: Path, *, rid: str, app: str, timeout_s: float) -> None:
    t0 = time.monotonic()
    entities = frozenset(
        ch.entity_path for ch in RrdReader(rrd_path).store().stream() if ch.entity_path != "/"
    )
    try:
        with headless_viewer() as url:
            _shoot(ViewerClient.connect(url), rrd_path, png_path, rid, app, entities, t0, timeout_s)
    except ServeError as exc:
        raise ScreenshotError(f"could not start a headless Rerun viewer: {exc}") from exc


def _shoot(
    client: ViewerClient,
    rrd_path: Path,
    png_path: Path,
    rid: str,
    app: str,
    entities: frozenset[str],
    t0: float,
    timeout_s: float,
) -> None:
    try:
        # The loader stream has the file's own ids, so no second (empty) recording appears.
        loader = rr.RecordingStream(app, recording_id=rid, send_properties=False)
        loader.connect_grpc(client.url)
        loader.log_file_from_path(rrd_path)
        loader.flush()
        last, stable = None, 0
        while stable < 3:  # every entity in, timelines unchanged over three polls
            if time.monotonic() - t0 > timeout_s:
                raise ScreenshotError(f"{rrd_path}: not loaded by the viewer in {timeout_s:.0f} s")
            time.sleep(0.25)
            now = _progress(client, rid, entities)
            stable = stable + 1 if now is not None and now == last else 0
            last = now
        time.sleep(max(0.0, TOAST_S - (time.monotonic() - t0)))
        png_path.parent.mkdir(parents=True, exist_ok=True)
        client.save_screenshot(str(png_path))
        loader.disconnect()
    except ScreenshotError:
        raise
    except Exception as exc:  # the viewer died (no graphics adapter) or stopped answering
        raise ScreenshotError(f"the headless viewer failed: {str(exc).splitlines()[0]}") from exc


def screenshot(rrd_path: str | Path, png_path: str | Path, *, timeout_s: float = 300.0) -> None:
    """Render ``rrd_path`` with its blueprint and save the whole viewer to ``png_path``."""
    rrd_path, png_path = Path(rrd_path).resolve(), Path(png_path).resolve()
    recordings = RrdReader(rrd_path).recordings()
    if not recordings:
        raise UsageError(f"{rrd_path}: no recording in the file")
    rid, app = recordings[0].recording_id, recordings[0].application_id
    with _viewer_env():
        _render(rrd_path, png_path, rid=rid, app=app, timeout_s=timeout_s)
    if not png_path.exists():
        raise ScreenshotError(f"the viewer did not write {png_path}")

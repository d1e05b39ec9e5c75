"""The review layout as the Rerun viewer draws it: a real ``paper-fig14`` flight, rendered headless.

The .rrd is streamed into a headless viewer, the picture is taken once the recording is in
(``rerun_shot.screenshot``), and the exact colours of the zones and of each vehicle's track are
counted on the maps (the left part of the window; the plots on the right use vehicle colours too).
Needs a Vulkan driver (Debian: ``mesa-vulkan-drivers``, which CI installs); skipped without one.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from flightcheck.log.reader import read_run
from flightcheck.palette import RADAR_RGB, SAM_RANGE_RGB, SAM_SAFE_RGB, vehicle_rgb
from flightcheck.view import recording as rerun_view
from flightcheck.view.screenshot import screenshot, vulkan_available

sys.path.insert(0, str(Path(__file__).parent))
from _synthetic_run import fig14_log  # the helper sits beside us

pytestmark = [
    pytest.mark.screen,
    pytest.mark.slow,
    pytest.mark.skipif(
        not vulkan_available(),
        reason="no Vulkan driver for the headless Rerun viewer (Debian: mesa-vulkan-drivers)",
    ),
]

MIN_PIXELS = 150  # a 1-point line around a small circle at 2× is several hundred pixels


def _count(img: np.ndarray, rgb: tuple[int, int, int]) -> int:
    return int(np.all(img == np.array(rgb, dtype=np.uint8), axis=-1).sum())


def test_review_screenshot_shows_zones_and_tracks(tmp_path: Path) -> None:
    log, result = fig14_log()
    rrd = tmp_path / "fig14.rrd"
    rerun_view.save_rrd(rerun_view.recording_from_log(read_run(log)), rrd)
    png = tmp_path / "fig14.png"
    screenshot(rrd, png)

    img = (imread(png)[..., :3] * 255).round().astype(np.uint8)
    h, w, _ = img.shape
    assert (h, w) == (1080, 1920)
    maps = img[:, : int(0.58 * w)]  # local map above, geographic map below
    assert (maps.max(axis=-1) > 60).mean() > 0.02, "the maps are blank"
    for name, rgb in (("SAM range", SAM_RANGE_RGB), ("safe circle", SAM_SAFE_RGB)):
        assert _count(maps, rgb) > 4 * MIN_PIXELS, name
    assert _count(maps, RADAR_RGB) > 2 * MIN_PIXELS, "radar rings"
    for i, vp in enumerate(result.plan.vehicles):  # colours follow the plan's order
        assert _count(maps, vehicle_rgb(i)) > MIN_PIXELS, f"track of {vp.vehicle_id}"

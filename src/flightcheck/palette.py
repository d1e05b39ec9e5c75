"""The one colour palette: zones in reds, radars in yellow, vehicles in distinct non-red hues.

The run log's maps (GeoJSON, 3-D scene), the Rerun recording and the plan figure all draw with
these colours, so a SAM range is the same red everywhere. The screenshot test counts pixels of
these exact values, so they are opaque and fixed.
"""

from __future__ import annotations

Rgb = tuple[int, int, int]

SAM_RANGE_RGB: Rgb = (230, 30, 30)
SAM_SAFE_RGB: Rgb = (255, 150, 20)
POPUP_RGB: Rgb = (170, 60, 200)  # a pop-up site's range before it is drawn as a SAM's
RADAR_RGB: Rgb = (230, 210, 40)
TARGET_RGB: Rgb = (240, 240, 240)
VIOLATION_RGB: Rgb = (255, 0, 255)
REPLAN_RGB: Rgb = (200, 200, 200)
VEHICLE_RGBS: tuple[Rgb, ...] = (
    (40, 120, 255),
    (40, 200, 90),
    (170, 90, 255),
    (20, 210, 220),
    (255, 110, 200),
    (180, 190, 40),
    (150, 100, 60),
    (120, 160, 200),
)


def vehicle_rgb(index: int) -> Rgb:
    """The colour of the ``index``-th vehicle of a plan (cycling)."""
    return VEHICLE_RGBS[index % len(VEHICLE_RGBS)]


def tint(rgb: Rgb, f: float = 0.45) -> Rgb:
    """``rgb`` blended towards white by ``f`` (the plan is drawn in the track's lighter tint)."""
    r, g, b = rgb
    return (round(r + (255 - r) * f), round(g + (255 - g) * f), round(b + (255 - b) * f))


def hex_rgb(rgb: Rgb) -> str:
    """``#rrggbb`` (GeoJSON properties, matplotlib)."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def unit_rgb(rgb: Rgb) -> tuple[float, float, float]:
    """Components in 0..1 (Foxglove's ``Color``)."""
    return (rgb[0] / 255, rgb[1] / 255, rgb[2] / 255)

"""The one local frame: WGS-84 geodetic ↔ the scenario's east/north/up metres around ``[origin]``.

``LocalFrame`` is used by the flight (initial conditions, and the position every control step),
the run log's maps and the Rerun recording's geographic view: each conversion is written once,
here. Forward (geodetic → local) is the closed form geodetic → ECEF → ENU rotation in ``math``
(it runs 40 times per simulated second; ``to_enu_arrays`` is the same over numpy arrays, for
foreign logs); back (local → geodetic) is pymap3d's, on scalars or on numpy arrays alike.

**Altitude is height above the origin's ellipsoid height** (``height_m``: h − h₀), not the ENU
up coordinate: the tangent plane rises above the curving earth by about d²/2R — 49 m at 25 km
from the origin, 13 km at 410 km (a jet's field) — and an autopilot holds a height, as a
barometer or GPS gives it, and as PX4 and ArduPilot log it relative to home. East and north are
the ENU plane's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class LocalFrame:
    """WGS-84 geodetic ↔ local ENU around an origin at ``lat_deg``, ``lon_deg`` and ellipsoid
    height ``alt_m`` (a scenario's is ``scenario.model.Origin.local_frame()``).

    Initial conditions use pymap3d; the per-step conversion is the same closed form (geodetic →
    ECEF → ENU rotation) written with ``math`` because it runs 40 times per simulated second.
    """

    A_M = 6378137.0
    E2 = 6.69437999014e-3

    def __init__(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        self.lat0, self.lon0, self.h0 = lat_deg, lon_deg, alt_m
        phi, lam = math.radians(lat_deg), math.radians(lon_deg)
        self._sp, self._cp = math.sin(phi), math.cos(phi)
        self._sl, self._cl = math.sin(lam), math.cos(lam)
        self._x0, self._y0, self._z0 = self._ecef(lat_deg, lon_deg, alt_m)

    def _ecef(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        phi, lam = math.radians(lat_deg), math.radians(lon_deg)
        sp, cp = math.sin(phi), math.cos(phi)
        n = self.A_M / math.sqrt(1.0 - self.E2 * sp * sp)
        return (
            (n + alt_m) * cp * math.cos(lam),
            (n + alt_m) * cp * math.sin(lam),
            (n * (1.0 - self.E2) + alt_m) * sp,
        )

    def height_m(self, alt_m: Any) -> Any:
        """The altitude every trace and plan carries: height above the origin's (h − h₀)."""
        return alt_m - self.h0

    def to_enu(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        x, y, z = self._ecef(lat_deg, lon_deg, alt_m)
        dx, dy, dz = x - self._x0, y - self._y0, z - self._z0
        east = -self._sl * dx + self._cl * dy
        north = -self._sp * self._cl * dx - self._sp * self._sl * dy + self._cp * dz
        up = self._cp * self._cl * dx + self._cp * self._sl * dy + self._sp * dz
        return east, north, up

    def to_enu_arrays(
        self, lat_deg: Any, lon_deg: Any, alt_m: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``to_enu`` over numpy arrays (the same closed form): east, north, up."""
        phi = np.radians(np.asarray(lat_deg, dtype=np.float64))
        lam = np.radians(np.asarray(lon_deg, dtype=np.float64))
        h = np.asarray(alt_m, dtype=np.float64)
        sphi, cphi = np.sin(phi), np.cos(phi)
        n = self.A_M / np.sqrt(1.0 - self.E2 * sphi * sphi)
        dx = (n + h) * cphi * np.cos(lam) - self._x0
        dy = (n + h) * cphi * np.sin(lam) - self._y0
        dz = (n * (1.0 - self.E2) + h) * sphi - self._z0
        sl, cl, sp, cp = self._sl, self._cl, self._sp, self._cp
        east = -sl * dx + cl * dy
        north = -sp * cl * dx - sp * sl * dy + cp * dz
        up = cp * cl * dx + cp * sl * dy + sp * dz
        return east, north, up

    def geodetic_arrays(
        self, east_m: Any, north_m: Any, up_m: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``to_geodetic`` over numpy arrays: latitude, longitude, altitude."""
        import pymap3d

        lat, lon, alt = pymap3d.enu2geodetic(
            np.asarray(east_m, dtype=np.float64),
            np.asarray(north_m, dtype=np.float64),
            np.asarray(up_m, dtype=np.float64),
            self.lat0,
            self.lon0,
            self.h0,
        )
        return (
            np.atleast_1d(lat).astype(np.float64),
            np.atleast_1d(lon).astype(np.float64),
            np.atleast_1d(alt).astype(np.float64),
        )

    def enu_function(self) -> Callable[[float, float, float], tuple[float, float, float]]:
        """``to_enu`` as a closure over the frame's constants (the same arithmetic, fewer
        lookups): for the flight loop."""
        a_m, e2, one_e2 = self.A_M, self.E2, 1.0 - self.E2
        x0, y0, z0 = self._x0, self._y0, self._z0
        sl, cl, sp, cp = self._sl, self._cl, self._sp, self._cp
        neg_sl, neg_sp_cl, sp_sl = -sl, -sp * cl, sp * sl
        cp_cl, cp_sl = cp * cl, cp * sl
        radians, sin, cos, sqrt = math.radians, math.sin, math.cos, math.sqrt

        def to_enu(lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
            phi, lam = radians(lat_deg), radians(lon_deg)
            sphi, cphi = sin(phi), cos(phi)
            n = a_m / sqrt(1.0 - e2 * sphi * sphi)
            dx = (n + alt_m) * cphi * cos(lam) - x0
            dy = (n + alt_m) * cphi * sin(lam) - y0
            dz = (n * one_e2 + alt_m) * sphi - z0
            return (
                neg_sl * dx + cl * dy,
                neg_sp_cl * dx - sp_sl * dy + cp * dz,
                cp_cl * dx + cp_sl * dy + sp * dz,
            )

        return to_enu

    def to_geodetic(self, east_m: float, north_m: float, up_m: float) -> tuple[float, float, float]:
        """(latitude, longitude, altitude) of one local point."""
        import pymap3d

        lat, lon, alt = pymap3d.enu2geodetic(east_m, north_m, up_m, self.lat0, self.lon0, self.h0)
        return float(lat), float(lon), float(alt)

    def lat_lon(self, en_m: Any) -> FloatArray:
        """Points ``(n, 2)`` east/north at the origin's height → ``(n, 2)`` latitude, longitude."""
        import pymap3d

        en = np.asarray(en_m, dtype=np.float64).reshape(-1, 2)
        lat, lon, _ = pymap3d.enu2geodetic(
            en[:, 0], en[:, 1], np.zeros(len(en)), self.lat0, self.lon0, self.h0
        )
        return np.column_stack((np.atleast_1d(lat), np.atleast_1d(lon))).astype(np.float64)

    def en_of_lat_lon(self, lat_deg: Any, lon_deg: Any) -> FloatArray:
        """The inverse of ``lat_lon``: points at local up 0 given by latitude and longitude →
        ``(n, 2)`` east/north (their height, where the earth curves away below the local plane,
        found by iterating ``to_enu_arrays``; exact to well under a millimetre)."""
        lat = np.atleast_1d(np.asarray(lat_deg, dtype=np.float64))
        lon = np.atleast_1d(np.asarray(lon_deg, dtype=np.float64))
        h = np.full(lat.shape, self.h0)
        for _ in range(3):
            e, n, u = self.to_enu_arrays(lat, lon, h)
            h = h - u
        return np.column_stack((e, n))

    def lon_lat_list(self, en_m: Any) -> list[list[float]]:
        """The same points as ``[[lon, lat], …]`` (GeoJSON's order), plain floats."""
        return [[lon, lat] for lat, lon in self.lat_lon(en_m).tolist()]

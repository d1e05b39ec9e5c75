"""The mission's separation, computed as the flight is written: the log's ``/mission/separation``
series and its loss-of-separation events, in log-time order with everything else.

The run log is written in log-time order, its chunks never overlapping (``order``), so a channel
about the whole mission cannot wait for the end of the run. ``SeparationStream`` takes the
vehicles' samples as the writer receives them and, once every vehicle still flying has delivered
past a piece of flight (two consecutive samples: the vehicles of one run share one clock), judges
every pair on it exactly: the relative motion between two samples is a straight line in time, so
the closest horizontal approach while the vertical distance is below the minimum is a closed form
(the vertical gap is linear in time: the "near" part of a piece is an interval). Per second of
flight (a piece belongs to the second its first sample is in) the series holds the closest pair
within the vertical minimum (``near``) and the closest pair of all (``any``); a second is written
once it is complete, at its end. A loss of separation (horizontal ≤ the minimum while vertically
inside it) is an event at the moment it starts. What is written depends on the samples only,
never on how they were delivered.

The verdict's ``separation`` check (``checks.separation``) is computed from the whole traces;
this series shows the same quantity over time.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..scenario.model import Mission
from ..trace import FloatArray

PERIOD_S = 1.0  # one series value per second of flight


@dataclass(frozen=True)
class SecondMinimum:
    """One second of the series (from ``t_s``): the closest pair within the vertical minimum and
    the closest pair of all (empty names and +inf where there is none)."""

    t_s: float
    near_a: str
    near_b: str
    near_horizontal_m: float
    near_vertical_m: float
    any_a: str
    any_b: str
    any_horizontal_m: float
    any_vertical_m: float


@dataclass(frozen=True)
class LossStart:
    """The moment a pair loses separation: where each vehicle is, and how far apart."""

    t_s: float
    a: str
    b: str
    horizontal_m: float
    vertical_m: float
    at_m: tuple[float, float]


@dataclass
class _Samples:
    t: list[FloatArray] = field(default_factory=list)
    xyz: list[FloatArray] = field(default_factory=list)  # (n, 3): east, north, altitude
    n: int = 0
    ended: bool = False

    def joined(self) -> tuple[FloatArray, FloatArray]:
        if len(self.t) > 1:
            self.t, self.xyz = [np.concatenate(self.t)], [np.concatenate(self.xyz)]
        if not self.t:
            return np.zeros(0), np.zeros((0, 3))
        return self.t[0], self.xyz[0]


@dataclass
class _Bin:
    near: tuple[float, float, int, int] = (math.inf, math.nan, -1, -1)  # h, v, a, b
    any: tuple[float, float, int, int] = (math.inf, math.nan, -1, -1)


class SeparationStream:
    """Feed samples (``add``) and ends (``end``); ``advance`` returns what is complete."""

    def __init__(self, vehicle_ids: list[str], mission: Mission) -> None:
        self.ids = vehicle_ids
        self.h_min = mission.min_separation_m
        self.v_min = mission.min_vertical_separation_m
        self.samples = [_Samples() for _ in vehicle_ids]
        self.done = 0  # pieces 0 .. done − 1 (sample k → k + 1) are judged
        self.bins: dict[int, _Bin] = {}
        self.in_loss: set[tuple[int, int]] = set()  # pairs inside the minima at the last piece
        self.pairs = list(itertools.combinations(range(len(vehicle_ids)), 2))

    def add(self, v: int, t_s: FloatArray, east_m: FloatArray, north_m: FloatArray,
            alt_m: FloatArray) -> None:  # fmt: skip
        if len(t_s):
            s = self.samples[v]
            s.t.append(np.asarray(t_s, np.float64))
            s.xyz.append(np.column_stack((east_m, north_m, alt_m)).astype(np.float64))
            s.n += len(t_s)

    def end(self, v: int) -> None:
        self.samples[v].ended = True

    def _ready(self) -> int:
        """Pieces judged once every vehicle still flying has delivered their second sample."""
        flying = [s.n - 1 for s in self.samples if not s.ended]
        if flying:
            return max(min(flying), self.done)
        return max([s.n - 1 for s in self.samples] + [self.done])

    def advance(self) -> tuple[list[SecondMinimum], list[LossStart]]:
        """Judge every piece now known; the seconds now complete, and the losses that began."""
        upto = self._ready()
        starts: list[LossStart] = []
        if upto > self.done and len(self.ids) > 1:
            starts = self._judge(self.done, upto)
        self.done = upto
        return self._complete(), starts

    def _judge(self, k0: int, k1: int) -> list[LossStart]:
        """Pieces k0 .. k1 − 1 of every pair in the air together."""
        joined = [s.joined() for s in self.samples]
        spans = [t[k0 : min(len(t), k1 + 1)] for t, _ in joined]
        clock = max(spans, key=len)
        for span in spans:  # the vehicles of one run share one clock: check it
            if not np.array_equal(span, clock[: len(span)]):
                raise ValueError("the vehicles' samples are not on one clock")
        if len(clock) < 2:
            return []
        starts: list[LossStart] = []
        for a, b in self.pairs:
            (ta, pa), (tb, pb) = joined[a], joined[b]
            m = min(len(ta), len(tb), k1 + 1)  # both have samples k .. k + 1
            if m - 1 <= k0:
                self.in_loss.discard((a, b))
                continue
            self._pair(a, b, clock[: m - k0], pa[k0:m], pb[k0:m], starts)
        starts.sort(key=lambda s: (s.t_s, s.a, s.b))
        return starts

    def _pair(self, a: int, b: int, t: FloatArray, pa: FloatArray, pb: FloatArray,
              starts: list[LossStart]) -> None:  # fmt: skip
        r = pb - pa  # relative position at each sample: east, north, up
        r0, dr = r[:-1], np.diff(r, axis=0)
        t0, dt = t[:-1], np.diff(t)
        x0, y0, z0 = r0[:, 0], r0[:, 1], r0[:, 2]
        dx, dy, dz = dr[:, 0], dr[:, 1], dr[:, 2]
        # the near interval of each piece: |z0 + τ·dz| < v_min, τ ∈ [0, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            lo_v = np.where(dz != 0, (-self.v_min - z0) / dz, -np.inf)
            hi_v = np.where(dz != 0, (self.v_min - z0) / dz, np.inf)
        lo_v, hi_v = np.minimum(lo_v, hi_v), np.maximum(lo_v, hi_v)
        flat = dz == 0
        inside_flat = np.abs(z0) < self.v_min
        lo_v = np.where(flat, np.where(inside_flat, 0.0, 2.0), np.maximum(lo_v, 0.0))
        hi_v = np.where(flat, np.where(inside_flat, 1.0, -1.0), np.minimum(hi_v, 1.0))
        near = lo_v <= hi_v
        # closest horizontal point on [lo, hi] of |(x0, y0) + τ·(dx, dy)|
        dd = dx * dx + dy * dy
        with np.errstate(divide="ignore", invalid="ignore"):
            tau_star = np.where(dd > 0, -(x0 * dx + y0 * dy) / dd, 0.0)

        def at(tau: FloatArray) -> tuple[FloatArray, FloatArray]:
            h = np.hypot(x0 + tau * dx, y0 + tau * dy)
            return h, np.abs(z0 + tau * dz)

        tau_any = np.clip(tau_star, 0.0, 1.0)
        h_any, v_any = at(tau_any)
        tau_near = np.clip(tau_star, np.where(near, lo_v, 0.0), np.where(near, hi_v, 1.0))
        h_near, v_near = at(tau_near)
        h_near = np.where(near, h_near, np.inf)
        seconds = np.floor(t0 / PERIOD_S + 1e-9).astype(np.int64)  # rising: t0 is
        for h, v, which in ((h_any, v_any, "any"), (h_near, v_near, "near")):
            order = np.lexsort((h, seconds))  # per second, the closest piece first
            first = order[np.concatenate(([True], np.diff(seconds[order]) != 0))]
            for k, i in zip(seconds[first].tolist(), first.tolist(), strict=True):
                if not math.isfinite(h[i]):
                    continue
                bin_ = self.bins.setdefault(k, _Bin())
                if h[i] < getattr(bin_, which)[0]:
                    setattr(bin_, which, (float(h[i]), float(v[i]), a, b))
        # losses: inside both minima somewhere in a piece that did not start inside them
        x1, y1, z1 = x0 + dx, y0 + dy, z0 + dz
        inside_end = (np.abs(z1) < self.v_min) & (np.hypot(x1, y1) <= self.h_min)
        carry = (a, b) in self.in_loss
        before = np.concatenate(([carry], inside_end[:-1]))
        lost = near & (h_near <= self.h_min)
        for i in np.nonzero(lost & ~before)[0].tolist():
            tau = self._first_inside(x0[i], y0[i], dx[i], dy[i], lo_v[i], hi_v[i])
            h_at = math.hypot(x0[i] + tau * dx[i], y0[i] + tau * dy[i])
            v_at = abs(z0[i] + tau * dz[i])
            pa_i = pa[i] + tau * (pa[i + 1] - pa[i])
            pb_i = pb[i] + tau * (pb[i + 1] - pb[i])
            mid = (0.5 * float(pa_i[0] + pb_i[0]), 0.5 * float(pa_i[1] + pb_i[1]))
            starts.append(LossStart(float(t0[i] + tau * dt[i]), self.ids[a], self.ids[b],
                                    float(h_at), float(v_at), mid))  # fmt: skip
        if inside_end[-1]:
            self.in_loss.add((a, b))
        else:
            self.in_loss.discard((a, b))

    def _first_inside(self, x0: float, y0: float, dx: float, dy: float, lo: float,
                      hi: float) -> float:  # fmt: skip
        """The first τ in [lo, hi] with |(x0, y0) + τ·(dx, dy)| ≤ h_min (the caller knows one
        exists): the smaller root of the quadratic, or lo when inside there already."""
        a = dx * dx + dy * dy
        b = 2.0 * (x0 * dx + y0 * dy)
        c = x0 * x0 + y0 * y0 - self.h_min * self.h_min
        if a == 0.0:
            return lo
        enter = (-b - math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
        return min(max(enter, lo), hi)

    def _complete(self) -> list[SecondMinimum]:
        """The seconds whose every piece is judged (all, once no vehicle flies), in order."""
        flying = any(not s.ended for s in self.samples)
        if flying:
            t_next = self._next_piece_start()
            last = math.floor(t_next / PERIOD_S + 1e-9) if t_next is not None else None
        else:
            last = None
        out = []
        for k in sorted(self.bins):
            if last is not None and k >= last:
                break
            bin_ = self.bins.pop(k)
            near_h, near_v, na, nb = bin_.near
            any_h, any_v, aa, ab = bin_.any
            out.append(
                SecondMinimum(
                    k * PERIOD_S,
                    self.ids[na] if na >= 0 else "",
                    self.ids[nb] if nb >= 0 else "",
                    near_h,
                    near_v,
                    self.ids[aa] if aa >= 0 else "",
                    self.ids[ab] if ab >= 0 else "",
                    any_h,
                    any_v,
                )
            )
        return out

    def _next_piece_start(self) -> float | None:
        """The time of the first piece not judged yet (None: none known)."""
        for s in self.samples:
            t, _ = s.joined()
            if len(t) > self.done:
                return float(t[self.done])
        return None

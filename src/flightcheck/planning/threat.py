"""Threat along the pieces of a path: radar exposure (paper's 3-point rule or exact integral) and
SAM threat on the arcs that turn around a site. Vectorised over pieces (rows) and radars.

Radar exposure of a piece is ∫ (R_j/d)⁴ ds summed over radars j: (R/d)⁴ is the received radar
power relative to the detection threshold, so the exposure is in metres flown "as if detected".
``"paper"`` estimates it with the 3-point rule (eq. 44 scaled by R⁴/3):
(L/3)·Σ_j Σ_{L/6, L/2, 5L/6} (R_j/d)⁴; ``"exact"`` uses the closed-form integrals below.
SAM threat (eq. 45–47) made dimensionless by the site's range R_s: ∫ (1 + d/R_s)⁻² ds over an arc
around the site, with d ≤ D (D = the safe circle's diameter), else 0. See docs/model.md.
Many pieces are taken a block at a time (each piece's value does not depend on the others), so
the temporaries stay a few MB whatever the number of pieces and radars.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..scenario.model import ThreatModel

_SERIES_T = 0.1  # below this h/x the tail integral uses its series (no cancellation)
_BLOCK = 1 << 16  # pieces × radars per block: each piece is computed alone, the memory bounded
_NEAR_K = 0.01  # below this (D − r)/(D + r) an arc's exposure uses the series in tan(φ/2)
# A leg passing closer than this to a radar passes over it: its exposure π/(4h³)·R⁴ is beyond any
# float anyway, and h² would underflow to 0 (0/0 in the primitive) below about 1e-160.
_ON_RADAR_M = 1e-100


def _tail(x: np.ndarray, h: np.ndarray) -> np.ndarray:
    """G(x) = ∫_x^∞ ds/(s² + h²)² for x ≥ 0, h ≥ 0, without cancellation.

    With t = h/x ≤ 1: G = q(t)/(2x³), q(t) = (atan t − t/(1 + t²))/t³
    = Σ_{n≥1} (−1)^{n+1}·2n/(2n+1)·t^{2n−2} (series below t = 0.1; q → 2/3 as h → 0, giving
    1/(3x³)). With t > 1: G = π/(4h³) − (x/(x² + h²) + atan(x/h)/h)/(2h²).
    """
    x = np.asarray(x, float)
    h = np.asarray(h, float)
    h = np.where(h < _ON_RADAR_M, 0.0, h)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        far = (h <= x) & (x > 0)  # t ≤ 1
        t = np.where(far, h / np.where(far, x, 1.0), 1.0)
        small = t < _SERIES_T
        t2 = np.where(small, t, 0.0) ** 2
        q_series = np.zeros_like(t2)
        for n in range(8, 0, -1):  # Horner in t²: coefficients (−1)^{n+1}·2n/(2n+1)
            q_series = q_series * t2 + (-1.0) ** (n + 1) * 2 * n / (2 * n + 1)
        tb = np.where(small, 1.0, t)
        q_direct = (np.arctan(tb) - tb / (1 + tb * tb)) / tb**3
        q = np.where(small, q_series, q_direct)
        xs = np.where(far, x, 1.0)
        hs = np.where(far | (h == 0), 1.0, h)
        g_far = q / (2 * xs**3)
        g_near = math.pi / (4 * hs**3) - (x / (x * x + hs * hs) + np.arctan(x / hs) / hs) / (
            2 * hs * hs
        )
        return np.where(far, g_far, np.where(h > 0, g_near, np.inf))


def _line_integral(a: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
    """∫_a^b ds/(s² + h²)² for a ≤ b (h ≥ 0; infinite if h = 0 and 0 ∈ [a, b])."""
    # the parts right of 0 ([max(a,0), max(b,0)]) and left of it, from one call of the tail
    x = np.stack([np.maximum(a, 0.0), np.maximum(b, 0.0), np.maximum(-b, 0.0), np.maximum(-a, 0.0)])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        g = _tail(x, np.broadcast_to(h, x.shape[1:])[None])
        right = np.where(b > 0, g[0] - g[1], 0.0)
        left = np.where(a < 0, g[2] - g[3], 0.0)
        span = right + left
    return np.where(b > a, span, 0.0)


def _blocks(m: int, k: int) -> list[tuple[int, int]]:
    rows = max(1, _BLOCK // max(1, k))
    return [(a, min(m, a + rows)) for a in range(0, m, rows)]


def radar_exposure_lines(
    p: np.ndarray,
    q: np.ndarray,
    radar_pos: np.ndarray,
    radar_range: np.ndarray,
    *,
    model: ThreatModel,
) -> np.ndarray:
    """Radar exposure Σ_j ∫ (R_j/d)⁴ ds of each straight piece p→q (m, 2): (m,) metres.

    Exact: with s along the leg, d² = (s − s0)² + h², and ∫ ds/(s² + h²)² has the primitive
    (1/2h²)·(s/(s² + h²) + atan(s/h)/h), evaluated here in a cancellation-free tail form.
    """
    p, q = np.asarray(p, float).reshape(-1, 2), np.asarray(q, float).reshape(-1, 2)
    rp = np.asarray(radar_pos, float).reshape(-1, 2)
    r4 = np.asarray(radar_range, float).reshape(-1) ** 4
    m = len(p)
    if m == 0 or len(rp) == 0:
        return np.zeros(m)
    if m * len(rp) > _BLOCK:
        return np.concatenate(
            [
                radar_exposure_lines(p[a:b], q[a:b], rp, radar_range, model=model)
                for a, b in _blocks(m, len(rp))
            ]
        )
    v = q - p
    L = np.hypot(v[:, 0], v[:, 1])
    if model == "paper":
        total = np.zeros(m)
        for f in (1 / 6, 1 / 2, 5 / 6):
            x = p + f * v
            d2 = (x[:, None, 0] - rp[None, :, 0]) ** 2 + (x[:, None, 1] - rp[None, :, 1]) ** 2
            with np.errstate(divide="ignore"):
                total += np.sum(r4[None, :] / (d2 * d2), axis=1)
        return L / 3 * total
    with np.errstate(invalid="ignore", divide="ignore"):
        Ls = np.where(L > 0, L, 1.0)
        ux, uy = v[:, 0] / Ls, v[:, 1] / Ls
    wx = rp[None, :, 0] - p[:, 0, None]
    wy = rp[None, :, 1] - p[:, 1, None]
    s0 = wx * ux[:, None] + wy * uy[:, None]
    h = np.abs(wx * uy[:, None] - wy * ux[:, None])
    integral = _line_integral(-s0, L[:, None] - s0, h)
    # a leg through a radar (h → 0) has an infinite exposure, ∫ds/d⁴ diverging: inf, not a warning
    with np.errstate(over="ignore"):
        return np.where(L > 0, np.sum(r4[None, :] * integral, axis=1), 0.0)


def _arc_primitive(
    x: np.ndarray, a: np.ndarray, b: np.ndarray, dr: np.ndarray, sr: np.ndarray
) -> np.ndarray:
    """A continuous primitive of 1/(a + b·cos x)² (a > b ≥ 0), with a − b = dr², a + b = sr².

    ∫ dx/(a + b cos x)² = −(b/w²)·sin x/(a + b cos x) + (a/w²)·∫ dx/(a + b cos x), w = √(a² − b²),
    and ∫ dx/(a + b cos x) = (2/w)·atan(k·tan(x/2)), k = √((a − b)/(a + b)), written continuously
    as (2/w)·(x/2 − atan((1 − k) sin x / ((1 + k) + (1 − k) cos x))).
    """
    w = dr * sr
    k = dr / sr
    sx, cx = np.sin(x), np.cos(x)
    first = np.arctan((1 - k) * sx / ((1 + k) + (1 - k) * cx))
    inv = (2 / w) * (x / 2 - first)
    return -(b / (w * w)) * sx / (a + b * cx) + (a / (w * w)) * inv


def radar_exposure_arcs(
    center: np.ndarray,
    radius: np.ndarray,
    start_angle: np.ndarray,
    sweep: np.ndarray,
    sign: np.ndarray,
    radar_pos: np.ndarray,
    radar_range: np.ndarray,
    *,
    model: ThreatModel,
    turn_step_rad: float,
) -> np.ndarray:
    """Radar exposure Σ_j ∫ (R_j/d)⁴ ds of each arc (m rows): (m,) metres.

    Exact: d² = r² + D² + 2rD·cos(θ − θ_v) with D = |c − radar| and θ_v the polar angle of
    c − radar, so ds = r dθ and the integral is the closed form of ``_arc_primitive``.
    Paper: the 3-point rule on each turning step (the paper applies eq. 44 to every step), the
    arc cut into ceil(sweep/turn_step) equal steps.
    """
    c = np.asarray(center, float).reshape(-1, 2)
    r = np.asarray(radius, float).reshape(-1)
    a0 = np.asarray(start_angle, float).reshape(-1)
    sw = np.asarray(sweep, float).reshape(-1)
    sg = np.asarray(sign, float).reshape(-1)
    rp = np.asarray(radar_pos, float).reshape(-1, 2)
    r4 = np.asarray(radar_range, float).reshape(-1) ** 4
    m = len(c)
    if m == 0 or len(rp) == 0:
        return np.zeros(m)
    blocks = _arc_blocks(sw, len(rp), model, turn_step_rad)
    if len(blocks) > 1:
        return np.concatenate(
            [
                radar_exposure_arcs(
                    c[a:b],
                    r[a:b],
                    a0[a:b],
                    sw[a:b],
                    sg[a:b],
                    rp,
                    radar_range,
                    model=model,
                    turn_step_rad=turn_step_rad,
                )
                for a, b in blocks
            ]
        )
    if model == "paper":
        return _arcs_paper(c, r, a0, sw, sg, rp, r4, turn_step_rad)
    return _arcs_exact(c, r, a0, sw, sg, rp, r4)


def _paper_steps(sw: np.ndarray, turn_step_rad: float) -> np.ndarray:
    """The paper's turning steps per arc: ceil(sweep/turn_step), at least one."""
    step = min(turn_step_rad, math.pi / 2)
    return np.maximum(1, np.ceil(sw / step - 1e-12)).astype(int)


def _arc_blocks(
    sw: np.ndarray, n_radars: int, model: ThreatModel, turn_step_rad: float
) -> list[tuple[int, int]]:
    """Row blocks of arcs computed together: about ``_BLOCK`` arcs × radars (the paper's rule:
    turning steps × radars) each."""
    m = len(sw)
    if model != "paper":
        return _blocks(m, n_radars)
    cum = np.cumsum(_paper_steps(sw, turn_step_rad)) * n_radars
    cuts = np.searchsorted(cum, np.arange(1, int(cum[-1]) // _BLOCK + 1) * _BLOCK)
    bounds = sorted({0, m, *(int(x) for x in cuts if 0 < x < m)})
    return list(itertools.pairwise(bounds))


def _arcs_paper(
    c: np.ndarray,
    r: np.ndarray,
    a0: np.ndarray,
    sw: np.ndarray,
    sg: np.ndarray,
    rp: np.ndarray,
    r4: np.ndarray,
    turn_step_rad: float,
) -> np.ndarray:
    """The 3-point rule (eq. 44) on every turning step of each arc, summed per arc."""
    m = len(c)
    n = _paper_steps(sw, turn_step_rad)
    row = np.repeat(np.arange(m), n)
    k = np.arange(len(row)) - np.repeat(np.cumsum(n) - n, n)
    theta = sw[row] / n[row]
    total = np.zeros(len(row))
    for f in (1 / 6, 1 / 2, 5 / 6):
        ang = a0[row] + sg[row] * theta * (k + f)
        x = c[row] + r[row, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        d2 = (x[:, None, 0] - rp[None, :, 0]) ** 2 + (x[:, None, 1] - rp[None, :, 1]) ** 2
        with np.errstate(divide="ignore"):
            total += np.sum(r4[None, :] / (d2 * d2), axis=1)
    piece = r[row] * theta / 3 * total
    return np.bincount(row, weights=piece, minlength=m)


def _arcs_exact(
    c: np.ndarray,
    r: np.ndarray,
    a0: np.ndarray,
    sw: np.ndarray,
    sg: np.ndarray,
    rp: np.ndarray,
    r4: np.ndarray,
) -> np.ndarray:
    """The closed-form integral of each arc (``_arc_primitive``; its series close to a radar)."""
    vx = c[:, None, 0] - rp[None, :, 0]
    vy = c[:, None, 1] - rp[None, :, 1]
    D = np.hypot(vx, vy)
    thv = np.arctan2(vy, vx)
    rr = r[:, None]
    a = rr * rr + D * D
    b = 2 * rr * D
    dr = np.abs(D - rr)
    sr = D + rr
    lo = np.where(sg > 0, a0, a0 - sw)[:, None] - thv  # integrate θ upwards from the lower end
    hi = lo + sw[:, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        val = _arc_primitive(hi, a, b, dr, sr) - _arc_primitive(lo, a, b, dr, sr)
        # the arc passes over the point nearest the radar (φ = π mod 2π)?
        passes = np.floor((hi - math.pi) / math.tau) > np.floor((lo - math.pi) / math.tau)
        k = dr / sr
        val = np.where((k == 0) & passes, np.inf, val)  # a radar on the arc itself
        near = np.nonzero((k < _NEAR_K) & ~passes)
        if len(near[0]):
            swb = np.broadcast_to(sw[:, None], lo.shape)
            series = _arc_series(lo[near], swb[near], dr[near], sr[near])
            val[near] = np.where(np.isfinite(series), series, val[near])
    return np.sum(r4[None, :] * rr * val, axis=1)


def _arc_series(lo: np.ndarray, sweep: np.ndarray, dr: np.ndarray, sr: np.ndarray) -> np.ndarray:
    """∫ dφ/(a + b cos φ)² over [lo, lo + sweep] (not containing π mod 2π) for a radar close to
    the circle (small k = dr/sr), where the closed form loses digits to cancellation.

    With τ = tan(φ/2): a + b cos φ = cos²(φ/2)·(sr² + dr²τ²), so the integral is
    ∫ 2(1 + τ²)/(sr² + dr²τ²)² dτ = (2/sr⁴)·∫ (1 + τ²)·Σ_n (−1)^n (n+1) (kτ)^{2n} dτ, summed
    term by term (exact polynomials, alternating and small) while (kτ)² ≤ 0.01; NaN elsewhere.
    """
    phi0 = np.mod(lo + math.pi, math.tau) - math.pi
    t0, t1 = np.tan(phi0 / 2), np.tan((phi0 + sweep) / 2)
    k = dr / sr
    ok = (np.maximum(np.abs(t0), np.abs(t1)) * k) ** 2 <= 0.01

    def prim(t: np.ndarray) -> np.ndarray:
        out = np.zeros_like(t)
        kt2 = (k * t) ** 2
        p = np.ones_like(t)  # (kτ)^{2n}
        for n in range(12):
            out += (-1.0) ** n * (n + 1) * p * (t / (2 * n + 1) + t**3 / (2 * n + 3))
            p = p * kt2
        return out

    val = 2 * (prim(t1) - prim(t0)) / sr**4
    return np.where(ok, val, np.nan)


def sam_threat_arcs(
    radius: np.ndarray,
    sweep: np.ndarray,
    sam_range: np.ndarray,
    safe_radius: np.ndarray,
) -> np.ndarray:
    """SAM threat of arcs that turn around their own site at distance d = r (m rows).

    Eq. 45 made dimensionless by the site's range: δ(d) = (1 + d/R_s)⁻² for d ≤ D (D = the safe
    circle's diameter, as in the paper), else 0; eq. 46–47 sum it over the turning steps, which
    on a circle round the site is the same as the integral ∫ δ ds = r·sweep·δ(r). Only the site
    being turned around counts (the paper's rule); ``sam_range`` ≤ 0 marks a circle that is no
    SAM's (a Dubins start circle): threat 0.
    """
    r = np.asarray(radius, float)
    sw = np.asarray(sweep, float)
    R = np.asarray(sam_range, float)
    D = 2 * np.asarray(safe_radius, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where((R > 0) & (r <= D), (1 + r / np.where(R > 0, R, 1.0)) ** -2, 0.0)
    return r * sw * delta

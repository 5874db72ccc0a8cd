"""An independent high-precision reference for the ray / trilinear-cell first root.

A gray-level 2x2x2 volume in ``trilinear_vertex`` mode has exactly one cell between its samples,
``[0, 1]^3``, whose trilinear interpolant takes the 8 samples at its corners. A ray starting inside
that cell (``t_min = 0``) with ``t_max`` at most its exit is solved by the core in that one cell:
the core's answer is its first root of ``g(s) = f(u0 + s d) - thr`` on ``[0, t_max]``.

The reference builds ``g`` from the exact binary values of the inputs (``fractions.Fraction``:
no rounding at all), then finds its real roots with ``mpmath.polyroots`` at 60 significant digits
and classifies each case by ``g_max``, the exact maximum of ``g`` over ``[0, t_max]``:

* ``g_max >= MARGIN * scale``: a crossing with margin above double precision -- the core must hit,
  no later than the first ``s`` where ``g`` reaches ``MARGIN * scale``;
* ``g_max <= -MARGIN * scale``: no crossing -- the core must miss;
* in between (a tangency within rounding of the threshold): either answer is allowed, but a hit
  must lie within rounding of a point where ``g`` is within ``MARGIN * scale`` of 0.

``scale = max |corner value| + |thr|``; ``MARGIN = 1e-12`` (the core evaluates g with an error of a
few ulps of ``scale``, ~1e-15; 1e-12 leaves three orders of magnitude).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import mpmath
import numpy as np

MARGIN = 1e-12
DPS = 60


def exact_cubic(v, u0, d, thr):
    """Coefficients (c0, c1, c2, c3) of g(s) = T(u0 + s d) - thr, exact rationals.

    v: 8 corner values, v[a + 2b + 4c] at corner (a, b, c) (the core's order, = sample [a, b, c])."""
    V = [Fraction(float(x)) for x in v]
    ux, uy, uz = (Fraction(float(x)) for x in u0)
    dx, dy, dz = (Fraction(float(x)) for x in d)
    # linear factors per axis: (1 - u - s d) and (u + s d) as polynomials in s
    X = [(1 - ux, -dx), (ux, dx)]
    Y = [(1 - uy, -dy), (uy, dy)]
    Z = [(1 - uz, -dz), (uz, dz)]

    def mul(p, q):
        out = [Fraction(0)] * (len(p) + len(q) - 1)
        for i, a in enumerate(p):
            for j, b in enumerate(q):
                out[i + j] += a * b
        return out

    g = [Fraction(0)] * 4
    for c in range(2):
        for b in range(2):
            for a in range(2):
                term = mul(mul(list(X[a]), list(Y[b])), list(Z[c]))
                for k, t in enumerate(term):
                    g[k] += V[a + 2 * b + 4 * c] * t
    g[0] -= Fraction(float(thr))
    return g


def _mp(x):
    return mpmath.mpf(x.numerator) / x.denominator


@dataclass
class Truth:
    first_root: object  # mpf or None: the first s in [0, S] with g(s) >= 0
    g_max: object  # mpf: max of g over [0, S]
    s_margin: object  # mpf or None: first s where g >= MARGIN * scale
    slope: object  # mpf: |g'| at the first root (0 for a start inside)
    scale: float
    n_roots: int  # real roots in (0, S]


def _eval(c, s):
    return ((c[3] * s + c[2]) * s + c[1]) * s + c[0]


def _real_roots(c, lo, hi):
    """Real roots of the polynomial with mpf coefficients c (low -> high) in [lo, hi]."""
    cc = list(c)
    while len(cc) > 1 and cc[-1] == 0:
        cc.pop()
    if len(cc) <= 1:
        return []
    if len(cc) == 2:
        return [x for x in [-cc[0] / cc[1]] if lo <= x <= hi]
    for extra, steps in ((60, 80), (200, 400), (600, 2000)):
        try:
            roots = mpmath.polyroots(cc, maxsteps=steps, extraprec=extra, asc=True)
            break
        except mpmath.libmp.libhyper.NoConvergence:
            continue
    else:
        raise RuntimeError(f"polyroots did not converge for {cc}")
    tol = mpmath.mpf(10) ** (-(DPS // 2))
    out = []
    for r in roots:
        r = mpmath.mpmathify(r)
        if abs(mpmath.im(r)) <= tol * (1 + abs(r)):
            x = mpmath.re(r)
            if lo - tol <= x <= hi + tol:
                out.append(min(max(x, lo), hi))
    return sorted(out)


def truth(v, u0, d, thr, S) -> Truth:
    with mpmath.workdps(DPS):
        g = [_mp(x) for x in exact_cubic(v, u0, d, thr)]
        S = _mp(Fraction(float(S)))
        scale = float(np.max(np.abs(v)) + abs(thr))
        m = mpmath.mpf(MARGIN) * scale
        deriv = [g[1], 2 * g[2], 3 * g[3]]
        crit = _real_roots(deriv + [mpmath.mpf(0)], mpmath.mpf(0), S)
        pts = [mpmath.mpf(0), S] + crit
        g_max = max(_eval(g, p) for p in pts)
        roots = [r for r in _real_roots(g, mpmath.mpf(0), S) if r > 0]
        if _eval(g, 0) >= 0:
            first, slope = mpmath.mpf(0), mpmath.mpf(0)
        elif roots:
            first = roots[0]
            slope = abs(deriv[0] + first * (deriv[1] + first * deriv[2]))
        else:
            first, slope = None, mpmath.mpf(0)
        # first s where g >= m: a root of g - m
        gm = list(g)
        gm[0] -= m
        if _eval(gm, 0) >= 0:
            s_margin = mpmath.mpf(0)
        else:
            rm = [r for r in _real_roots(gm, mpmath.mpf(0), S) if r > 0]
            s_margin = rm[0] if rm else None
        return Truth(first, g_max, s_margin, slope, scale, len(roots))


def local_max(v, u0, d, thr, S):
    """(s, g(s)) of the largest interior local maximum of g on (0, S), or None."""
    with mpmath.workdps(DPS):
        g = [_mp(x) for x in exact_cubic(v, u0, d, thr)]
        deriv = [g[1], 2 * g[2], 3 * g[3]]
        best = None
        for s in _real_roots(deriv + [mpmath.mpf(0)], mpmath.mpf(0), _mp(Fraction(float(S)))):
            curv = 2 * g[2] + 6 * g[3] * s
            if 0 < s and curv < 0:
                val = _eval(g, s)
                if best is None or val > best[1]:
                    best = (s, val)
        return best


def cell_exit(u0, d):
    """Ray parameter at which u0 + s d leaves [0, 1]^3 (float64, conservative: never past it)."""
    s = np.inf
    for k in range(3):
        if d[k] > 0:
            s = min(s, (1.0 - u0[k]) / d[k])
        elif d[k] < 0:
            s = min(s, -u0[k] / d[k])
    return float(np.nextafter(s, 0.0))


def volume_of(v):
    """2x2x2 sample array whose [a, b, c] sample is corner value v[a + 2b + 4c]."""
    out = np.empty((2, 2, 2))
    for c in range(2):
        for b in range(2):
            for a in range(2):
                out[a, b, c] = v[a + 2 * b + 4 * c]
    return out


def random_problem(rng, kind="random"):
    """(v, u0, d, thr, S): a random cell, a ray from inside it (largest |d| component = 1)."""
    v = rng.uniform(-1, 1, size=8) * 10.0 ** rng.uniform(-3, 3)
    if kind == "binary":
        v = rng.integers(0, 2, size=8).astype(float)
    u0 = rng.uniform(0.02, 0.98, size=3)
    d = rng.normal(size=3)
    if rng.random() < 0.25:
        d[rng.integers(0, 3)] = 0.0
    d = d / np.abs(d).max()
    thr = float(np.quantile(v, rng.uniform(0.2, 0.8))) if kind != "binary" else 0.5
    S = cell_exit(u0, d) * (1.0 if rng.random() < 0.7 else rng.uniform(0.2, 1.0))
    return v, u0, d, thr, S


def three_root_problem(rng):
    """(v, u0, d, thr, S): corner values solved (least norm) so that g along the ray is a chosen
    cubic k (s - r1)(s - r2)(s - r3) with three separated roots inside the window."""
    u0 = rng.uniform(0.0, 0.2, size=3)
    d = rng.uniform(0.6, 1.0, size=3)
    d /= np.abs(d).max()
    S = cell_exit(u0, d)
    M = np.zeros((4, 8))
    for j in range(8):
        e = np.zeros(8)
        e[j] = 1.0
        M[:, j] = [float(c) for c in exact_cubic(e, u0, d, 0.0)]
    while True:
        r = np.sort(rng.uniform(0.1, 0.9, size=3)) * S
        if np.min(np.diff(r)) > 0.08 * S:
            break
    k = 10.0 ** rng.uniform(0, 2)
    target = k * np.array([-r[0] * r[1] * r[2], r[0] * r[1] + r[0] * r[2] + r[1] * r[2], -(r[0] + r[1] + r[2]), 1.0])
    v = np.linalg.lstsq(M, target, rcond=None)[0]
    return v, u0, d, 0.0, S

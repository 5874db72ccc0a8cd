// The surface inside one cell: the exact first root of the ray's cubic in a trilinear cell.
//
// Along a ray u(s) = u0 + s * du (cell-local coordinates, the cell is [0,1]^3) the trilinear
// interpolant of the 8 corner values is a cubic g(s). The first s in [0, S] with g(s) >= thr is
// found by splitting [0, S] at the roots of g' (so every piece is monotone: two crossings close
// together, or a tangency, cannot hide inside one piece), taking the first piece whose ends
// change sign from below to at-or-above the threshold, and refining it by safeguarded Newton
// (bisection whenever Newton leaves the bracket) to full double precision.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <glm/vec3.hpp>

namespace cdray {

using glm::dvec3;

struct Cubic {
    double c0 = 0, c1 = 0, c2 = 0, c3 = 0;  // g(s) = c0 + c1 s + c2 s^2 + c3 s^3
    double operator()(double s) const { return ((c3 * s + c2) * s + c1) * s + c0; }
    double slope(double s) const { return (3.0 * c3 * s + 2.0 * c2) * s + c1; }
};

// 2^-e for m = f 2^e with f in [0.5, 1) (frexp's exponent), 1 for m = 0 or not finite: the power of
// two that brings m into [0.5, 1). From the exponent bits when both m and the result are normal
// doubles (m in [2^-1022, 2^1022)), else by frexp / ldexp (the same value, slower).
inline double inverse_binade(double m) {
    std::uint64_t bits;
    std::memcpy(&bits, &m, sizeof bits);
    const int biased = int((bits >> 52) & 0x7ff);
    if (biased >= 1 && biased <= 2044) {
        const std::uint64_t k_bits = std::uint64_t(2045 - biased) << 52;
        double k;
        std::memcpy(&k, &k_bits, sizeof k);
        return k;
    }
    int ex = 0;
    if (m > 0.0 && std::isfinite(m)) std::frexp(m, &ex);
    return std::ldexp(1.0, -ex);
}

// Corner values v[a + 2 b + 4 c] at local corner (a, b, c).
struct Trilinear {
    double v[8];

    // The largest value and the largest magnitude, as balanced trees of max (no branches, three
    // dependent steps instead of eight).
    double max_value() const {
        return std::max(std::max(std::max(v[0], v[1]), std::max(v[2], v[3])),
                        std::max(std::max(v[4], v[5]), std::max(v[6], v[7])));
    }
    double max_magnitude() const {
        double a[8];
        for (int i = 0; i < 8; ++i) a[i] = std::abs(v[i]);
        return std::max(std::max(std::max(a[0], a[1]), std::max(a[2], a[3])),
                        std::max(std::max(a[4], a[5]), std::max(a[6], a[7])));
    }

    double eval(const dvec3& u) const {
        const double x0 = 1 - u.x, y0 = 1 - u.y, z0 = 1 - u.z;
        const double a00 = v[0] * x0 + v[1] * u.x, a10 = v[2] * x0 + v[3] * u.x;
        const double a01 = v[4] * x0 + v[5] * u.x, a11 = v[6] * x0 + v[7] * u.x;
        return (a00 * y0 + a10 * u.y) * z0 + (a01 * y0 + a11 * u.y) * u.z;
    }

    dvec3 gradient(const dvec3& u) const {
        const double x0 = 1 - u.x, y0 = 1 - u.y, z0 = 1 - u.z;
        const double gx =
            ((v[1] - v[0]) * y0 + (v[3] - v[2]) * u.y) * z0 + ((v[5] - v[4]) * y0 + (v[7] - v[6]) * u.y) * u.z;
        const double gy =
            ((v[2] - v[0]) * x0 + (v[3] - v[1]) * u.x) * z0 + ((v[6] - v[4]) * x0 + (v[7] - v[5]) * u.x) * u.z;
        const double gz =
            ((v[4] - v[0]) * x0 + (v[5] - v[1]) * u.x) * y0 + ((v[6] - v[2]) * x0 + (v[7] - v[3]) * u.x) * u.y;
        return {gx, gy, gz};
    }

    // The cubic g(s) = T(u0 + s du) - thr, built by multiplying the linear factors axis by axis.
    // With `scale`, the values are first scaled by a power of two (exact) that brings the largest of
    // them and the threshold near 1, so that products in the coefficients and the derivative's
    // discriminant neither underflow nor overflow for gray levels of any magnitude; the roots do
    // not change. Label fields (values in [0, 1], threshold 0.5) need no scaling.
    Cubic along(const dvec3& u0, const dvec3& du, double thr, bool scale = true) const {
        double w[8];
        if (scale) {
            const double m = std::max(std::abs(thr), max_magnitude());
            const double k = inverse_binade(m);
            for (int i = 0; i < 8; ++i) w[i] = v[i] * k;
            thr *= k;
        } else {
            for (int i = 0; i < 8; ++i) w[i] = v[i];
        }
        // x: A_bc(s) = p + q s for the four x-edges (b, c).
        double p[4], q[4];
        for (int e = 0; e < 4; ++e) {
            const double lo = w[2 * e], d = w[2 * e + 1] - lo;
            p[e] = lo + d * u0.x;
            q[e] = d * du.x;
        }
        // y: B_c(s) = A_0c + (A_1c - A_0c) (u0.y + s du.y), quadratic.
        double b0[2], b1[2], b2[2];
        for (int c = 0; c < 2; ++c) {
            const double P0 = p[2 * c], Q0 = q[2 * c];
            const double dp = p[2 * c + 1] - P0, dq = q[2 * c + 1] - Q0;
            b0[c] = P0 + dp * u0.y;
            b1[c] = Q0 + dp * du.y + dq * u0.y;
            b2[c] = dq * du.y;
        }
        // z: C(s) = B_0 + (B_1 - B_0) (u0.z + s du.z), cubic.
        const double e0 = b0[1] - b0[0], e1 = b1[1] - b1[0], e2 = b2[1] - b2[0];
        Cubic g;
        g.c0 = b0[0] + e0 * u0.z - thr;
        g.c1 = b1[0] + e0 * du.z + e1 * u0.z;
        g.c2 = b2[0] + e1 * du.z + e2 * u0.z;
        g.c3 = e2 * du.z;
        return g;
    }
};

// Roots of the derivative 3 c3 s^2 + 2 c2 s + c1 strictly inside (0, S), sorted; returns count.
inline int slope_roots(const Cubic& g, double S, double out[2]) {
    const double a = 3.0 * g.c3, b = 2.0 * g.c2, c = g.c1;
    int n = 0;
    double r[2];
    if (a == 0.0) {
        if (b != 0.0) r[n++] = -c / b;
    } else {
        const double disc = b * b - 4.0 * a * c;
        if (disc >= 0.0) {
            // Numerically stable pair (no cancellation between -b and sqrt(disc)).
            const double sq = std::sqrt(disc);
            const double qq = -0.5 * (b + std::copysign(sq, b));
            if (qq != 0.0) {
                r[n++] = qq / a;
                r[n++] = c / qq;
            } else {
                r[n++] = 0.0;  // b == 0 and disc == 0: a double root at 0
            }
        }
    }
    int m = 0;
    for (int i = 0; i < n; ++i)
        if (r[i] > 0.0 && r[i] < S) out[m++] = r[i];
    if (m == 2 && out[0] > out[1]) std::swap(out[0], out[1]);
    return m;
}

// Refine a root of g in [lo, hi] with g(lo) < 0 <= g(hi) and only this root in between: start
// from the secant through the bracket ends (regula falsi), then Newton, kept inside the bracket
// (bisection whenever a Newton step would leave it). Stops when the bracket is within a few ulps
// of s, or after a Newton step shorter than 2^-30 of the cell: near a simple root Newton's error
// after such a step is of the order of its square, far below double precision of s, so one more
// step would only confirm it. (At a near-tangent root, whose position rounding moves anyway, the
// error is larger by the root's condition number.)
// g_lo, g_hi: g(lo) and g(hi), which the caller has already evaluated.
inline double refine_root(const Cubic& g, double lo, double hi, double g_lo, double g_hi) {
    double s = g_hi > g_lo ? lo + (hi - lo) * (-g_lo / (g_hi - g_lo)) : 0.5 * (lo + hi);
    if (!(s > lo && s < hi)) s = 0.5 * (lo + hi);
    for (int it = 0; it < 200; ++it) {
        const double v = g(s);
        if (v == 0.0) return s;  // on the root (Newton would stay put, bisection would crawl)
        if (v < 0.0)
            lo = s;
        else
            hi = s;
        const double tol = 4.0 * 2.220446049250313e-16 * std::max(1.0, std::abs(s));
        if (hi - lo <= tol) return hi;
        const double d = g.slope(s);
        double next = d != 0.0 ? s - v / d : 0.5 * (lo + hi);
        if (!(next >= lo && next <= hi))
            next = 0.5 * (lo + hi);  // keep Newton inside the bracket
        else if (std::abs(next - s) <= 0x1p-30 * std::max(1.0, std::abs(s)))
            return next;
        s = next;
    }
    return s;
}

inline double refine_root(const Cubic& g, double lo, double hi) { return refine_root(g, lo, hi, g(lo), g(hi)); }

// First s in [0, S] where g(s) >= 0; false when there is none.
//
// touch_eps > 0 marks s = 0 as a face the ray crossed from a neighbouring cell. A value there
// that reaches the threshold by no more than touch_eps (the rounding error of evaluating g) and
// falls below it into the cell is a tangential touch of a surface the previous cell ended on:
// it is passed over (touches may be reported or not, docs/api.md), since its normal, taken from
// this cell's gradient, would face along the ray. The first cell of a ray passes 0 (start-inside
// rule: at or above the threshold at t_min is a hit).
inline bool first_root(const Cubic& g, double S, double& s_out, double touch_eps = 0.0) {
    double g_lo = g(0.0);
    if (g_lo >= 0.0) {
        if (!(g_lo <= touch_eps && g.slope(0.0) < 0.0)) {
            s_out = 0.0;
            return true;
        }
        g_lo = -touch_eps;  // a touch: search on as if just below the threshold
    }
    if (!(S > 0.0)) return false;
    // The Bernstein coefficients of g on [0, S] bound it (convex hull) and count its roots there
    // (no more than their sign changes, and of the same parity): all below zero means no root,
    // one sign change means exactly one, bracketed by [0, S]. Only more changes need the split at
    // the roots of g' (a square root and more evaluations). (Not after a touch at s = 0, whose
    // g(0) >= 0 is only treated as below the threshold.)
    if (g.c0 < 0.0) {
        const double a1 = g.c1 * S, a2 = g.c2 * S * S;
        const double b1 = g.c0 + a1 * (1.0 / 3.0);
        const double b2 = g.c0 + a1 * (2.0 / 3.0) + a2 * (1.0 / 3.0);
        const double b3 = g(S);
        const int changes = int(b1 >= 0.0) + int((b2 >= 0.0) != (b1 >= 0.0)) + int((b3 >= 0.0) != (b2 >= 0.0));
        if (changes == 0) return false;  // g_lo < 0 here, so all are below zero
        // One change: one root, bracketed by [0, S], unless g(S) is within the rounding of its
        // evaluation of zero. Then a second root may sit at S itself (the ray leaves the cell
        // where the field has come back down to the threshold), the evaluated b3 >= 0 hides it,
        // and the regula-falsi start, landing within rounding of S, can take it for the first
        // (found by bench/stability.py: a grazing ray in a gray plateau, whose rising root was
        // then passed over). The split at g's turning points below isolates the rising root.
        if (changes == 1) {
            const double noise = 16.0 * 2.220446049250313e-16 *
                                 (std::abs(g.c0) + std::abs(a1) + std::abs(a2) + std::abs(g.c3 * S * S * S));
            if (b3 > noise) {
                s_out = refine_root(g, 0.0, S, g.c0, b3);  // (g(0) is c0 exactly)
                return true;
            }
        }
    }
    double split[2];
    const int m = slope_roots(g, S, split);
    double lo = 0.0;
    for (int i = 0; i <= m; ++i) {
        const double hi = i < m ? split[i] : S;
        const double g_hi = g(hi);
        if (g_lo < 0.0 && g_hi >= 0.0) {
            s_out = refine_root(g, lo, hi);
            return true;
        }
        lo = hi;
        g_lo = g_hi;
    }
    return false;
}

}  // namespace cdray

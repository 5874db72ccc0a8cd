// Discrete ray traversal over a grid of cells: FVT and the chessboard-distance (CD) variants.
//
// Every traversal walks a GridRay (ray.hpp: mirrored grid coordinates, all r >= 0) and keeps the
// grid element `off` of the current cell's sample as a running offset (one add per axis moved).
// A visitor answers two questions for each visited cell G:
//     index_t jump(const Cell& G, index_t off)   n >= 1: no surface in the cube of radius n - 1
//                                                 around G, the ray may jump; 0: test the cell
//     int test(const Cell& G, index_t off, int face, bool first)
//                                                 -1: hit (the visitor holds it), 0: stop without
//                                                 a hit (the cell starts past t1), 1: no surface
//                                                 in this cell, go on one cell
// jump() gets the real cell only from a visitor that declares `static constexpr bool reads_cell =
// true` (the coherence witness); FVT passes the others an empty cell (jump_reads_cell below).
// The cell's entry parameter is `entry_t(R, G, face, first)` (ray.hpp), computed by the visitor
// only when it tests a cell, never on the hot path of empty cells. The visitor owns the surface
// test and the distance look-up (visit.hpp); the traversal only steps.
//
// Termination: every step adds n >= 1 to one coordinate and never decreases another, and the
// traversal ends once a coordinate passes its last cell, so a ray takes at most step_bound(R)
// steps (ray.hpp). Any non-finite or runaway entry coordinate ends the ray (see `advance`). A hang
// is impossible.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "cdray/ray.hpp"

namespace cdray {

// Axis of the smallest of three values; ties go to the lower axis (x before y before z).
// Written as selects so that the compiler can use conditional moves (the branch would be a coin
// flip on most steps of an FVT walk).
inline int argmin3(double a, double b, double c) {
    const int ab = b < a ? 1 : 0;
    const double m = b < a ? b : a;
    return c < m ? 2 : ab;
}
inline int argmin3(const double v[3]) { return argmin3(v[0], v[1], v[2]); }

inline bool past_limit(const Cell& G, const GridRay& R) {
    return G[0] > R.lim[0] || G[1] > R.lim[1] || G[2] > R.lim[2];
}

// The step count of one walk, kept in a register and added to the caller's on every return (a
// count in the caller's memory would be reloaded after every code load: a uint8 code may alias it).
struct StepCount {
    std::uint32_t& out;
    std::uint32_t n = 0;
    explicit StepCount(std::uint32_t& o) : out(o) {}
    StepCount(const StepCount&) = delete;
    StepCount& operator=(const StepCount&) = delete;
    ~StepCount() { out += n; }
    void operator++() { ++n; }
};

// Whether a visitor's jump() reads the cell (only the coherence witness's does): when it does
// not, FVT builds the cell only for the cells it tests.
template <class V, class = void>
struct jump_reads_cell : std::false_type {};
template <class V>
struct jump_reads_cell<V, std::void_t<decltype(V::reads_cell)>> : std::bool_constant<V::reads_cell> {};

// FVT, the incremental walk of Amanatides & Woo (Cleary & Wyvill's decision variables): one cell
// per step, to the neighbour across the face the ray leaves through. The crossing parameters
// t_next advance by t_delta = 1 / r, the cell offset by one signed stride; nothing is divided or
// recomputed per step. Only the axis stepped can pass its limit, so one counter per axis ends the
// walk.
template <class Visitor>
bool traverse_fvt(const GridRay& R, Visitor& visit, std::uint32_t& step_count) {
    // The cell is kept only as the cells left per axis (G = lim - left): the loop's state is
    // registers.
    StepCount steps(step_count);
    index_t off = R.off;
    int face = R.face;
    bool first = true;
    const double ix = R.inv[0], iy = R.inv[1], iz = R.inv[2];
    const index_t sx = R.ss[0], sy = R.ss[1], sz = R.ss[2];
    double tx = R.r[0] > 0.0 ? (double(R.start[0]) + 1.0 - R.o[0]) * ix : kInf;
    double ty = R.r[1] > 0.0 ? (double(R.start[1]) + 1.0 - R.o[1]) * iy : kInf;
    double tz = R.r[2] > 0.0 ? (double(R.start[2]) + 1.0 - R.o[2]) * iz : kInf;
    index_t left_x = R.lim[0] - R.start[0], left_y = R.lim[1] - R.start[1], left_z = R.lim[2] - R.start[2];
    for (;;) {
        ++steps;
        auto cell = [&] { return Cell{R.lim[0] - left_x, R.lim[1] - left_y, R.lim[2] - left_z}; };
        if (visit.jump(jump_reads_cell<Visitor>::value ? cell() : Cell{}, off) == 0) {
            const int res = visit.test(cell(), off, face, first);
            if (res <= 0) return res < 0;
        }
        first = false;
        // Two compares per step; ties go to the lower axis (as argmin3).
        int a;
        if (tx <= ty)
            a = tx <= tz ? 0 : 2;
        else
            a = ty <= tz ? 1 : 2;
        if (a == 0) {
            if (left_x-- == 0) return false;
            off += sx;
            tx += ix;
        } else if (a == 1) {
            if (left_y-- == 0) return false;
            off += sy;
            ty += iy;
        } else {
            if (left_z-- == 0) return false;
            off += sz;
            tz += iz;
        }
        face = a;
    }
}

// Move along one axis to the entry coordinate q >= 0 (cells: floor, control variable: fract);
// returns the number of cells moved. q = p + (a non-negative offset) is never negative, so
// truncation is floor. A non-finite or runaway q (only possible for pathological directions)
// ends the ray: the cell is put far past every limit.
inline index_t advance(index_t& G, double& p, double q) {
    if (!(q < 1e15)) {
        G = std::numeric_limits<index_t>::max() / 4;
        p = 0.0;
        return 0;
    }
    const index_t f = index_t(q);
    G += f;
    p = q - double(f);
    return f;
}

// CD1: thresholds t^a_b(n) = n (r_a - r_b) / r_a and offsets d^a_b(n) = n r_b / r_a computed
// for each step (paper 4.1-4.2) from the direction's ratios (no division: R.inv is the
// reciprocal), which are kept while the direction repeats. `at(n)` is called once per step
// before t() / d().
struct DirectSteps {
    double thr[3][3]{}, ratio[3][3]{};
    double dn = 0.0;
    dvec3 key{-1.0};
    void set_direction(const GridRay& R) {
        if (R.r == key) return;
        key = R.r;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                if (R.r[a] > 0.0) {
                    thr[a][b] = (R.r[a] - R.r[b]) * R.inv[a];
                    ratio[a][b] = R.r[b] * R.inv[a];
                }
    }
    void at(index_t n) { dn = double(n); }
    double t(int a, int b) const { return dn * thr[a][b]; }
    double d(int a, int b) const { return dn * ratio[a][b]; }
    double r(int a, int b) const { return ratio[a][b]; }
};

// CD2: the same t and d tabulated by macro-region size n, filled lazily and shared by every ray
// of one direction (the table is rebuilt when the direction changes, so a batch of mixed
// directions is still exact). The entries are bit-identical to CD1's values.
struct TabulatedSteps {
    DirectSteps direct;
    dvec3 key{-1.0};
    index_t filled = 0;
    std::vector<double> tab[3][3][2];  // [a][b][0]: t^a_b(n), [a][b][1]: d^a_b(n)
    const double* row[3][3][2]{};      // tab[a][b][w].data(), valid for n <= filled
    index_t n_ = 0;
    TabulatedSteps() = default;
    // A copy starts with an empty table (the row pointers of the original point into its own).
    TabulatedSteps(const TabulatedSteps& o) : direct(o.direct), key(o.key) {}
    TabulatedSteps& operator=(const TabulatedSteps&) = delete;
    void set_direction(const GridRay& R) {
        if (R.r == key) return;
        key = R.r;
        direct.set_direction(R);
        filled = 0;
    }
    void fill(index_t n) {
        const size_t size = size_t(n) + 1;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) {
                if (a == b) continue;
                for (int w = 0; w < 2; ++w) {
                    std::vector<double>& v = tab[a][b][w];
                    if (v.size() < size) v.resize(std::max(size, 2 * v.size()));
                    for (index_t m = filled + 1; m <= n; ++m) {
                        direct.at(m);
                        v[size_t(m)] = w == 0 ? direct.t(a, b) : direct.d(a, b);
                    }
                    row[a][b][w] = v.data();
                }
            }
        filled = n;
    }
    void at(index_t n) {
        if (n > filled) fill(n);
        n_ = n;
    }
    double t(int a, int b) const { return row[a][b][0][n_]; }
    double d(int a, int b) const { return row[a][b][1][n_]; }
    double r(int a, int b) const { return direct.ratio[a][b]; }
};

// CD1 / CD2: macro-region steps with the entry point p in the cell as the control variable.
// The step is written once per entry-face type with the axes fixed at compile time (the paper's
// macroRegionStep(x, y, z, n) with permuted arguments), so the state stays in registers.
// CdWalk is one walk's state between two steps: traverse_cd runs one walk to its end, and
// Kernel::cast_rays keeps several walks in flight, a step of each in turn (their loads overlap).
struct CdWalk {
    index_t G[3]{};
    double p[3]{};
    index_t off = 0;
    int face = -1;
    bool first = true;

    CdWalk() = default;
    explicit CdWalk(const GridRay& R)
        : G{R.start[0], R.start[1], R.start[2]}, p{R.p[0], R.p[1], R.p[2]}, off(R.off), face(R.face) {}

    // One step from the current cell: -1 on a hit (the visitor holds it), 0 when the walk ends
    // without one, 1 to go on.
    template <class Visitor, class Steps>
    CDRAY_INLINE int step(const GridRay& R, Visitor& visit, Steps& st) {
        index_t n = visit.jump(Cell{G[0], G[1], G[2]}, off);
        if (n == 0) {
            const int res = visit.test(Cell{G[0], G[1], G[2]}, off, face, first);
            if (res <= 0) return res;
            n = 1;
        }
        first = false;
        switch (face) {
            case 0:
                face = from_face(std::integral_constant<int, 0>{}, R, st, n);
                break;
            case 1:
                face = from_face(std::integral_constant<int, 1>{}, R, st, n);
                break;
            case 2:
                face = from_face(std::integral_constant<int, 2>{}, R, st, n);
                break;
            default: {
                // The first cell of a ray that starts inside: no entry face yet, compare exit times.
                double s[3];
                for (int k = 0; k < 3; ++k) s[k] = R.r[k] > 0.0 ? (double(n) - p[k]) * R.inv[k] : kInf;
                const int e = argmin3(s);
                face = e == 0 ? leave(std::integral_constant<int, 0>{}, R, st, n)
                              : (e == 1 ? leave(std::integral_constant<int, 1>{}, R, st, n)
                                        : leave(std::integral_constant<int, 2>{}, R, st, n));
            }
        }
        return G[0] > R.lim[0] || G[1] > R.lim[1] || G[2] > R.lim[2] ? 0 : 1;
    }

private:
    // Leave the macro region through the face of axis e (s = n - p_e along e); the other two
    // axes move by s * r_k / r_e.
    template <class E, class Steps>
    CDRAY_INLINE int leave(E, const GridRay& R, const Steps& st, index_t n) {
        constexpr int e = E::value, j = (e + 1) % 3, k = (e + 2) % 3;
        const double s = double(n) - p[e];
        off += advance(G[j], p[j], p[j] + s * st.r(e, j)) * R.ss[j];
        off += advance(G[k], p[k], p[k] + s * st.r(e, k)) * R.ss[k];
        G[e] += n;
        off += n * R.ss[e];
        p[e] = 0.0;
        return e;
    }
    // From a cell entered through a face of axis a.
    template <class A, class Steps>
    CDRAY_INLINE int from_face(A, const GridRay& R, Steps& st, index_t n) {
        constexpr int a = A::value, b = (a + 1) % 3, c = (a + 2) % 3;
        st.at(n);
        if (p[b] <= st.t(a, b) && p[c] <= st.t(a, c)) {
            // NoChangeMacroRegionStep: leave through the opposite face of the same type.
            G[a] += n;
            off += n * R.ss[a];
            off += advance(G[b], p[b], p[b] + st.d(a, b)) * R.ss[b];
            off += advance(G[c], p[c], p[c] + st.d(a, c)) * R.ss[c];
            return a;
        }
        // ChangeMacroRegionStep to b or c. The paper's test p_b >= t^c_b(n) + p_c r_b / r_c,
        // cross-multiplied so that a zero component cannot produce inf * 0.
        if ((double(n) - p[b]) * R.r[c] <= (double(n) - p[c]) * R.r[b])
            return leave(std::integral_constant<int, b>{}, R, st, n);
        return leave(std::integral_constant<int, c>{}, R, st, n);
    }
};

template <class Visitor, class Steps>
bool traverse_cd(const GridRay& R, Visitor& visit, Steps& st, std::uint32_t& step_count) {
    StepCount steps(step_count);
    st.set_direction(R);
    CdWalk w(R);
    for (;;) {
        ++steps;
        const int res = w.step(R, visit, st);
        if (res <= 0) return res < 0;
    }
}

// CD3's table: n / r_k by macro-region size, per axis, lazily filled per direction.
struct ScaledSteps {
    dvec3 key{-1.0};
    index_t filled = 0;
    double inv[3]{};
    std::vector<double> ninv[3];
    void set_direction(const GridRay& R) {
        if (R.r == key) return;
        key = R.r;
        filled = 0;
        for (int k = 0; k < 3; ++k) inv[k] = R.inv[k];
    }
    double at(int k, index_t n) {
        if (n > filled) {
            const size_t size = size_t(n) + 1;
            for (int j = 0; j < 3; ++j) {
                if (ninv[j].size() < size) ninv[j].resize(std::max(size, 2 * ninv[j].size()));
                for (index_t m = filled + 1; m <= n; ++m) ninv[j][size_t(m)] = double(m) * inv[j];
            }
            filled = n;
        }
        return ninv[k][size_t(n)];
    }
};

// CD3: the control variable is p~_k = p_k / r_k (paper 4.3): the ray parameter elapsed since the
// ray crossed the last k-plane. Exit times are n / r_k - p~_k with n / r_k from the table, so the
// step needs no division.
template <class Visitor>
bool traverse_cd_scaled(const GridRay& R, Visitor& visit, ScaledSteps& st, std::uint32_t& step_count) {
    StepCount steps(step_count);
    st.set_direction(R);
    Cell G = R.start;
    index_t off = R.off;
    dvec3 q{0.0};
    for (int k = 0; k < 3; ++k) q[k] = R.r[k] > 0.0 ? R.p[k] * R.inv[k] : 0.0;
    int face = R.face;
    bool first = true;
    for (;;) {
        ++steps;
        index_t n = visit.jump(G, off);
        if (n == 0) {
            const int res = visit.test(G, off, face, first);
            if (res <= 0) return res < 0;
            n = 1;
        }
        first = false;
        double s[3];
        for (int k = 0; k < 3; ++k) s[k] = R.r[k] > 0.0 ? st.at(k, n) - q[k] : kInf;
        int e;
        if (face >= 0) {
            const int a = face, b = (a + 1) % 3, c = (a + 2) % 3;
            e = (s[a] <= s[b] && s[a] <= s[c]) ? a : (s[b] <= s[c] ? b : c);  // CD1's tie order
        } else {
            e = argmin3(s);
        }
        const double se = s[e];
        for (int k = 0; k < 3; ++k) {
            if (k == e || R.r[k] == 0.0) continue;
            double qk = q[k] + se;
            const double cross = qk * R.r[k];  // planes crossed, in units of the cell (>= 0)
            if (!(cross < 1e15)) {
                G[k] = std::numeric_limits<index_t>::max() / 4;
                continue;
            }
            const index_t m = index_t(cross);  // truncation == floor for cross >= 0
            G[k] += m;
            off += m * R.ss[k];
            qk -= double(m) * R.inv[k];
            q[k] = qk > 0.0 ? qk : 0.0;
        }
        G[e] += n;
        off += n * R.ss[e];
        q[e] = 0.0;
        face = e;
        if (past_limit(G, R)) return false;
    }
}

}  // namespace cdray

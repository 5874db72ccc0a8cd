// The cell visitors: where traversal meets the grid and the surface (one per surface mode), and
// the coherence witness. The protocol (jump / test) is in traverse.hpp, the cell layout of each
// mode in layout.hpp: the grid stores each cell's jump at its sample, and a cell with jump 0 (a
// 1-cell) is tested.
#pragma once

#include <algorithm>
#include <type_traits>

#include <glm/geometric.hpp>

#include "cdray/grid.hpp"
#include "cdray/ray.hpp"
#include "cdray/surface.hpp"

namespace cdray {

struct CellHit {
    double t = kInf;
    std::int32_t label = 0;
    dvec3 normal{0.0};   // index space, not normalised; zero when the ray starts inside
    Cell cell{0, 0, 0};  // voxel (center modes) or lower corner sample (vertex mode)
    bool inside = false;
};

template <class Grid>
struct ZeroOrderVisitor {
    const GridRay& R;
    const Grid& g;
    CellHit hit{};

    index_t jump(const Cell&, index_t off) const { return g.jump(off); }

    int test(const Cell& G, index_t off, int face, bool first) {
        const double t_enter = entry_t(R, G, face, first);  // may update face
        if (t_enter > R.t1) return 0;
        hit.t = t_enter;
        hit.label = g.label(off);
        hit.cell = R.cell(G);
        hit.inside = first && face < 0;
        if (!hit.inside) hit.normal[face] = -double(R.sgn[face]);
        return -1;
    }
};

// Corner values of one cell. Labels: one field per visible label present; gray: one field.
struct CellFields {
    int count = 0;
    std::int32_t label[27];
    Trilinear f[27];
};

template <class Grid, bool Center>
struct TrilinearVisitor {
    const GridRay& R;
    const Grid& g;
    dvec3 o_idx, d_idx;  // the ray in index space (unmirrored), t in the same units as R
    double thr;
    CellHit hit{};

    static constexpr bool is_gray = std::is_same_v<Grid, GrayGrid>;
    static constexpr int W = Center ? 3 : 2;  // samples per axis feeding a cell

    index_t jump(const Cell&, index_t off) const { return g.jump(off); }

    // Labels (0 for background and outside) of the W^3 samples feeding cell v, whose own sample
    // is at element off. Vertex cells read samples v .. v + 1, always inside the grid's border;
    // center voxels read v - 1 .. v + 1 and need bounds checks on the outermost layer.
    void read_labels(const Cell& v, index_t off, std::int32_t lab[W][W][W]) const {
        const GridLayout& L = g.layout;
        const index_t lo = Center ? -1 : 0;
        bool interior = true;
        if constexpr (Center)
            for (int k = 0; k < 3; ++k) interior = interior && v[k] >= 0 && v[k] < L.dims[k];
        if (interior) {
            const index_t base = off + lo * (L.stride[0] + L.stride[1] + L.stride[2]);
            for (int k = 0; k < W; ++k)
                for (int j = 0; j < W; ++j)
                    for (int i = 0; i < W; ++i)
                        lab[i][j][k] = g.label(base + i * L.stride[0] + j * L.stride[1] + k * L.stride[2]);
            return;
        }
        const Dims& D = L.dims;
        for (int k = 0; k < W; ++k)
            for (int j = 0; j < W; ++j)
                for (int i = 0; i < W; ++i) {
                    const index_t x = v[0] + lo + i, y = v[1] + lo + j, z = v[2] + lo + k;
                    const bool in = x >= 0 && y >= 0 && z >= 0 && x < D.nx && y < D.ny && z < D.nz;
                    lab[i][j][k] = in ? g.label(L.offset(x, y, z)) : 0;
                }
    }

    // The fields of cell v (center: voxel v; vertex: the cell with lower corner v).
    void fields(const Cell& v, index_t off, CellFields& out) const {
        const index_t base[3] = {Center ? v[0] - 1 : v[0], Center ? v[1] - 1 : v[1], Center ? v[2] - 1 : v[2]};
        if constexpr (is_gray) {
            double s[W][W][W];
            g.template values<W>(base[0], base[1], base[2], s);
            Trilinear& T = out.f[0];
            for (int c = 0; c < 2; ++c)
                for (int b = 0; b < 2; ++b)
                    for (int a = 0; a < 2; ++a) {
                        if constexpr (Center) {
                            double m = 0;  // the mean, summed in eighths: no overflow near 1e308
                            for (int k = 0; k < 2; ++k)
                                for (int j = 0; j < 2; ++j)
                                    for (int i = 0; i < 2; ++i) m += 0.125 * s[a + i][b + j][c + k];
                            T.v[a + 2 * b + 4 * c] = m;
                        } else {
                            T.v[a + 2 * b + 4 * c] = s[a][b][c];
                        }
                    }
            out.label[0] = 1;
            out.count = 1;
        } else {
            std::int32_t lab[W][W][W];
            read_labels(v, off, lab);
            out.count = 0;
            for (int k = 0; k < W; ++k)
                for (int j = 0; j < W; ++j)
                    for (int i = 0; i < W; ++i) {
                        const std::int32_t l = lab[i][j][k];
                        if (l == 0) continue;
                        bool seen = false;
                        for (int q = 0; q < out.count && !seen; ++q) seen = out.label[q] == l;
                        if (seen) continue;
                        Trilinear& T = out.f[out.count];
                        out.label[out.count++] = l;
                        for (int c = 0; c < 2; ++c)
                            for (int b = 0; b < 2; ++b)
                                for (int a = 0; a < 2; ++a) {
                                    if constexpr (Center) {
                                        int m = 0;
                                        for (int kk = 0; kk < 2; ++kk)
                                            for (int jj = 0; jj < 2; ++jj)
                                                for (int ii = 0; ii < 2; ++ii) m += lab[a + ii][b + jj][c + kk] == l;
                                        T.v[a + 2 * b + 4 * c] = m * 0.125;
                                    } else {
                                        T.v[a + 2 * b + 4 * c] = lab[a][b][c] == l ? 1.0 : 0.0;
                                    }
                                }
                    }
        }
    }

    // Vertex cells of a label grid: the fields straight from the 8 corner codes, read once
    // (an object corner is needed for any surface: with none, count stays 0). The common cell,
    // whose object corners all hold one label, is found by bit masks, without a branch per corner
    // (which corners are objects is a coin flip from one cell to the next).
    void corner_fields(index_t off, CellFields& out) const {
        const auto& st = g.layout.stride;
        using T = typename Grid::code_type;
        T c[8];
        for (int i = 0; i < 8; ++i) c[i] = g.codes[off + (i & 1) * st[0] + ((i >> 1) & 1) * st[1] + (i >> 2) * st[2]];
        unsigned objects = 0;
        T first = 0;  // the code of the lowest object corner
        for (int i = 7; i >= 0; --i) {
            objects |= unsigned(c[i] <= Grid::L) << i;
            first = c[i] <= Grid::L ? c[i] : first;
        }
        out.count = 0;
        if (objects == 0) return;
        unsigned same = 0;
        for (int i = 0; i < 8; ++i) same |= unsigned(c[i] == first) << i;
        if (same == objects) {
            Trilinear& T_ = out.f[0];
            for (int j = 0; j < 8; ++j) T_.v[j] = double((same >> j) & 1u);
            out.label[0] = std::int32_t(first);
            out.count = 1;
            return;
        }
        for (int i = 0; i < 8; ++i) {
            if (c[i] > Grid::L) continue;
            const std::int32_t l = std::int32_t(c[i]);
            bool seen = false;
            for (int q = 0; q < out.count && !seen; ++q) seen = out.label[q] == l;
            if (seen) continue;
            Trilinear& T_ = out.f[out.count];
            out.label[out.count++] = l;
            for (int j = 0; j < 8; ++j) T_.v[j] = c[j] == c[i] ? 1.0 : 0.0;
        }
    }

    int test(const Cell& G, index_t off, int face, bool first) {
        CellFields cf;
        constexpr bool vertex_labels = !Center && !is_gray;
        if constexpr (vertex_labels) {
            corner_fields(off, cf);
            if (cf.count == 0) return 1;  // no visible label at the corners: no surface here
        }
        const double t_enter = entry_t(R, G, face, first);
        if (t_enter > R.t1) return 0;
        const Cell v = R.cell(G);
        if constexpr (!vertex_labels) {
            fields(v, off, cf);
            if (cf.count == 0) return 1;  // no visible label at the corners: no surface here
        }
        const double t_leave = std::min(R.t_exit(G), R.t1);
        const double S = std::max(0.0, t_leave - t_enter);
        // Cell-local coordinates: center cells start half a voxel below the sample.
        const double shift = Center ? 0.5 : 0.0;
        const dvec3 lo{double(v[0]) - shift, double(v[1]) - shift, double(v[2]) - shift};
        const dvec3 u0 = o_idx + t_enter * d_idx - lo;
        double best = kInf;
        int best_q = -1;
        dvec3 best_grad{0.0};
        const bool entered = !(first && face < 0);  // s = 0 lies on a face shared with a cell before
        // Rounding error of evaluating the cubic: a few ulps of the largest value involved.
        // (along() scales the values to about 1, so the bound is relative.)
        const double touch_eps = entered ? 64.0 * 2.220446049250313e-16 * 2.0 : 0.0;
        for (int q = 0; q < cf.count; ++q) {
            if (cf.f[q].max_value() < thr) continue;
            double s;
            if (first_root(cf.f[q].along(u0, d_idx, thr, is_gray), S, s, touch_eps) && s < best) {
                // A crossing from below rises along the ray. A root where the field falls (beyond
                // rounding) is a tangential touch that rounding put on the object side, typically
                // at the cell's exit face: passed over (touches may be reported or not), as its
                // normal would face along the ray. A start inside (s == 0 of the first cell) stays.
                const bool start_inside = !entered && s == 0.0;
                const dvec3 grad = cf.f[q].gradient(u0 + s * d_idx);
                const double rise = glm::dot(grad, d_idx);
                const double scale = glm::length(grad) * glm::length(d_idx);
                if (!start_inside && rise < -1e-9 * scale) continue;
                best = s;
                best_q = q;
                best_grad = grad;
            }
        }
        if (best_q < 0) return 1;
        hit.t = t_enter + best;
        hit.label = cf.label[best_q];
        hit.cell = v;
        hit.inside = first && face < 0 && best == 0.0;
        hit.normal = -best_grad;
        return -1;
    }
};

// Certifies that a ray passes no 1-cell with a margin of r cells (ray coherence, render.cpp).
// Jumps are shortened to n - r, so every point of the ray lies in a cube of radius n - r - 1
// around a visited cell whose distance to the nearest 1-cell is n; every cell within r of such a
// point is then a 0-cell. It fails (stops) at the first cell with n < r + 1 and records that
// cell's entry parameter: every point of the ray before it is certified. Cells outside the
// traversal domain (the clip box grown by r may leave it) get the distance of the nearest
// in-array sample, a lower bound (outside the array every per-axis offset to an object only
// grows), and are never 1-cells themselves.
template <class Grid>
struct WitnessVisitor {
    const GridRay& R;
    const Grid& g;
    index_t r;
    bool failed = false;
    double t_fail = 0.0;                      // entry parameter of the first cell not certified
    static constexpr bool reads_cell = true;  // jump() reads the cell (traverse.hpp)

    index_t jump(const Cell& G, index_t) const {
        const Dims& D = g.layout.dims;
        bool in_domain = true;
        index_t v[3];
        for (int k = 0; k < 3; ++k) {
            const index_t real = R.sgn[k] > 0 ? G[k] : R.N[k] - 1 - G[k];
            in_domain = in_domain && real >= 0 && real < R.N[k];
            v[k] = std::clamp<index_t>(real - R.cell_offset, 0, D[k] - 1);
        }
        index_t n = g.jump(g.layout.offset(v[0], v[1], v[2]));  // distance to the nearest 1-cell (bound)
        if (!in_domain) n = std::max<index_t>(n, 1);
        return n >= r + 1 ? n - r : 0;
    }

    int test(const Cell& G, index_t, int face, bool first) {
        failed = true;
        t_fail = entry_t(R, G, face, first);
        return 0;
    }
};

}  // namespace cdray

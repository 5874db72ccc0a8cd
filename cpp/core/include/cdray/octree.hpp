// The hierarchical baseline (algorithm "octree"): an occupancy pyramid over the grid cells and a
// hierarchical DDA, in the spirit of SMART (Spackman & Willis) and NanoVDB's HDDA.
//
// Level 0 is the mode's "candidate" flag of each grid cell (a possible 1-cell, the same test the
// CD visitors make); it is not stored but read from the distance grid. Level k >= 1 stores one
// byte per block of 2^k x 2^k x 2^k cells: 1 when any cell in the block is a candidate. The
// pyramid costs about 1/7 byte per cell, built on first use.
//
// Traversal: at the current cell, find the coarsest level whose block is empty and leave that
// block in one step (its exit through the slab test); at level 0 a candidate cell is visited
// (surface test) and left by one FVT step. Each step strictly increases the coordinate of the exit
// axis and never decreases another (coordinates are clamped monotone against rounding), so the
// same step bound as FVT applies.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "cdray/traverse.hpp"

namespace cdray {

struct Pyramid {
    struct Level {
        Cell dims{0, 0, 0};
        std::vector<std::uint8_t> occupied;
        bool at(const Cell& b) const { return occupied[size_t(b[0] + dims[0] * (b[1] + dims[1] * b[2]))] != 0; }
    };
    std::vector<Level> levels;  // levels[k - 1] is level k (blocks of 2^k cells)

    // candidate(x, y, z) over real grid cells [0, N).
    template <class Candidate>
    static Pyramid build(const Cell& N, Candidate&& candidate) {
        Pyramid p;
        Cell d = N;
        bool first = true;
        while (first || d[0] > 1 || d[1] > 1 || d[2] > 1) {
            Level L;
            for (int k = 0; k < 3; ++k) L.dims[k] = (d[k] + 1) / 2;
            L.occupied.assign(size_t(L.dims[0] * L.dims[1] * L.dims[2]), 0);
            if (first) {
                for (index_t z = 0; z < N[2]; ++z)
                    for (index_t y = 0; y < N[1]; ++y)
                        for (index_t x = 0; x < N[0]; ++x)
                            if (candidate(x, y, z))
                                L.occupied[size_t(x / 2 + L.dims[0] * (y / 2 + L.dims[1] * (z / 2)))] = 1;
            } else {
                const Level& F = p.levels.back();
                for (index_t z = 0; z < F.dims[2]; ++z)
                    for (index_t y = 0; y < F.dims[1]; ++y)
                        for (index_t x = 0; x < F.dims[0]; ++x)
                            if (F.occupied[size_t(x + F.dims[0] * (y + F.dims[1] * z))])
                                L.occupied[size_t(x / 2 + L.dims[0] * (y / 2 + L.dims[1] * (z / 2)))] = 1;
            }
            p.levels.push_back(std::move(L));
            d = p.levels.back().dims;
            first = false;
        }
        return p;
    }
    std::size_t nbytes() const {
        std::size_t n = 0;
        for (const Level& L : levels) n += L.occupied.size();
        return n;
    }
};

// Hierarchical DDA over mirrored grid cells (visitor protocol of traverse.hpp).
template <class Visitor>
bool traverse_octree(const GridRay& R, Visitor& visit, const Pyramid& P, std::uint32_t& step_count) {
    StepCount steps(step_count);
    Cell G = R.start;
    int face = R.face;
    bool first = true;
    const int K = int(P.levels.size());
    const Cell& N = R.N;
    for (;;) {
        if (past_limit(G, R)) return false;
        ++steps;
        Cell real;
        for (int k = 0; k < 3; ++k) real[k] = R.sgn[k] > 0 ? G[k] : N[k] - 1 - G[k];
        // Coarsest empty level around the cell (0: the cell itself may hold surface).
        int level = 0;
        for (int l = K; l >= 1; --l) {
            const Cell b{real[0] >> l, real[1] >> l, real[2] >> l};
            if (!P.levels[size_t(l - 1)].at(b)) {
                level = l;
                break;
            }
            // An occupied block: its children may still be empty, go finer.
        }
        if (level == 0) {
            const index_t off = R.offset(G);
            if (visit.jump(G, off) == 0) {
                const int res = visit.test(G, off, face, first);
                if (res <= 0) return res < 0;
            }
        }
        first = false;
        // Leave the block of 2^level cells containing G (mirrored: blocks are aligned in real
        // coordinates, so the mirrored block end is derived from the real block).
        double t[3];
        index_t next[3];
        for (int k = 0; k < 3; ++k) {
            if (R.r[k] == 0.0) {
                t[k] = kInf;
                next[k] = G[k];
                continue;
            }
            const index_t size = index_t(1) << level;
            index_t end;  // first mirrored cell past the block along k
            if (R.sgn[k] > 0) {
                end = (real[k] / size + 1) * size;
            } else {
                const index_t lo_real = (real[k] / size) * size;  // lowest real cell of the block
                end = N[k] - lo_real;                             // mirrored index of lo_real - 1
            }
            next[k] = end;
            t[k] = (double(end) - R.o[k]) * R.inv[k];
        }
        const int a = argmin3(t);
        const double t_next = t[a];
        for (int k = 0; k < 3; ++k) {
            if (k == a) continue;
            if (R.r[k] == 0.0) continue;
            const double P_k = std::floor(R.o[k] + t_next * R.r[k]);
            const index_t c = P_k < double(next[k] - 1) ? index_t(P_k) : next[k] - 1;  // stay inside the block
            G[k] = std::max(G[k], c);
        }
        G[a] = next[a];
        face = a;
    }
}

}  // namespace cdray

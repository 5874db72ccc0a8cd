// Exact chessboard (L-infinity) distance transform, linear time, in place.
//
// The array holds "codes" of an unsigned type T, x fastest. A code <= L is a source voxel
// (distance 0: an object voxel whose code is its label); a code L + d is a voxel at distance d.
// Background voxels start at `cap` (= L + largest storable distance) and end at
// L + min(d, cap - L), so distances are clamped at the largest value the encoding holds: a
// shorter jump, never a wrong one.
//
// Method: the two-pass sequential transform with the 3x3x3 neighbourhood and unit weights
// (Rosenfeld & Pfaltz; Borgefors 1986). It is exact for the chessboard metric: a shortest
// chessboard path from a source q to p can move every coordinate monotonically towards p, and
// its steps can be reordered so that all raster-forward steps come first and all raster-backward
// steps last, within the bounding box of p and q; the forward pass propagates the first part, the
// backward pass the rest. Each pass handles a row at once: the 12 neighbours in the previous row
// and slice are reduced with vectorisable min filters (a vertical min of up to 4 rows, then a
// horizontal min of 3), and only the dependency on x-1 is a serial scan.
// Extra memory: two rows of T.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "cdray/common.hpp"
#include "cdray/row_scan.hpp"

namespace cdray {

namespace detail {

// One pass (forward when dir = +1, backward when dir = -1) over an x-fastest array; when `copy` is
// not null, every finished row is also written there (converted to O), in the same layout.
// Each row is worked on in the distance domain (dist = max(code, L) - L, sources 0), where the
// serial dependency along x is a two-operation chain (add one, take the minimum), then written
// back: sources keep their label codes, the rest become L + dist. dist never exceeds cap - L, so
// dist + 1 fits in T.
template <typename T, typename O = T>
void chamfer_pass(T* a, const Dims& dims, T L, T cap, int dir, std::vector<T>& v_buf, std::vector<T>& d_buf,
                  O* copy = nullptr) {
    const index_t nx = dims.nx, ny = dims.ny, nz = dims.nz;
    const index_t slice = nx * ny;
    const T dcap = T(cap - L);
    T* __restrict v = v_buf.data();
    T* __restrict d = d_buf.data();
    for (index_t zi = 0; zi < nz; ++zi) {
        const index_t z = dir > 0 ? zi : nz - 1 - zi;
        const index_t zp = z - dir;  // the previous slice in pass order
        const bool have_prev_slice = zp >= 0 && zp < nz;
        for (index_t yi = 0; yi < ny; ++yi) {
            const index_t y = dir > 0 ? yi : ny - 1 - yi;
            const index_t yp = y - dir;  // the previous row in pass order
            const bool have_prev_row = yp >= 0 && yp < ny;
            T* __restrict row = a + z * slice + y * nx;
            for (index_t x = 0; x < nx; ++x) d[x] = T(std::max(row[x], L) - L);
            // Vertical min of the (up to 4) neighbour rows already final in this pass.
            int rows = 0;
            auto take = [&](const T* __restrict src) {
                if (rows++ == 0)
                    for (index_t x = 0; x < nx; ++x) v[x] = src[x];
                else
                    for (index_t x = 0; x < nx; ++x) v[x] = std::min(v[x], src[x]);
            };
            if (have_prev_row) take(a + z * slice + yp * nx);
            if (have_prev_slice) {
                const T* ps = a + zp * slice;
                take(ps + y * nx);
                if (y > 0) take(ps + (y - 1) * nx);
                if (y + 1 < ny) take(ps + (y + 1) * nx);
            }
            if (rows > 0) {
                // To the distance domain, horizontal min of 3, one step further away, merge
                // (plain elementwise loops: the compiler vectorises them).
                for (index_t x = 0; x < nx; ++x) v[x] = T(std::max(v[x], L) - L);
                if (nx == 1) {
                    d[0] = std::min(d[0], T(v[0] + 1));
                } else {
                    d[0] = std::min(d[0], T(std::min(v[0], v[1]) + 1));
                    for (index_t x = 1; x + 1 < nx; ++x)
                        d[x] = std::min(d[x], T(std::min(std::min(v[x - 1], v[x]), v[x + 1]) + 1));
                    d[nx - 1] = std::min(d[nx - 1], T(std::min(v[nx - 2], v[nx - 1]) + 1));
                }
            }
            // The serial dependency along the row (row_scan.hpp).
            row_scan(d, nx, dir > 0);
            for (index_t x = 0; x < nx; ++x) {
                const T dd = std::min(d[x], dcap);
                row[x] = dd == 0 ? row[x] : T(L + dd);
            }
            if (copy) {
                O* __restrict c = copy + (z * slice + y * nx);
                for (index_t x = 0; x < nx; ++x) c[x] = O(row[x]);
            }
        }
    }
}

}  // namespace detail

// In-place chessboard distance transform of an x-fastest code array (see the header comment).
// When `copy` is not null, the final codes are also written there as O (the last pass does it, so
// a wider output costs no pass of its own).
template <typename T, typename O = T>
void chessboard_transform(T* a, const Dims& dims, T L, T cap, O* copy = nullptr) {
    if (dims.count() == 0) return;
    // The row pass adds one to distances up to cap - L: that must not wrap around in T.
    if (!(T(cap - L) < std::numeric_limits<T>::max()))
        throw InvalidArgument("chessboard_transform: cap - L must be below the largest value of the type");
    std::vector<T> v(static_cast<size_t>(dims.nx)), h(static_cast<size_t>(dims.nx));
    detail::chamfer_pass(a, dims, L, cap, +1, v, h);
    detail::chamfer_pass(a, dims, L, cap, -1, v, h, copy);
}

// Distance of every false voxel of an x-fastest mask to the nearest true voxel (0 on true
// voxels), clamped at max_distance when it is >= 0, written into `out` (no other array of the
// volume's size unless the distances need a wider type than T to be worked on: see distance.cpp).
// The metric is symmetric in the axes, so any memory order works when dims is given in it.
// Where the mask has no true voxel at all, every value is max_distance, or -1 when max_distance < 0.
// Throws when a value that can occur (max_distance, the largest dimension - 1, that -1) does not
// fit in T (uint8, uint16 or int32).
template <typename T>
void chessboard_distance(const std::uint8_t* mask, const Dims& dims, std::int64_t max_distance, T* out);

extern template void chessboard_distance(const std::uint8_t*, const Dims&, std::int64_t, std::uint8_t*);
extern template void chessboard_distance(const std::uint8_t*, const Dims&, std::int64_t, std::uint16_t*);
extern template void chessboard_distance(const std::uint8_t*, const Dims&, std::int64_t, std::int32_t*);

}  // namespace cdray

// The prepared voxel grids: one encoded array per scene.
//
// GridLayout: where sample (x, y, z) lives in the prepared array. The array keeps the source's
// own axis order in memory (no transpose at preparation; the traversal only uses strides) and a
// border of one background sample on every side, so every cell of every mode's traversal domain
// (layout.hpp: cells -1 .. n on each axis) reads its code without a bounds check.
// LabelGrid<T>: code <= L is an object sample holding its label; a background sample's code is
// L + 1 + n with n the jump of its cell (layout.hpp: the distance to the nearest 1-cell, clamped
// at cap - L - 1; 0 for a background sample whose own cell is a 1-cell).
// GrayGrid: the source samples (not copied) and one uint8 per grid element: 0 for an object
// sample (value >= threshold), else 1 + n, clamped at 254 (the transform needs cap + 1 to fit in
// the type).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

#include "cdray/common.hpp"

namespace cdray {

// Inclusive index bounds of the object samples; empty when there are none.
struct IndexBox {
    std::array<index_t, 3> lo{0, 0, 0}, hi{-1, -1, -1};
    bool empty() const { return hi[0] < lo[0]; }
};

struct GridLayout {
    Dims dims;                          // samples per axis (x, y, z)
    std::array<index_t, 3> stride{};    // elements between neighbouring samples along x, y, z
    std::array<int, 3> order{0, 1, 2};  // the axes from fastest to slowest in memory
    std::array<index_t, 3> extent{};    // elements per axis in memory order, border included
    index_t origin = 0;                 // element of sample (0, 0, 0)
    index_t size = 0;                   // elements, border included

    // The layout of a source with these element strides: its fastest axis stays the fastest
    // (ties and axes of length 1 keep x, y, z order).
    static GridLayout make(const Dims& d, const std::array<index_t, 3>& source_stride) {
        GridLayout g;
        g.dims = d;
        std::stable_sort(g.order.begin(), g.order.end(), [&](int a, int b) {
            return std::abs(source_stride[size_t(a)]) < std::abs(source_stride[size_t(b)]);
        });
        index_t step = 1;
        for (int i = 0; i < 3; ++i) {
            const int axis = g.order[size_t(i)];
            g.extent[size_t(i)] = d[axis] + 2;
            g.stride[size_t(axis)] = step;
            step *= d[axis] + 2;
        }
        g.size = step;
        g.origin = g.stride[0] + g.stride[1] + g.stride[2];
        return g;
    }
    // Element of sample (x, y, z); valid for -1 <= x <= nx (the border) and likewise y, z.
    index_t offset(index_t x, index_t y, index_t z) const {
        return origin + x * stride[0] + y * stride[1] + z * stride[2];
    }
    index_t offset_clamped(index_t x, index_t y, index_t z) const {
        return offset(std::clamp<index_t>(x, -1, dims.nx), std::clamp<index_t>(y, -1, dims.ny),
                      std::clamp<index_t>(z, -1, dims.nz));
    }
};

// Memory for a grid's array, not zero-filled (the encode writes every element once).
void* allocate_grid_memory(std::size_t bytes);
void free_grid_memory(void* p);

template <typename T>
struct Buffer {
    struct Free {
        void operator()(T* p) const { free_grid_memory(p); }
    };
    std::unique_ptr<T[], Free> data;
    index_t size = 0;
    void allocate(index_t n) {
        data.reset(static_cast<T*>(allocate_grid_memory(size_t(n) * sizeof(T))));
        size = n;
    }
    T& operator[](index_t i) { return data[size_t(i)]; }
    const T& operator[](index_t i) const { return data[size_t(i)]; }
    T* begin() { return data.get(); }
    const T* begin() const { return data.get(); }
};

template <typename T>
struct LabelGrid {
    using code_type = T;
    static constexpr T L = T(std::numeric_limits<T>::max() >> 1);  // largest storable label
    static constexpr T cap = std::numeric_limits<T>::max();        // L + largest distance
    GridLayout layout;
    Buffer<T> codes;
    IndexBox objects;

    // The jump of the cell whose sample is at element off (0: a 1-cell, test it).
    // (Written as a select so that `jump(off) == 0` compiles to one compare, code <= L + 1.)
    index_t jump(index_t off) const {
        const T c = codes[off];
        return c > T(L + 1) ? index_t(c) - index_t(L + 1) : 0;
    }
    bool is_object(index_t off) const { return codes[off] <= L; }
    void prefetch(index_t off) const { CDRAY_PREFETCH(codes.begin() + off); }
    std::int32_t label(index_t off) const {
        const T c = codes[off];
        return c <= L ? std::int32_t(c) : 0;
    }
    std::size_t nbytes() const { return size_t(codes.size) * sizeof(T); }
};

enum class DType { U8, I8, U16, I16, U32, I32, U64, I64, F32, F64 };

// Strided read-only view of the caller's samples (strides in elements).
struct SampleView {
    const void* data = nullptr;
    DType dtype = DType::U8;
    std::array<index_t, 3> stride{0, 0, 0};

    // The W^3 samples at (x + i, y + j, z + k), 0 <= i, j, k < W, into out[i][j][k]: one dtype
    // dispatch for the block (the caller checks that it lies inside the array).
    template <int W>
    void block(index_t x, index_t y, index_t z, double out[W][W][W]) const {
        switch (dtype) {
            case DType::U8:
                return block_as<std::uint8_t, W>(x, y, z, out);
            case DType::I8:
                return block_as<std::int8_t, W>(x, y, z, out);
            case DType::U16:
                return block_as<std::uint16_t, W>(x, y, z, out);
            case DType::I16:
                return block_as<std::int16_t, W>(x, y, z, out);
            case DType::U32:
                return block_as<std::uint32_t, W>(x, y, z, out);
            case DType::I32:
                return block_as<std::int32_t, W>(x, y, z, out);
            case DType::U64:
                return block_as<std::uint64_t, W>(x, y, z, out);
            case DType::I64:
                return block_as<std::int64_t, W>(x, y, z, out);
            case DType::F32:
                return block_as<float, W>(x, y, z, out);
            case DType::F64:
                return block_as<double, W>(x, y, z, out);
        }
    }
    template <typename S, int W>
    void block_as(index_t x, index_t y, index_t z, double out[W][W][W]) const {
        const S* p = static_cast<const S*>(data) + (x * stride[0] + y * stride[1] + z * stride[2]);
        for (int k = 0; k < W; ++k)
            for (int j = 0; j < W; ++j)
                for (int i = 0; i < W; ++i) out[i][j][k] = double(p[i * stride[0] + j * stride[1] + k * stride[2]]);
    }
    double at(index_t x, index_t y, index_t z) const {
        double v[1][1][1] = {{{0.0}}};  // (stays 0 for a dtype outside the enum, as before)
        block<1>(x, y, z, v);
        return v[0][0][0];
    }
};

struct GrayGrid {
    using code_type = std::uint8_t;
    static constexpr std::uint8_t cap = 254;  // largest stored distance (distance.hpp: cap - L < 255)
    GridLayout layout;
    SampleView samples;
    double threshold = 0.0;
    double background = 0.0;  // the value of every sample outside the array
    Buffer<std::uint8_t> dist;
    IndexBox objects;

    index_t jump(index_t off) const {
        const std::uint8_t c = dist[off];
        return c > 1 ? index_t(c) - 1 : 0;
    }
    bool is_object(index_t off) const { return dist[off] == 0; }
    void prefetch(index_t off) const { CDRAY_PREFETCH(dist.begin() + off); }
    std::int32_t label(index_t off) const { return dist[off] == 0 ? 1 : 0; }
    std::size_t nbytes() const { return size_t(dist.size); }
    // Sample value with the outside-is-background rule.
    double value(index_t x, index_t y, index_t z) const {
        const Dims& d = layout.dims;
        if (x < 0 || y < 0 || z < 0 || x >= d.nx || y >= d.ny || z >= d.nz) return background;
        const double v = samples.at(x, y, z);
        return std::isnan(v) ? background : v;
    }
    // The W^3 sample values from (x, y, z) on, out[i][j][k] = value(x + i, y + j, z + k).
    template <int W>
    void values(index_t x, index_t y, index_t z, double out[W][W][W]) const {
        const Dims& d = layout.dims;
        if (x >= 0 && y >= 0 && z >= 0 && x + W <= d.nx && y + W <= d.ny && z + W <= d.nz) {
            samples.block<W>(x, y, z, out);
            for (int k = 0; k < W; ++k)
                for (int j = 0; j < W; ++j)
                    for (int i = 0; i < W; ++i)
                        if (std::isnan(out[i][j][k])) out[i][j][k] = background;
            return;
        }
        for (int k = 0; k < W; ++k)
            for (int j = 0; j < W; ++j)
                for (int i = 0; i < W; ++i) out[i][j][k] = value(x + i, y + j, z + k);
    }
};

}  // namespace cdray

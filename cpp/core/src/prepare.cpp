#include "cdray/prepare.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <utility>

#include "cdray/distance.hpp"
#include "cdray/layout.hpp"

namespace cdray {

bool is_integer(DType t) { return t != DType::F32 && t != DType::F64; }

namespace {

// Call fn(value) for every element, walking memory in its own order (smallest stride innermost).
template <typename S, typename Fn>
void for_each_value(const SourceArray& src, Fn&& fn) {
    const S* p = static_cast<const S*>(src.data);
    std::array<int, 3> ax{0, 1, 2};
    std::sort(ax.begin(), ax.end(), [&](int a, int b) { return std::abs(src.stride[a]) < std::abs(src.stride[b]); });
    const index_t n0 = src.dims[ax[0]], n1 = src.dims[ax[1]], n2 = src.dims[ax[2]];
    const index_t s0 = src.stride[ax[0]], s1 = src.stride[ax[1]], s2 = src.stride[ax[2]];
    for (index_t c = 0; c < n2; ++c)
        for (index_t b = 0; b < n1; ++b) {
            const S* row = p + c * s2 + b * s1;
            for (index_t a = 0; a < n0; ++a) fn(row[a * s0]);
        }
}

template <typename Fn>
void dispatch_dtype(DType t, Fn&& fn) {
    switch (t) {
        case DType::U8:
            fn(std::uint8_t{});
            break;
        case DType::I8:
            fn(std::int8_t{});
            break;
        case DType::U16:
            fn(std::uint16_t{});
            break;
        case DType::I16:
            fn(std::int16_t{});
            break;
        case DType::U32:
            fn(std::uint32_t{});
            break;
        case DType::I32:
            fn(std::int32_t{});
            break;
        case DType::U64:
            fn(std::uint64_t{});
            break;
        case DType::I64:
            fn(std::int64_t{});
            break;
        case DType::F32:
            fn(float{});
            break;
        case DType::F64:
            fn(double{});
            break;
    }
}

void grow(IndexBox& box, index_t x, index_t y, index_t z) {
    if (box.empty()) {
        box.lo = {x, y, z};
        box.hi = {x, y, z};
        return;
    }
    box.lo = {std::min(box.lo[0], x), std::min(box.lo[1], y), std::min(box.lo[2], z)};
    box.hi = {std::max(box.hi[0], x), std::max(box.hi[1], y), std::max(box.hi[2], z)};
}

// Write code(value) for every sample into the grid of layout g (the source's axis order, so rows
// of the fastest axis are copied in order: no transpose), `background` into its border, and find
// the bounds of the samples whose code is not `background`.
template <typename S, typename T, typename Code>
void encode(const SourceArray& src, const GridLayout& g, T* out, T background, Code&& code, IndexBox& box) {
    const S* p = static_cast<const S*>(src.data);
    const int a0 = g.order[0], a1 = g.order[1], a2 = g.order[2];
    const index_t n0 = src.dims[a0], n1 = src.dims[a1], n2 = src.dims[a2];
    const index_t s0 = src.stride[size_t(a0)], s1 = src.stride[size_t(a1)], s2 = src.stride[size_t(a2)];
    const index_t e0 = g.extent[0], e1 = g.extent[1];  // padded row and plane lengths
    const index_t plane = e0 * e1;
    // The two border planes of the slowest axis.
    std::fill(out, out + plane, background);
    std::fill(out + (n2 + 1) * plane, out + (n2 + 2) * plane, background);
    for (index_t c = 0; c < n2; ++c) {
        T* pl = out + (c + 1) * plane;
        std::fill(pl, pl + e0, background);                             // border row at the start
        std::fill(pl + (n1 + 1) * e0, pl + (n1 + 2) * e0, background);  // and at the end
        for (index_t b = 0; b < n1; ++b) {
            const S* row = p + c * s2 + b * s1;
            T* __restrict o = pl + (b + 1) * e0;
            o[0] = background;
            o[n0 + 1] = background;
            ++o;
            if (s0 == 1) {
                for (index_t a = 0; a < n0; ++a) o[a] = code(row[a]);
            } else {
                for (index_t a = 0; a < n0; ++a) o[a] = code(row[a * s0]);
            }
            unsigned any = 0;  // vectorisable "is anything in this row an object?"
            for (index_t a = 0; a < n0; ++a) any |= unsigned(o[a] != background);
            if (!any) continue;
            index_t first = 0, last = n0 - 1;
            while (o[first] == background) ++first;
            while (o[last] == background) --last;
            for (index_t a : {first, last}) {
                index_t idx[3];
                idx[a0] = a;
                idx[a1] = b;
                idx[a2] = c;
                grow(box, idx[0], idx[1], idx[2]);
            }
        }
    }
}

// trilinear_vertex's 1-cells that are not object samples: the background samples v whose cell
// (v + {0, 1}^3) has an object corner, set to `mark` (= L + 1: background, a source of the
// transform). That is the object set dilated by {0, -1}^3, done in place as three separable
// passes over the whole array in memory order: along the axis of element stride s, v joins the
// set when v + s is in it. Walking upwards, v + s still holds its state of before the pass, so no
// buffer is needed; the kernel is the same along every axis, so the axis order does not matter.
// Border elements only ever see border (background) elements past the end of their row or plane.
template <typename T>
void mark_vertex_cells(T* codes, const GridLayout& g, T L) {
    const T mark = T(L + 1);
    const index_t strides[3] = {1, g.extent[0], g.extent[0] * g.extent[1]};
    for (index_t s : strides) {
        const index_t n = g.size - s;
        for (index_t i = 0; i < n; ++i) {
            const bool in_next = codes[i + s] <= mark;
            codes[i] = (in_next & (codes[i] > mark)) ? mark : codes[i];
        }
    }
}

// The jumps of a prepared grid (layout.hpp): mark the mode's extra sources, then the chessboard
// transform over the whole padded array in memory order (the metric is symmetric in the axes,
// so the fastest axis plays the transform's x) with sources up to L + 1 - jump_offset: background
// then ends at L + 1 + jump.
template <typename T>
void prepare_jumps(T* codes, const GridLayout& g, Mode mode, T L, T cap) {
    const ModeLayout& m = layout(mode);
    if (m.mark_corners) mark_vertex_cells<T>(codes, g, L);
    chessboard_transform<T>(codes, Dims{g.extent[0], g.extent[1], g.extent[2]}, T(L + 1 - m.jump_offset), cap);
}

void check_source(const SourceArray& src) {
    double voxels = 1.0;
    for (int k = 0; k < 3; ++k) {
        if (src.dims[k] <= 0) throw InvalidArgument("volume has an empty axis");
        voxels *= double(src.dims[k]);
    }
    if (voxels > kMaxVoxels) throw InvalidArgument("volume has more than 2**40 voxels");
}

}  // namespace

LabelStats label_stats(const SourceArray& src) {
    if (!is_integer(src.dtype)) throw InvalidArgument("label statistics need an integer array");
    check_source(src);
    LabelStats st;
    dispatch_dtype(src.dtype, [&](auto tag) {
        using S = decltype(tag);
        if constexpr (std::is_integral_v<S>) {
            if constexpr (sizeof(S) == 1) {
                // Four histograms, one per element mod 4: repeated values (a volume is mostly
                // background) would otherwise chain every increment on the one before.
                std::vector<std::uint32_t> hh(4 * 256, 0);
                std::array<std::int64_t, 256> h{};
                std::uint64_t seen = 0;
                for_each_value<S>(src, [&](S v) {
                    ++hh[(seen & 3) * 256 + std::uint8_t(v)];
                    if ((++seen & 0x3FFFFFFFull) == 0)  // flush before a uint32 count could wrap
                        for (int i = 0; i < 1024; ++i) h[size_t(i & 255)] += std::exchange(hh[size_t(i)], 0u);
                });
                for (int i = 0; i < 1024; ++i) h[size_t(i & 255)] += hh[size_t(i)];
                for (int i = 0; i < 256; ++i) {
                    const std::int64_t value = std::is_signed_v<S> ? std::int64_t(std::int8_t(std::uint8_t(i))) : i;
                    if (h[i]) st.counts.emplace_back(value, h[i]);
                }
            } else {
                S lo = std::numeric_limits<S>::max(), hi = std::numeric_limits<S>::lowest();
                for_each_value<S>(src, [&](S v) {
                    lo = std::min(lo, v);
                    hi = std::max(hi, v);
                });
                if constexpr (std::is_same_v<S, std::uint64_t>) {
                    if (hi > std::uint64_t(std::numeric_limits<std::int64_t>::max()))
                        throw InvalidArgument("label " + std::to_string(hi) +
                                              " is beyond the encodable range 0 .. 2**31-1");
                }
                const std::int64_t lo64 = std::int64_t(lo), hi64 = std::int64_t(hi);
                if (hi64 - lo64 < (std::int64_t(1) << 20)) {
                    std::vector<std::int64_t> h(size_t(hi64 - lo64 + 1), 0);
                    for_each_value<S>(src, [&](S v) { ++h[size_t(std::int64_t(v) - lo64)]; });
                    for (size_t i = 0; i < h.size(); ++i)
                        if (h[i]) st.counts.emplace_back(lo64 + std::int64_t(i), h[i]);
                } else {
                    std::unordered_map<std::int64_t, std::int64_t> h;
                    for_each_value<S>(src, [&](S v) { ++h[std::int64_t(v)]; });
                    st.counts.assign(h.begin(), h.end());
                    std::sort(st.counts.begin(), st.counts.end());
                }
            }
        }
    });
    st.min = st.counts.front().first;
    st.max = st.counts.back().first;
    return st;
}

template <typename T>
LabelGrid<T> prepare_labels(const SourceArray& src, const std::vector<std::int64_t>& visible, Mode mode) {
    check_source(src);
    LabelGrid<T> g;
    g.layout = GridLayout::make(src.dims, src.stride);
    const std::int64_t max_visible = visible.empty() ? 0 : visible.back();
    if (max_visible > std::int64_t(LabelGrid<T>::L))
        throw InvalidArgument("label " + std::to_string(max_visible) + " does not fit the storage type");
    // Visible labels map to themselves, everything else to "far background". A bitmap up to
    // 2^20 labels, a binary search in the sorted list beyond (memory must not grow with the
    // largest label value).
    for (std::int64_t l : visible)
        if (l < 1) throw InvalidArgument("visible labels must be >= 1, got " + std::to_string(l));
    const bool use_bitmap = max_visible < (std::int64_t(1) << 20);
    std::vector<std::uint8_t> table(use_bitmap ? size_t(max_visible) + 1 : 0, 0);
    if (use_bitmap)
        for (std::int64_t l : visible) table[size_t(l)] = 1;
    auto is_visible = [&](std::uint64_t u) {
        if (u > std::uint64_t(max_visible)) return false;
        if (use_bitmap) return table[size_t(u)] != 0;
        return std::binary_search(visible.begin(), visible.end(), std::int64_t(u));
    };
    const T far = LabelGrid<T>::cap;
    dispatch_dtype(src.dtype, [&](auto tag) {
        using S = decltype(tag);
        if constexpr (std::is_integral_v<S> && sizeof(S) <= 2) {
            // Narrow sources: one table lookup per voxel (indexed by the value's bit pattern).
            using U = std::make_unsigned_t<S>;
            std::vector<T> lut(size_t(1) << (8 * sizeof(S)), far);
            for (std::int64_t l : visible) {
                if (l <= std::int64_t(std::numeric_limits<S>::max())) lut[size_t(U(S(l)))] = T(l);
            }
            const T* table_p = lut.data();
            g.codes.allocate(g.layout.size);
            encode<S, T>(src, g.layout, g.codes.begin(), far, [table_p](S v) { return table_p[U(v)]; }, g.objects);
        } else if constexpr (std::is_integral_v<S>) {
            auto code = [&](S v) -> T {
                if constexpr (std::is_signed_v<S>) {
                    if (v < 0) return far;
                }
                const auto u = static_cast<std::uint64_t>(v);
                return is_visible(u) ? T(u) : far;
            };
            g.codes.allocate(g.layout.size);
            encode<S, T>(src, g.layout, g.codes.begin(), far, code, g.objects);
        } else {
            throw InvalidArgument("labels need an integer array");
        }
    });
    if (!g.objects.empty()) prepare_jumps<T>(g.codes.begin(), g.layout, mode, LabelGrid<T>::L, LabelGrid<T>::cap);
    return g;
}

template LabelGrid<std::uint8_t> prepare_labels(const SourceArray&, const std::vector<std::int64_t>&, Mode);
template LabelGrid<std::uint16_t> prepare_labels(const SourceArray&, const std::vector<std::int64_t>&, Mode);
template LabelGrid<std::uint32_t> prepare_labels(const SourceArray&, const std::vector<std::int64_t>&, Mode);

GrayGrid prepare_gray(const SourceArray& src, double threshold, Mode mode) {
    if (!std::isfinite(threshold)) throw InvalidArgument("threshold must be finite");
    check_source(src);
    GrayGrid g;
    g.layout = GridLayout::make(src.dims, src.stride);
    g.samples = src.view();
    g.threshold = threshold;
    double vmin = std::numeric_limits<double>::infinity();
    bool infinite = false;
    dispatch_dtype(src.dtype, [&](auto tag) {
        using S = decltype(tag);
        for_each_value<S>(src, [&](S v) {
            const double dv = double(v);
            if (dv < vmin) vmin = dv;  // NaN never compares less
            infinite |= std::isinf(dv);
        });
        if (infinite) return;
        auto code = [&](S v) -> std::uint8_t { return double(v) >= threshold ? 0 : GrayGrid::cap; };
        g.dist.allocate(g.layout.size);
        encode<S, std::uint8_t>(src, g.layout, g.dist.begin(), GrayGrid::cap, code, g.objects);
    });
    if (infinite) throw InvalidArgument("gray-level samples must be finite (NaN counts as background); found +-inf");
    // The value outside the array (docs/api.md), below the threshold: never an object.
    g.background = vmin < threshold ? vmin : threshold - std::max(std::abs(threshold), 1.0);
    if (!std::isfinite(g.background))
        throw InvalidArgument("threshold " + format_double(threshold) +
                              " is at or below every sample and below -DBL_MAX / 2: the background value "
                              "t - max(|t|, 1) would overflow (use a threshold >= -8.98e307)");
    if (!g.objects.empty()) prepare_jumps<std::uint8_t>(g.dist.begin(), g.layout, mode, 0, GrayGrid::cap);
    return g;
}

}  // namespace cdray

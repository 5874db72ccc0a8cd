#include "cdray/distance.hpp"

#include <algorithm>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace cdray {

namespace {

// The transform runs on unsigned codes (sources 0, background cap) and needs cap + 1 to fit.
template <typename W>
constexpr std::int64_t largest_cap() {
    return std::int64_t(std::numeric_limits<W>::max()) - 1;
}

// Work in W (unsigned, <= the output's width); W = the output's own unsigned twin works in place,
// a narrower W in a work array that the transform's last pass widens into out.
template <typename W, typename T>
void run_in(const std::uint8_t* mask, const Dims& dims, std::int64_t cap_d, T* out) {
    const index_t n = dims.count();
    const W cap = W(cap_d);
    if constexpr (sizeof(W) == sizeof(T)) {
        W* codes = reinterpret_cast<W*>(out);  // same-size unsigned twin: a permitted alias
        for (index_t i = 0; i < n; ++i) codes[i] = mask[i] ? W(0) : cap;
        chessboard_transform<W>(codes, dims, W(0), cap);
    } else {
        const std::unique_ptr<W[]> codes(new W[static_cast<size_t>(n)]);  // no zeroing: filled next
        for (index_t i = 0; i < n; ++i) codes[i] = mask[i] ? W(0) : cap;
        chessboard_transform<W, T>(codes.get(), dims, W(0), cap, out);
    }
}

}  // namespace

template <typename T>
void chessboard_distance(const std::uint8_t* mask, const Dims& dims, std::int64_t max_distance, T* out) {
    const index_t n = dims.count();
    if (n == 0) return;
    // Distances never exceed the largest dimension - 1, so without a clamp a cap there is exact;
    // the cap doubles as the "no source at all" marker.
    const std::int64_t largest = std::max({dims.nx, dims.ny, dims.nz}) - 1;
    const bool clamp = max_distance >= 0;
    const std::int64_t cap_d = clamp ? std::min<std::int64_t>(max_distance, largest) : largest;
    if (cap_d > std::int64_t(std::numeric_limits<T>::max()))
        throw InvalidArgument("distances up to " + std::to_string(cap_d) + " do not fit in the output type (largest " +
                              std::to_string(std::int64_t(std::numeric_limits<T>::max())) +
                              "): pass a smaller max_distance or a wider dtype");
    bool any_source = false;
    for (index_t i = 0; i < n && !any_source; ++i) any_source = mask[i] != 0;
    if (!any_source) {
        const std::int64_t none = clamp ? max_distance : -1;
        if (none < std::int64_t(std::numeric_limits<T>::min()) || none > std::int64_t(std::numeric_limits<T>::max()))
            throw InvalidArgument("the mask has no True voxel, so every distance is " +
                                  (clamp ? std::to_string(max_distance) : std::string("undefined (-1)")) +
                                  ", which the output type cannot hold: pass max_distance or use int32");
        std::fill(out, out + n, T(none));
        return;
    }
    // The narrowest working type whose cap + 1 fits (fewer bytes per pass over the volume).
    if (cap_d <= largest_cap<std::uint8_t>())
        run_in<std::uint8_t>(mask, dims, cap_d, out);
    else if (cap_d <= largest_cap<std::uint16_t>())
        run_in<std::uint16_t>(mask, dims, cap_d, out);
    else
        run_in<std::uint32_t>(mask, dims, cap_d, out);
}

template void chessboard_distance(const std::uint8_t*, const Dims&, std::int64_t, std::uint8_t*);
template void chessboard_distance(const std::uint8_t*, const Dims&, std::int64_t, std::uint16_t*);
template void chessboard_distance(const std::uint8_t*, const Dims&, std::int64_t, std::int32_t*);

}  // namespace cdray

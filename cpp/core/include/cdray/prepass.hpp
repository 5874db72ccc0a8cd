// The first passes over a chunk of rays, before any ray is set up: the rays as structure of
// arrays (float32 input converted, exactly), the validity checks and the slab cull. The checks
// and the cull are plain loops over contiguous arrays that the compiler vectorises; on x86-64
// Linux each is built twice, for AVX2 and for the core's baseline, and the loader picks one for
// the CPU (GCC/Clang target_clones). Neither build contracts a multiply and an add (no FMA), so
// both give the same bits.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "cdray/ray.hpp"

namespace cdray {

// A ray's hit parameter is at most sqrt(3) * (max-norm distance to the world box) / max|d|; 2^1000
// keeps every t below ~1e301 (a margin, not the exact overflow limit).
CDRAY_INLINE bool t_fits(const double* o, const double* d, const glm::dvec3& lo, const glm::dvec3& hi) {
    double far = 0.0, dmax = 0.0;
    for (int k = 0; k < 3; ++k) {
        far = std::max(far, std::max(std::abs(o[k] - lo[k]), std::abs(o[k] - hi[k])));
        dmax = std::max(dmax, std::abs(d[k]));
    }
    return far * 1.7320508075688772 <= dmax * 0x1p1000;
}

// Up to kChunk rays of a batch, one array per coordinate.
constexpr std::size_t kChunk = 256;
struct RayChunk {
    std::size_t n = 0;
    double o[3][kChunk], d[3][kChunk];
    double t0[kChunk], t1[kChunk];
    dvec3 origin(std::size_t j) const { return {o[0][j], o[1][j], o[2][j]}; }
    dvec3 direction(std::size_t j) const { return {d[0][j], d[1][j], d[2][j]}; }
};

// Rays [begin, end) of the batch (end - begin <= kChunk).
void load_chunk(const RayBatch& rays, std::size_t begin, std::size_t end, RayChunk& c);

// Whether every ray of the chunk is good: finite origins and directions, non-zero directions,
// 0 <= t_min < inf, t_max >= t_min, and t_fits against the world box [lo, hi].
bool chunk_ok(const RayChunk& c, const glm::dvec3& lo, const glm::dvec3& hi);

// The box a cull keeps rays for, in index space, and the world -> index map.
struct CullBox {
    double lo[3]{}, hi[3]{};
    glm::dmat4 world_to_index{1.0};
    bool none = false;  // an empty box: every ray is culled
};

// enters[j]: whether ray j may enter the box within its [t_min, t_max] (slab test in index space,
// a relative margin of 1e-9 on the exit parameter).
void cull_chunk(const CullBox& box, const RayChunk& c, bool* enters);

}  // namespace cdray

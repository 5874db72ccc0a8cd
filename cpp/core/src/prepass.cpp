#include "cdray/prepass.hpp"

namespace cdray {

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && defined(__linux__) && !defined(CDRAY_NO_CLONES)
#define CDRAY_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CDRAY_CLONES
#endif

namespace {

template <typename S>
void deinterleave(const S* a, std::size_t n, double (*out)[kChunk]) {
    for (std::size_t j = 0; j < n; ++j)
        for (int k = 0; k < 3; ++k) out[k][j] = double(a[3 * j + size_t(k)]);
}

}  // namespace

void load_chunk(const RayBatch& rays, std::size_t begin, std::size_t end, RayChunk& c) {
    const std::size_t n = end - begin;
    c.n = n;
    if (rays.origins_f) {
        deinterleave(rays.origins_f + 3 * begin, n, c.o);
        deinterleave(rays.directions_f + 3 * begin, n, c.d);
    } else {
        deinterleave(rays.origins + 3 * begin, n, c.o);
        deinterleave(rays.directions + 3 * begin, n, c.d);
    }
    if (rays.t_min)
        std::copy(rays.t_min + begin, rays.t_min + end, c.t0);
    else
        std::fill(c.t0, c.t0 + n, rays.t_min_scalar);
    if (rays.t_max)
        std::copy(rays.t_max + begin, rays.t_max + end, c.t1);
    else
        std::fill(c.t1, c.t1 + n, rays.t_max_scalar);
}

// No early exit and no branch per check, so that the loop vectorises.
CDRAY_CLONES bool chunk_ok(const RayChunk& c, const glm::dvec3& lo, const glm::dvec3& hi) {
    int bad = 0;
    for (std::size_t j = 0; j < c.n; ++j) {
        const double ox = c.o[0][j], oy = c.o[1][j], oz = c.o[2][j];
        const double dx = c.d[0][j], dy = c.d[1][j], dz = c.d[2][j];
        const double t0 = c.t0[j], t1 = c.t1[j];
        // x - x is 0 for finite x and NaN for inf / NaN.
        const bool finite = (ox - ox == 0.0) & (oy - oy == 0.0) & (oz - oz == 0.0) & (dx - dx == 0.0) &
                            (dy - dy == 0.0) & (dz - dz == 0.0);
        const bool nonzero = (dx != 0.0) | (dy != 0.0) | (dz != 0.0);
        const bool range = (t0 >= 0.0) & (t0 < kInf) & (t1 >= t0);
        const double o[3] = {ox, oy, oz}, d[3] = {dx, dy, dz};
        const bool fits = t_fits(o, d, lo, hi);
        bad |= int(!(finite & nonzero & range & fits));
    }
    return bad == 0;
}

CDRAY_CLONES void cull_chunk(const CullBox& box, const RayChunk& c, bool* enters) {
    const glm::dmat4& W = box.world_to_index;
    double w[4][3], lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
        for (int col = 0; col < 4; ++col) w[col][k] = W[col][k];
        lo[k] = box.lo[k];
        hi[k] = box.hi[k];
    }
    const std::size_t n = box.none ? 0 : c.n;
    std::fill(enters + n, enters + c.n, false);
    // Selects only (no branch), so that the loop vectorises; -0.0 and +0.0 both count as flat.
    for (std::size_t j = 0; j < n; ++j) {
        const double ox = c.o[0][j], oy = c.o[1][j], oz = c.o[2][j];
        const double dx = c.d[0][j], dy = c.d[1][j], dz = c.d[2][j];
        double tn = c.t0[j], tf = c.t1[j];
        int out = 0;
        for (int k = 0; k < 3; ++k) {
            const double oi = w[0][k] * ox + w[1][k] * oy + w[2][k] * oz + w[3][k];
            const double di = w[0][k] * dx + w[1][k] * dy + w[2][k] * dz;
            const bool flat = di == 0.0;
            const double inv = 1.0 / (flat ? 1.0 : di);
            const double ta = (lo[k] - oi) * inv, tb = (hi[k] - oi) * inv;
            const double near = flat ? -kInf : (ta < tb ? ta : tb);
            const double far = flat ? kInf : (ta < tb ? tb : ta);
            out |= int(flat & ((oi < lo[k]) | (oi > hi[k]) | (oi != oi)));
            tn = near > tn ? near : tn;
            tf = far < tf ? far : tf;
        }
        const double tfa = tf < 0.0 ? -tf : tf;
        enters[j] = (out == 0) & (tn <= tf + 1e-9 * (1.0 + tfa));
    }
}

}  // namespace cdray

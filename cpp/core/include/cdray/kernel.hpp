// The per-ray work of a cast, resolved once per batch: one Kernel per (grid type, surface mode,
// algorithm), so the ray loop has no dispatch, no per-ray domain and no virtual call. Scene::cast
// and the render both run rays through a kernel; each worker thread owns a copy (the step tables
// of CD2 / CD3 live in it).
#pragma once

#include <algorithm>
#include <cstdint>
#include <type_traits>
#include <variant>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>

#include "cdray/octree.hpp"
#include "cdray/prepass.hpp"
#include "cdray/ray.hpp"
#include "cdray/smooth_visit.hpp"
#include "cdray/traverse.hpp"
#include "cdray/visit.hpp"

namespace cdray {

// One ray's answer, in world space.
struct RayResult {
    bool hit = false;
    double t = kInf;
    glm::dvec3 position{0.0}, normal{0.0};
    std::int32_t label = 0;
    Cell voxel{-1, -1, -1};
    std::uint32_t steps = 0;
    double traversed = 0.0;  // index-space length from the clipped start to the hit or the exit
};

// Which parts of a RayResult to compute (hit, t, label, voxel and steps always are).
struct Want {
    bool position = true, normal = true, traversed = true;
};

// The scene's index <-> world maps.
struct Placement {
    glm::dmat4 inverse{1.0};  // world -> index
    glm::dmat3 lin_inv{1.0};  // its linear part
    glm::dmat3 nmat{1.0};     // inverse transpose of the index -> world linear part: normals
};

// A coherence witness's verdict (render.cpp): `miss` when every ray offset from it by at most r
// cells misses; otherwise no such ray passes a 1-cell before world parameter t.
struct Witness {
    bool miss = false;
    double t = 0.0;
};

template <class Grid, Mode M, Algorithm A>
class Kernel {
public:
    static constexpr Mode mode = M;
    static constexpr Algorithm algorithm = A;

    // band: the smooth mode's band (smooth.hpp), null in the other modes.
    Kernel(const Grid& g, const Placement& P, double threshold, const Pyramid* pyramid, bool clip, bool traverse,
           const SmoothBand* band = nullptr)
        : g_(g),
          P_(P),
          thr_(threshold),
          pyramid_(pyramid),
          traverse_(traverse),
          band_(band),
          D_(make_domain(M, g.layout, g.objects, clip)),
          box_(make_domain(M, g.layout, g.objects, true)) {
        for (int k = 0; k < 3; ++k) {
            cull_box_.lo[k] = double(D_.lo[k]) - D_.shift - 1e-6;
            cull_box_.hi[k] = double(D_.hi[k]) + 1.0 - D_.shift + 1e-6;
            cull_box_.none |= D_.lo[k] > D_.hi[k];
        }
        cull_box_.world_to_index = P.inverse;
    }

    // The ray origin + t * direction over [t_min, t_max]. t_start > t_min (the render's leap)
    // starts the traversal at t_start instead: the caller certifies that the ray passes no 1-cell
    // before it; if the cell at t_start is nevertheless a candidate (rounding at a face), the ray
    // is traversed from t_min as if no leap had been asked for.
    RayResult cast(const glm::dvec3& o, const glm::dvec3& d, double t_min, double t_max, const Want& want,
                   double t_start = 0.0) {
        RayResult res;
        if (!dir_.matches(d)) dir_.set(P_.lin_inv, d);
        const RayDirection& ir = dir_;
        const double m = ir.m;
        const dvec3 o_idx = index_origin(P_.inverse, o);
        const dvec3 og = o_idx + dvec3(D_.shift);
        GridRay R;
        if (t_start > t_min) {
            if (!setup_grid_ray(og, ir, D_, t_start * m, t_max * m, R)) return res;
            if (!traverse_) return res;
            if (visitor_jump(R) == 0 && !setup_grid_ray(og, ir, D_, t_min * m, t_max * m, R)) return res;
        } else {
            if (!setup_grid_ray(og, ir, D_, t_min * m, t_max * m, R)) return res;
            if (!traverse_) return res;
        }
        auto finish = [&](const CellHit& h, bool found) {
            if (want.traversed) res.traversed = glm::length(ir.d_idx) * ((found ? h.t : R.t1) - R.t0);
            if (!found) return;
            res.hit = true;
            res.t = std::clamp(h.t / m, t_min, t_max);  // (exact but for rounding of the clip)
            res.label = h.label;
            res.voxel = h.cell;
            if (want.position) res.position = o + h.t * ir.d1;
            if (want.normal) {
                const glm::dvec3 n = h.inside ? -ir.d1 : P_.nmat * h.normal;
                const double len = glm::length(n);
                res.normal = len > 0.0 ? n / len : -ir.d1 / glm::length(ir.d1);
            }
        };
        if constexpr (M == Mode::ZeroOrder) {
            ZeroOrderVisitor<Grid> v{R, g_};
            const bool found = run(R, v, res.steps);
            finish(v.hit, found);
        } else if constexpr (M == Mode::Smooth) {
            SmoothVisitor<Grid> v{R, g_, *band_, o_idx, ir.d_idx};
            const bool found = run(R, v, res.steps);
            finish(v.hit, found);
        } else {
            TrilinearVisitor<Grid, M == Mode::TrilinearCenter> v{R, g_, o_idx, ir.d_idx, thr_};
            const bool found = run(R, v, res.steps);
            finish(v.hit, found);
        }
        return res;
    }

    // Marks in `enters` which rays of the chunk may enter the traversal domain's clip box: a
    // slab test in index space (prepass.hpp) on the box grown by 1e-6 cells, so that it never
    // drops a ray the exact set-up would keep (which rounds differently: scaled, snapped and
    // mirrored). A cheap first pass over a batch: the rays it drops are misses without a set-up.
    void cull(const RayChunk& c, bool* enters) const { cull_chunk(cull_box_, c, enters); }

    // Ray coherence (render.cpp): traverse the ray through the 1-cell box grown by r with jumps
    // shortened by r. `steps` counts the witness's steps.
    Witness certify(const glm::dvec3& o, const glm::dvec3& d, double t_min, double t_max, index_t r,
                    std::uint32_t& steps) {
        Witness w;
        if (g_.objects.empty()) {
            w.miss = true;
            return w;
        }
        Domain Dw = box_;
        for (int k = 0; k < 3; ++k) {
            Dw.lo[k] -= r;
            Dw.hi[k] += r;
        }
        if (!dir_.matches(d)) dir_.set(P_.lin_inv, d);
        const RayDirection& ir = dir_;
        GridRay R;
        if (!setup_grid_ray(index_origin(P_.inverse, o) + dvec3(Dw.shift), ir, Dw, t_min * ir.m, t_max * ir.m, R)) {
            w.miss = true;  // the ray never comes within r of a 1-cell
            return w;
        }
        WitnessVisitor<Grid> v{R, g_, r};
        traverse_cd(R, v, direct_, steps);
        w.miss = !v.failed;
        w.t = v.failed ? v.t_fail / ir.m : 0.0;
        return w;
    }

private:
    template <class V>
    bool run(const GridRay& R, V& v, std::uint32_t& steps) {
        if constexpr (A == Algorithm::FVT) {
            return traverse_fvt(R, v, steps);
        } else if constexpr (A == Algorithm::CD) {
            return traverse_cd(R, v, direct_, steps);
        } else if constexpr (A == Algorithm::CDTabulated) {
            return traverse_cd(R, v, tab_, steps);
        } else if constexpr (A == Algorithm::CDScaled) {
            return traverse_cd_scaled(R, v, scaled_, steps);
        } else {
            return traverse_octree(R, v, *pyramid_, steps);
        }
    }

    // Whether the first cell of R is a candidate (would be tested) rather than a certain 0-cell.
    index_t visitor_jump(const GridRay& R) const { return g_.jump(R.off); }

    const Grid& g_;
    const Placement& P_;
    double thr_;
    const Pyramid* pyramid_;
    bool traverse_;
    const SmoothBand* band_;
    Domain D_;            // the traversal domain (clipped to the 1-cells or not)
    Domain box_;          // the 1-cell box, for witnesses
    CullBox cull_box_;    // D_'s clip box grown by 1e-6 cells, for cull()
    DirectSteps direct_;  // CD1's ratios of the last direction
    TabulatedSteps tab_;
    ScaledSteps scaled_;
    RayDirection dir_;  // the last direction's set-up (rays often share one)
};

// Calls fn(tag) with std::integral_constant tags of the mode / algorithm (compile-time dispatch).
template <class Fn>
void with_mode(Mode mode, Fn&& fn) {
    switch (mode) {
        case Mode::ZeroOrder:
            fn(std::integral_constant<Mode, Mode::ZeroOrder>{});
            break;
        case Mode::TrilinearCenter:
            fn(std::integral_constant<Mode, Mode::TrilinearCenter>{});
            break;
        case Mode::TrilinearVertex:
            fn(std::integral_constant<Mode, Mode::TrilinearVertex>{});
            break;
        case Mode::Smooth:
            fn(std::integral_constant<Mode, Mode::Smooth>{});
            break;
    }
}

template <class Fn>
void with_algorithm(Algorithm a, Fn&& fn) {
    switch (a) {
        case Algorithm::FVT:
            fn(std::integral_constant<Algorithm, Algorithm::FVT>{});
            break;
        case Algorithm::CD:
            fn(std::integral_constant<Algorithm, Algorithm::CD>{});
            break;
        case Algorithm::CDTabulated:
            fn(std::integral_constant<Algorithm, Algorithm::CDTabulated>{});
            break;
        case Algorithm::CDScaled:
            fn(std::integral_constant<Algorithm, Algorithm::CDScaled>{});
            break;
        case Algorithm::Octree:
            fn(std::integral_constant<Algorithm, Algorithm::Octree>{});
            break;
    }
}

}  // namespace cdray

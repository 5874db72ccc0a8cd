// The per-ray work of a cast, resolved once per batch: one Kernel per (grid type, surface mode,
// algorithm), so the ray loop has no dispatch, no per-ray domain and no virtual call. Scene::cast
// and the render both run rays through a kernel; each worker thread owns a copy (the step tables
// of CD2 / CD3 live in it).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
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

    // One ray to cast: origin + t * direction over [t_min, t_max]. t_start > t_min (the render's
    // leap) starts the traversal at t_start instead: the caller certifies that the ray passes no
    // 1-cell before it; if the cell at t_start is nevertheless a candidate (rounding at a face),
    // the ray is traversed from t_min as if no leap had been asked for. `id` is the caller's.
    struct RayIn {
        glm::dvec3 o{0.0}, d{0.0};
        double t_min = 0.0, t_max = kInf, t_start = 0.0;
        std::size_t id = 0;
    };

    RayResult cast(const glm::dvec3& o, const glm::dvec3& d, double t_min, double t_max, const Want& want,
                   double t_start = 0.0) {
        RayResult res;
        GridRay R;
        dvec3 o_idx;
        Frame fr;
        if (!begin(RayIn{o, d, t_min, t_max, t_start, 0}, R, o_idx, fr)) return res;
        Visitor v = visitor(R, o_idx, fr.d_idx);
        const bool found = run(R, v, res.steps);
        finish(v.hit, found, R, fr, want, res);
        return res;
    }

    // Casts every ray next(in) hands out (it returns false when there are no more) and gives each
    // answer to done(id, result), in any order. The CD walks of up to kFlight rays are in flight at
    // once, one step of each in turn: a step's grid load waits on memory when the volume is larger
    // than the cache, and the loads of independent rays then overlap (each walk prefetches its
    // next cell). Every ray's arithmetic is cast()'s, so the answers are the same; the other
    // algorithms cast one ray after the other.
    template <class Next, class Done>
    void cast_many(Next&& next, Done&& done, const Want& want) {
        RayIn in;
        if constexpr (A != Algorithm::CD) {
            while (next(in)) done(in.id, cast(in.o, in.d, in.t_min, in.t_max, want, in.t_start));
        } else {
            Flight* f = flights_in_.data();
            // Fills slot s with the next ray that needs a walk (the others are answered at once).
            auto load = [&](Flight& s) {
                while (next(in)) {
                    s.res = RayResult{};
                    s.id = in.id;
                    dvec3 o_idx;
                    if (!begin(in, s.R, o_idx, s.fr)) {
                        done(s.id, s.res);
                        continue;
                    }
                    s.v.emplace(visitor(s.R, o_idx, s.fr.d_idx));
                    s.st.set_direction(s.R);
                    s.w = CdWalk(s.R);
                    g_.prefetch(s.R.off);
                    return true;
                }
                return false;
            };
            bool live[kFlight];
            int n_live = 0;
            for (int k = 0; k < flights_; ++k) n_live += (live[k] = load(f[k])) ? 1 : 0;
            while (n_live > 0)
                for (int k = 0; k < flights_; ++k) {
                    if (!live[k]) continue;
                    Flight& s = f[k];
                    ++s.res.steps;
                    const int r = s.w.step(s.R, *s.v, s.st);
                    if (r > 0) {
                        g_.prefetch(s.w.off);
                        continue;
                    }
                    finish(s.v->hit, r < 0, s.R, s.fr, want, s.res);
                    done(s.id, s.res);
                    if (!(live[k] = load(s))) --n_live;
                }
        }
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
    static constexpr int kFlight = 16;  // CD walks in flight in cast_many
    // Walks in flight: kFlight where it pays, measured on 2-32 MB grids (bench/PROFILES.md): on a
    // grid larger than a core's cache (its loads wait on memory), or in zero_order (a cheap cell
    // test). On a small grid a trilinear walk is short and its cell test long, and the walks of
    // several rays in turn only cost (mixed branch histories): one at a time there.
    static constexpr std::size_t kCacheResidentBytes = std::size_t(8) << 20;
    static int flights_for(const Grid& g) {
        return M == Mode::ZeroOrder || g.nbytes() > kCacheResidentBytes ? kFlight : 1;
    }

    using Visitor = std::conditional_t<
        M == Mode::ZeroOrder, ZeroOrderVisitor<Grid>,
        std::conditional_t<M == Mode::Smooth, SmoothVisitor<Grid>, TrilinearVisitor<Grid, M == Mode::TrilinearCenter>>>;

    // What finish() needs of a ray once its walk is over (the direction cache has moved on then).
    struct Frame {
        glm::dvec3 o{0.0}, d1{0.0};
        dvec3 d_idx{0.0};
        double m = 1.0, t_min = 0.0, t_max = kInf;
    };

    // A ray in flight in cast_many. The slots live as long as the kernel: the step ratios of a
    // slot's last direction are kept from one call to the next (the render calls once per block).
    struct Flight {
        GridRay R;
        Frame fr;
        std::optional<Visitor> v;
        CdWalk w;
        DirectSteps st;
        RayResult res;
        std::size_t id = 0;
    };

    // The set-up of one ray: false when it needs no walk (its answer is then the empty result).
    bool begin(const RayIn& in, GridRay& R, dvec3& o_idx, Frame& fr) {
        if (!dir_.matches(in.d)) dir_.set(P_.lin_inv, in.d);
        const RayDirection& ir = dir_;
        const double m = ir.m;
        fr = Frame{in.o, ir.d1, ir.d_idx, m, in.t_min, in.t_max};
        o_idx = index_origin(P_.inverse, in.o);
        const dvec3 og = o_idx + dvec3(D_.shift);
        if (in.t_start > in.t_min) {
            if (!setup_grid_ray(og, ir, D_, in.t_start * m, in.t_max * m, R)) return false;
            if (!traverse_) return false;
            return visitor_jump(R) != 0 || setup_grid_ray(og, ir, D_, in.t_min * m, in.t_max * m, R);
        }
        return setup_grid_ray(og, ir, D_, in.t_min * m, in.t_max * m, R) && traverse_;
    }

    Visitor visitor(const GridRay& R, const dvec3& o_idx, const dvec3& d_idx) const {
        if constexpr (M == Mode::ZeroOrder)
            return Visitor{R, g_};
        else if constexpr (M == Mode::Smooth)
            return Visitor{R, g_, *band_, o_idx, d_idx};
        else
            return Visitor{R, g_, o_idx, d_idx, thr_};
    }

    // The world-space answer from the walk's cell hit (found: whether there is one).
    void finish(const CellHit& h, bool found, const GridRay& R, const Frame& fr, const Want& want,
                RayResult& res) const {
        if (want.traversed) res.traversed = glm::length(fr.d_idx) * ((found ? h.t : R.t1) - R.t0);
        if (!found) return;
        res.hit = true;
        res.t = std::clamp(h.t / fr.m, fr.t_min, fr.t_max);  // (exact but for rounding of the clip)
        res.label = h.label;
        res.voxel = h.cell;
        if (want.position) res.position = fr.o + h.t * fr.d1;
        if (want.normal) {
            const glm::dvec3 n = h.inside ? -fr.d1 : P_.nmat * h.normal;
            const double len = glm::length(n);
            res.normal = len > 0.0 ? n / len : -fr.d1 / glm::length(fr.d1);
        }
    }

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
    int flights_ = flights_for(g_);
    std::array<Flight, kFlight> flights_in_;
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

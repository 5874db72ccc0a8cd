#include "cdray/scene.hpp"

#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "cdray/parallel.hpp"

namespace cdray {

namespace {

// Every affine must map index space to world space invertibly, with an affine last row.
void check_affine(const glm::dmat4& A) {
    // glm is column-major: A[col][row].
    if (A[0][3] != 0.0 || A[1][3] != 0.0 || A[2][3] != 0.0 || A[3][3] != 1.0)
        throw InvalidArgument("affine: the last row must be [0, 0, 0, 1]");
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!std::isfinite(A[c][r])) throw InvalidArgument("affine: entries must be finite");
    const glm::dmat3 L(A);
    // Voxel sizes far outside any physical unit would put index <-> world products near the ends
    // of double range (their cube is the determinant); refuse them rather than lose hits.
    for (int c = 0; c < 3; ++c) {
        const double len = glm::length(L[c]);
        if (len == 0.0)
            throw InvalidArgument("affine: the 3x3 part is singular (voxel axis " + std::to_string(c) +
                                  " has zero length)");
        if (!(len >= 1e-60 && len <= 1e60))
            throw InvalidArgument("affine: voxel axis " + std::to_string(c) + " has length " + std::to_string(len) +
                                  ", outside 1e-60 .. 1e60");
    }
    // Relative singularity test: |det| against the product of the column lengths.
    const double det = glm::determinant(L);
    const double cols = glm::length(L[0]) * glm::length(L[1]) * glm::length(L[2]);
    if (!(std::abs(det) > 1e-12 * cols))
        throw InvalidArgument("affine: the 3x3 part is singular (its columns are parallel or nearly so: |det| = " +
                              std::to_string(std::abs(det / cols)) + " x the product of the column lengths)");
}

}  // namespace

namespace {

// Throws InvalidArgument naming the first bad ray of the chunk, if there is one (`first` is the
// batch index of the chunk's ray 0).
void name_bad_ray(const RayChunk& c, const dvec3& lo, const dvec3& hi, std::size_t first) {
    for (std::size_t j = 0; j < c.n; ++j) {
        const std::size_t i = j + first;
        const dvec3 o = c.origin(j), d = c.direction(j);
        if (!(std::isfinite(o[0]) && std::isfinite(o[1]) && std::isfinite(o[2])))
            throw InvalidArgument("origins[" + std::to_string(i) + "] is not finite");
        if (!(std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2])))
            throw InvalidArgument("directions[" + std::to_string(i) + "] is not finite");
        if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0)
            throw InvalidArgument("directions[" + std::to_string(i) + "] has zero length");
        if (!t_fits(&o[0], &d[0], lo, hi))
            throw InvalidArgument("directions[" + std::to_string(i) +
                                  "] is too short for its distance to the volume: the hit's t would overflow "
                                  "float64; scale the direction up");
        const double t0 = c.t0[j], t1 = c.t1[j];
        if (!(t0 >= 0.0) || std::isinf(t0))
            throw InvalidArgument("t_min must be finite and >= 0, got " + std::to_string(t0) + " for ray " +
                                  std::to_string(i));
        if (!(t1 >= t0))
            throw InvalidArgument("t_max must be >= t_min (inf allowed), got " + std::to_string(t1) + " for ray " +
                                  std::to_string(i));
    }
}

}  // namespace

void validate_rays(const RayBatch& rays, const dvec3& lo, const dvec3& hi) {
    auto c = std::make_unique<RayChunk>();
    for (std::size_t b = 0; b < rays.n; b += kChunk) {
        load_chunk(rays, b, std::min(rays.n, b + kChunk), *c);
        if (!chunk_ok(*c, lo, hi)) name_bad_ray(*c, lo, hi, b);
    }
}

Scene::Scene(GridVariant grid, Mode mode, const glm::dmat4& affine) : grid_(std::move(grid)), mode_(mode) {
    check_affine(affine);
    affine_ = affine;
    placement_.inverse = glm::inverse(affine);
    placement_.lin_inv = glm::dmat3(placement_.inverse);
    placement_.nmat = glm::transpose(glm::inverse(glm::dmat3(affine)));
    std::visit([&](const auto& g) { dims_ = g.layout.dims; }, grid_);
    if (mode_ == Mode::Smooth)
        std::visit(
            [&](const auto& g) {
                if constexpr (!std::is_same_v<std::decay_t<decltype(g)>, GrayGrid>)
                    band_ = std::make_shared<const SmoothBand>(prepare_smooth(g));
            },
            grid_);
}

Scene Scene::from_labels(const SourceArray& src, const std::vector<std::int64_t>& visible, Mode mode,
                         const glm::dmat4& affine) {
    check_affine(affine);
    const std::int64_t top = visible.empty() ? 0 : visible.back();
    if (top <= std::int64_t(LabelGrid<std::uint8_t>::L))
        return Scene(prepare_labels<std::uint8_t>(src, visible, mode), mode, affine);
    if (top <= std::int64_t(LabelGrid<std::uint16_t>::L))
        return Scene(prepare_labels<std::uint16_t>(src, visible, mode), mode, affine);
    if (top <= kMaxLabel) return Scene(prepare_labels<std::uint32_t>(src, visible, mode), mode, affine);
    throw InvalidArgument("label " + std::to_string(top) + " is beyond the encodable range 1 .. 2**31-1");
}

Scene Scene::from_gray(const SourceArray& src, double threshold, Mode mode, const glm::dmat4& affine) {
    check_affine(affine);
    if (mode == Mode::Smooth)
        throw InvalidArgument(
            "mode 'smooth' reconstructs a smooth surface from labels; a gray-level volume has its own smooth "
            "interpolant: use mode 'trilinear_vertex' or 'trilinear_center' (or pass a label volume)");
    return Scene(prepare_gray(src, threshold, mode), mode, affine);
}

int Scene::storage_bits() const {
    return std::visit([](const auto& g) { return int(sizeof(typename std::decay_t<decltype(g)>::code_type) * 8); },
                      grid_);
}

std::size_t Scene::nbytes() const {
    return std::visit([](const auto& g) { return g.nbytes(); }, grid_) + (band_ ? band_->nbytes() : 0);
}

IndexBox Scene::object_bounds() const {
    return std::visit([](const auto& g) { return g.objects; }, grid_);
}

double Scene::threshold() const { return is_gray() ? std::get<GrayGrid>(grid_).threshold : 0.5; }
double Scene::background() const { return is_gray() ? std::get<GrayGrid>(grid_).background : 0.0; }

void Scene::world_bounds(glm::dvec3& lo, glm::dvec3& hi) const {
    lo = glm::dvec3(kInf);
    hi = glm::dvec3(-kInf);
    for (int c = 0; c < 8; ++c) {
        glm::dvec4 idx(1.0);
        for (int k = 0; k < 3; ++k) idx[k] = (c >> k) & 1 ? domain_hi(mode_, dims_[k]) : domain_lo(mode_);
        const glm::dvec3 w(affine_ * idx);
        lo = glm::min(lo, w);
        hi = glm::max(hi, w);
    }
}

const Pyramid& Scene::pyramid() const {
    std::lock_guard<std::mutex> lock(pyramid_cache_->mutex);
    if (!pyramid_cache_->pyramid) {
        std::visit(
            [&](const auto& g) {
                const ModeLayout& L = layout(mode_);
                const Domain D = make_domain(mode_, g.layout, g.objects, false);
                const Dims& d = g.layout.dims;
                // Level 0: the cells the visitors would test (jump 0 at the cell's sample, the
                // nearest in-array one for cells beyond the array: a lower bound).
                auto candidate = [&](index_t x, index_t y, index_t z) {
                    const index_t off = g.layout.offset(std::clamp<index_t>(x - L.cell_offset, 0, d.nx - 1),
                                                        std::clamp<index_t>(y - L.cell_offset, 0, d.ny - 1),
                                                        std::clamp<index_t>(z - L.cell_offset, 0, d.nz - 1));
                    return g.jump(off) == 0;
                };
                pyramid_cache_->pyramid = std::make_unique<Pyramid>(Pyramid::build(D.N, candidate));
            },
            grid_);
    }
    return *pyramid_cache_->pyramid;
}

void Scene::cast(const RayBatch& rays, const CastOptions& opt, const HitBuffers& out) const {
    if (opt.threads < 0) throw InvalidArgument("threads must be >= 0 (0: all cores)");
    glm::dvec3 lo, hi;
    world_bounds(lo, hi);
    const Want want{out.position != nullptr, out.normal != nullptr, out.traversed != nullptr};
    // Each chunk is validated right before it is cast (its rays are then in cache for the cast);
    // a chunk with a bad ray is not cast, and the first bad ray of the batch is named at the end.
    std::atomic<std::size_t> first_bad{rays.n};
    with_kernel(opt.algorithm, opt.clip_to_objects, opt.traverse, [&](const auto& proto) {
        using K = std::decay_t<decltype(proto)>;
        struct Worker {
            K k;
            const RayBatch* rays;
            const HitBuffers* out;
            Want want;
            glm::dvec3 lo, hi;
            std::atomic<std::size_t>* first_bad;
            void operator()(std::size_t begin, std::size_t end) {
                RayChunk& c = *chunk_;
                load_chunk(*rays, begin, end, c);
                const std::size_t m = c.n;
                if (!chunk_ok(c, lo, hi)) {
                    std::size_t cur = first_bad->load();
                    while (begin < cur && !first_bad->compare_exchange_weak(cur, begin)) {}
                    return;
                }
                const double nan = std::numeric_limits<double>::quiet_NaN();
                const HitBuffers& o = *out;
                // A vectorised slab pre-pass: rays that cannot enter the clip box skip the set-up.
                bool enters[kChunk];
                k.cull(c, enters);
                auto put = [&](std::size_t j, const RayResult& r) {
                    const std::size_t i = begin + j;
                    if (o.hit) o.hit[i] = r.hit;
                    if (o.t) o.t[i] = r.t;
                    if (o.label) o.label[i] = r.label;
                    if (o.steps) o.steps[i] = r.steps;
                    if (o.traversed) o.traversed[i] = r.traversed;
                    for (int q = 0; q < 3; ++q) {
                        if (o.position) o.position[3 * i + q] = r.hit ? r.position[q] : nan;
                        if (o.normal) o.normal[3 * i + q] = r.hit ? r.normal[q] : nan;
                        if (o.voxel) o.voxel[3 * i + q] = r.voxel[q];
                    }
                };
                const RayResult miss;
                std::size_t j = 0;
                auto next = [&](typename K::RayIn& in) {
                    for (; j < m && !enters[j]; ++j) put(j, miss);
                    if (j == m) return false;
                    in = typename K::RayIn{c.origin(j), c.direction(j), c.t0[j], c.t1[j], 0.0, j};
                    ++j;
                    return true;
                };
                k.cast_many(next, put, want);
            }
            std::unique_ptr<RayChunk> chunk_ = std::make_unique<RayChunk>();  // the worker's own (16 KiB)
        };
        std::vector<Worker> workers;
        workers.reserve(size_t(worker_count(opt.threads, rays.n, kChunk)));
        for (int w = 0; w < worker_count(opt.threads, rays.n, kChunk); ++w)
            workers.push_back(Worker{proto, &rays, &out, want, lo, hi, &first_bad});
        run_parallel(workers, rays.n, kChunk);
    });
    const std::size_t bad = first_bad.load();
    if (bad < rays.n) {
        auto c = std::make_unique<RayChunk>();
        load_chunk(rays, bad, std::min(rays.n, bad + kChunk), *c);
        name_bad_ray(*c, lo, hi, bad);
    }
}

}  // namespace cdray

// Rendering: tiles of pixels on worker threads (parallel.hpp), the calling thread reports progress.
//
// Ray coherence (the paper's closing idea). Orthographic cameras: all pixel rays share one
// direction and one t range [0, clip_end - clip_start], and a ray B of a block of pixels is the
// witness ray A shifted by an in-plane vector delta: B(t) = A(t) + delta. Perspective cameras:
// B(t) = A(t) + delta(t) with delta(t) = (clip_start + t) (d_B - d_A), growing with depth; only
// points of B inside the 1-cell box matter, so |delta| is bounded by its value at the box's
// largest depth. If every index-space delta of the block has max-norm <= r (r an integer), then
// for every point x, floor(x + delta) differs from floor(x) by at most r per axis.
// Kernel::certify traverses A through the 1-cell box grown by r with jumps shortened to n - r
// (visit.hpp, WitnessVisitor): every point of A within that box up to the first cell it cannot
// certify (at parameter t_w) then lies in a cell whose cube of radius r holds no 1-cell. A point
// of B inside the 1-cell box comes from a point of A inside the grown box, so
//   - if A is certified to its end, B passes no 1-cell: B misses, exactly as if it had been cast
//     (at the same t, so also within the same t range): the block is written as misses;
//   - else B passes no 1-cell before t_w: B's traversal may start at t_w (a leap). Its first 1-cell,
//     hit, t, normal and label are those of the traversal from t = 0: every cell before t_w is a
//     0-cell, and a cell's entry parameter (entry_t, ray.hpp) is the last lower-plane crossing,
//     which for a 1-cell lies after t_w either way. (Kernel::cast falls back to t = 0 when the
//     leap's first cell is a candidate, which only rounding at a face can cause.)
// The safe radius for a block of B x B pixels around its centre is
// r = ceil(B/2 * max_k(|ex_k| + |ey_k|)) with ex, ey the index-space vectors of one pixel step
// (perspective: at the box's largest depth). Blocks that are not certified are split in four, down
// to 4 x 4, each sub-block's witness starting at its parent's t_w; then the pixels are cast from
// the deepest t_w of their block.
#include "cdray/render.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include <glm/geometric.hpp>

namespace cdray {

namespace {

struct CoherencePlan {
    int block = 0;                // 0: off
    std::vector<index_t> radius;  // radius[level] for block >> level
};

CoherencePlan plan_coherence(const Scene& scene, const Camera& cam, const RenderRequest& req) {
    CoherencePlan plan;
    if (!req.coherence) return plan;
    const IndexBox ob = scene.object_bounds();
    if (ob.empty()) return plan;  // every ray is culled by the box anyway
    const glm::dmat3 c2w(cam.camera_to_world());
    const glm::dmat3 w2i(scene.placement().inverse);
    // Index-space offset between the rays of neighbouring pixels: constant for orthographic
    // cameras; for perspective ones (rays through the eye, directions (x, y, -1) in camera space,
    // origins at depth clip_start) the offset at depth z is z times the depth-1 offset, so
    // within the 1-cell box it is bounded by the box's largest depth.
    double scale = 1.0;
    if (cam.params().type == CameraType::Perspective) {
        const double pad = clip_pad(scene.mode());
        double far = 0.0;
        for (int c = 0; c < 8; ++c) {
            glm::dvec4 idx(1.0);
            for (int k = 0; k < 3; ++k) idx[k] = (c >> k) & 1 ? double(ob.hi[k]) + pad : double(ob.lo[k]) - pad;
            far = std::max(far, cam.depth_of(glm::dvec3(scene.affine() * idx)));
        }
        scale = std::min(far, cam.params().clip_end);
        if (!(scale > 0.0)) return plan;  // the box is behind the camera: every ray is culled
    }
    const glm::dvec3 ex = w2i * (c2w * glm::dvec3(cam.plane_dx(), 0.0, 0.0)) * scale;
    const glm::dvec3 ey = w2i * (c2w * glm::dvec3(0.0, cam.plane_dy(), 0.0)) * scale;
    double spread = 0.0;  // max-norm growth per pixel of in-plane offset along both axes
    for (int k = 0; k < 3; ++k) spread = std::max(spread, std::abs(ex[k]) + std::abs(ey[k]));
    // The relative margin covers the rounding of the directions the rays are traversed with
    // (each snapped to within 2^-46 of itself, ray.hpp): a few parts in 1e14 of a pixel step.
    spread *= 1.0 + 1e-9;
    // Blocks of 16 (or 8, 4) pixels split down to 4 x 4: a 2 x 2 level costs a witness per four
    // rays and, with the leaps, saves them hardly a step (measured on the sphere phantoms).
    for (int b : {16, 8, 4}) {
        const double r = std::ceil(0.5 * b * spread);
        if (r <= 8.0) {
            plan.block = b;
            for (int s = b; s >= 4; s /= 2) plan.radius.push_back(index_t(std::ceil(0.5 * s * spread)));
            return plan;
        }
    }
    return plan;  // pixels much larger than voxels: coherence would never certify
}

int find_color(const RenderRequest& req, std::int32_t label) {
    const auto it = std::lower_bound(req.color_labels.begin(), req.color_labels.end(), label);
    if (it == req.color_labels.end() || *it != label) return -1;
    return int(it - req.color_labels.begin());
}

// The parameter a leap starts at: just before the certified t_w (a margin far above the
// rounding of the witness's slab entry, far below a voxel).
double leap_start(double t_w) { return t_w > 0.0 ? t_w * (1.0 - 0x1p-40) : 0.0; }

template <class K>
class TileWorker {
public:
    TileWorker(const K& kernel, const Camera& c, const RenderRequest& r, const RenderBuffers& o, const CoherencePlan& p,
               int tiles_x)
        : k_(kernel),
          cam_(c),
          req_(r),
          out_(o),
          plan_(p),
          tiles_x_(tiles_x),
          W_(c.params().width),
          H_(c.params().height),
          t_max_(c.t_max()),
          need_center_(r.depth || r.position || r.normal || r.label || r.steps || (r.shaded && r.samples == 1)),
          want_{r.position, r.normal || r.shaded, false} {}

    void operator()(std::size_t begin, std::size_t end) {
        const int T = req_.tile;
        for (std::size_t i = begin; i < end; ++i) {
            const int tx = int(i % std::size_t(tiles_x_)), ty = int(i / std::size_t(tiles_x_));
            tile(tx * T, ty * T, std::min(W_, (tx + 1) * T), std::min(H_, (ty + 1) * T));
        }
    }

    RenderStats stats;

private:
    void tile(int c0, int r0, int c1, int r1) {
        if (plan_.block == 0) {
            pixels(c0, r0, c1, r1, 0.0);
            return;
        }
        const int B = plan_.block;
        for (int br = r0; br < r1; br += B)
            for (int bc = c0; bc < c1; bc += B) block(bc, br, std::min(bc + B, c1), std::min(br + B, r1), B, 0, 0.0);
    }

    // t_from: the world parameter before which the parent block's witness certified every ray.
    void block(int c0, int r0, int c1, int r1, int size, size_t level, double t_from) {
        // The witness sits at the centre of the full size x size block (which covers [c0, c1) x [r0, r1)).
        const CameraRay w = cam_.ray(c0 + 0.5 * size, r0 + 0.5 * size);
        ++stats.witness_rays;
        std::uint32_t steps = 0;
        const Witness verdict =
            k_.certify(w.origin, w.direction, leap_start(t_from), t_max_, plan_.radius[level], steps);
        stats.steps += steps;
        if (verdict.miss) {
            ++stats.witness_certified;
            fill_misses(c0, r0, c1, r1);
            return;
        }
        const double t_w = std::max(t_from, verdict.t);
        const int half = size / 2;
        if (level + 1 < plan_.radius.size()) {
            for (int rr = r0; rr < r1; rr += half)
                for (int cc = c0; cc < c1; cc += half)
                    block(cc, rr, std::min(cc + half, c1), std::min(rr + half, r1), half, level + 1, t_w);
            return;
        }
        pixels(c0, r0, c1, r1, t_w);
    }

    std::uint64_t rays_per_pixel() const {
        const std::uint64_t s = req_.shaded && req_.samples > 1 ? std::uint64_t(req_.samples) * req_.samples : 0;
        return (need_center_ ? 1 : 0) + s;
    }

    void count(const RayResult& r, double t_start) {
        ++stats.rays_cast;
        if (t_start > 0.0) ++stats.rays_leapt;
        stats.steps += r.steps;
        if (!r.hit && r.steps == 0) ++stats.rays_culled;
    }

    RayResult trace(double px, double py, double t_w, glm::dvec3& dir) {
        const CameraRay cr = cam_.ray(px, py);
        dir = cr.direction;
        const double t_start = leap_start(t_w);
        RayResult r = k_.cast(cr.origin, cr.direction, 0.0, t_max_, want_, t_start);
        count(r, t_start);
        return r;
    }

    // Premultiplied RGBA of one hit (headlight Lambert with a little ambient).
    void shade(const RayResult& r, const glm::dvec3& dir, float rgba[4]) const {
        if (!r.hit) {
            rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0.0f;
            return;
        }
        const int ci = find_color(req_, r.label);
        const float* col = ci >= 0 ? &req_.colors[size_t(3 * ci)] : req_.fallback;
        const double lambert = std::max(0.0, -glm::dot(r.normal, dir) / glm::length(dir));
        const float k = float(req_.ambient + (1.0 - req_.ambient) * lambert);
        for (int c = 0; c < 3; ++c) rgba[c] = col[c] * k;
        rgba[3] = 1.0f;
    }

    // The pixels [c0, c1) x [r0, r1), every ray of which passes no 1-cell before t_w: their
    // centre rays go through the kernel together (several walks in flight), the n x n samples of
    // a supersampled shading one pixel after the other.
    void pixels(int c0, int r0, int c1, int r1, double t_w) {
        const int w = c1 - c0;
        const std::size_t count_px = std::size_t(w) * std::size_t(r1 - r0);
        if (need_center_) {
            const double t_start = leap_start(t_w);
            if (dirs_.size() < count_px) dirs_.resize(count_px);
            std::size_t j = 0;
            auto next = [&](typename K::RayIn& in) {
                if (j == count_px) return false;
                const CameraRay cr = cam_.ray(c0 + int(j % std::size_t(w)) + 0.5, r0 + int(j / std::size_t(w)) + 0.5);
                dirs_[j] = cr.direction;
                in = typename K::RayIn{cr.origin, cr.direction, 0.0, t_max_, t_start, j};
                ++j;
                return true;
            };
            auto done = [&](std::size_t q, const RayResult& r) {
                const size_t idx = pixel_index(c0 + int(q % std::size_t(w)), r0 + int(q / std::size_t(w)));
                count(r, t_start);
                write(idx, r);
                if (req_.shaded && req_.samples == 1) shade(r, dirs_[q], out_.shaded + 4 * idx);
            };
            k_.cast_many(next, done, want_);
        }
        if (req_.shaded && req_.samples > 1) {
            const int n = req_.samples;
            for (int row = r0; row < r1; ++row)
                for (int col = c0; col < c1; ++col) {
                    float acc[4] = {0, 0, 0, 0};
                    for (int s = 0; s < n * n; ++s) {
                        const glm::dvec2 q = cam_.sample_position(col, row, s, n, req_.jitter, req_.seed);
                        glm::dvec3 dir;
                        const RayResult r = trace(q.x, q.y, t_w, dir);
                        float rgba[4];
                        shade(r, dir, rgba);
                        for (int c = 0; c < 4; ++c) acc[c] += rgba[c];
                    }
                    const size_t idx = pixel_index(col, row);
                    for (int c = 0; c < 4; ++c) out_.shaded[4 * idx + size_t(c)] = acc[c] / float(n * n);
                }
        }
        stats.pixels += count_px;
    }

    size_t pixel_index(int col, int row) const { return size_t(row) * size_t(W_) + size_t(col); }

    void write(size_t idx, const RayResult& r) {
        const float nan = std::numeric_limits<float>::quiet_NaN();
        if (out_.depth)
            out_.depth[idx] = r.hit ? float(cam_.params().clip_start + r.t) : std::numeric_limits<float>::infinity();
        for (int k = 0; k < 3; ++k) {
            if (out_.position) out_.position[3 * idx + size_t(k)] = r.hit ? float(r.position[k]) : nan;
            if (out_.normal) out_.normal[3 * idx + size_t(k)] = r.hit ? float(r.normal[k]) : nan;
        }
        if (out_.label) out_.label[idx] = r.label;
        if (out_.steps) out_.steps[idx] = r.steps;
    }

    // The pixels [c0, c1) x [r0, r1) as misses: row spans filled at once.
    void fill_misses(int c0, int r0, int c1, int r1) {
        const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
        const size_t w = size_t(c1 - c0);
        for (int row = r0; row < r1; ++row) {
            const size_t idx = size_t(row) * size_t(W_) + size_t(c0);
            if (out_.depth) std::fill_n(out_.depth + idx, w, inf);
            if (out_.position) std::fill_n(out_.position + 3 * idx, 3 * w, nan);
            if (out_.normal) std::fill_n(out_.normal + 3 * idx, 3 * w, nan);
            if (out_.label) std::fill_n(out_.label + idx, w, 0);
            if (out_.steps) std::fill_n(out_.steps + idx, w, 0u);
            if (out_.shaded) std::fill_n(out_.shaded + 4 * idx, 4 * w, 0.0f);
        }
        const std::uint64_t n = std::uint64_t(w) * std::uint64_t(r1 - r0);
        stats.pixels += n;
        stats.rays_skipped += n * rays_per_pixel();
    }

    K k_;
    const Camera& cam_;
    const RenderRequest& req_;
    const RenderBuffers& out_;
    const CoherencePlan& plan_;
    int tiles_x_, W_, H_;
    double t_max_;
    bool need_center_;
    Want want_;
    std::vector<glm::dvec3> dirs_;  // the centre rays' directions of the pixels in flight (shading)
};

void merge(RenderStats& a, const RenderStats& b) {
    a.pixels += b.pixels;
    a.rays_cast += b.rays_cast;
    a.rays_culled += b.rays_culled;
    a.rays_skipped += b.rays_skipped;
    a.rays_leapt += b.rays_leapt;
    a.witness_rays += b.witness_rays;
    a.witness_certified += b.witness_certified;
    a.steps += b.steps;
}

}  // namespace

RenderStats render(const Scene& scene, const Camera& camera, const RenderRequest& req, const RenderBuffers& out,
                   const ProgressFn& progress, double interval) {
    if (req.samples < 1 || req.samples > kMaxSamples)
        throw InvalidArgument("samples must be in 1 .. " + std::to_string(kMaxSamples) + ", got " +
                              std::to_string(req.samples));
    if (req.tile < 1 || req.tile > kMaxResolution)
        throw InvalidArgument("tile must be in 1 .. " + std::to_string(kMaxResolution) + ", got " +
                              std::to_string(req.tile));
    if (req.threads < 0) throw InvalidArgument("threads must be >= 0 (0: all cores)");
    if (req.shaded && !out.shaded) throw InvalidArgument("shaded output requested without a buffer");
    if (req.color_labels.size() * 3 != req.colors.size()) throw InvalidArgument("colors must hold 3 floats per label");
    const auto t_start = std::chrono::steady_clock::now();
    const int W = camera.params().width, H = camera.params().height, T = req.tile;
    const int tiles_x = (W + T - 1) / T, tiles_y = (H + T - 1) / T;
    const std::size_t total = std::size_t(tiles_x) * std::size_t(tiles_y);
    const CoherencePlan plan = plan_coherence(scene, camera, req);

    RenderStats stats;
    stats.block = plan.block;
    stats.coherence_radius = plan.block ? plan.radius[0] : -1;
    scene.with_kernel(req.algorithm, req.clip_to_objects, true, [&](const auto& proto) {
        using K = std::decay_t<decltype(proto)>;
        const std::size_t n = std::size_t(worker_count(req.threads, total, 1));
        std::vector<TileWorker<K>> workers(n, TileWorker<K>(proto, camera, req, out, plan, tiles_x));
        stats.cancelled = !run_parallel(workers, total, 1, progress, interval);
        for (const auto& w : workers) merge(stats, w.stats);
    });
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return stats;
}

}  // namespace cdray

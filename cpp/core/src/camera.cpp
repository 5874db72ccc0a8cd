// Blender's camera model. The view plane follows BKE_camera_params_compute_viewplane
// (source/blender/blenkernel/intern/camera.cc) in double precision; see camera.hpp for the
// conventions.
#include "cdray/camera.hpp"

#include <cmath>
#include <limits>

#include "cdray/common.hpp"

namespace cdray {

CameraType parse_camera_type(const std::string& s) {
    if (s == "PERSP") return CameraType::Perspective;
    if (s == "ORTHO") return CameraType::Orthographic;
    throw InvalidArgument("unknown camera type '" + s + "'; expected 'PERSP' or 'ORTHO'" +
                          (s == "PANO" ? " (panoramic cameras are not supported)" : ""));
}

SensorFit parse_sensor_fit(const std::string& s) {
    if (s == "AUTO") return SensorFit::Auto;
    if (s == "HORIZONTAL") return SensorFit::Horizontal;
    if (s == "VERTICAL") return SensorFit::Vertical;
    throw InvalidArgument("unknown sensor_fit '" + s + "'; expected 'AUTO', 'HORIZONTAL' or 'VERTICAL'");
}

const char* camera_type_name(CameraType t) {
    switch (t) {
        case CameraType::Perspective:
            return "PERSP";
        case CameraType::Orthographic:
            return "ORTHO";
    }
    return "?";
}

const char* sensor_fit_name(SensorFit f) {
    switch (f) {
        case SensorFit::Auto:
            return "AUTO";
        case SensorFit::Horizontal:
            return "HORIZONTAL";
        case SensorFit::Vertical:
            return "VERTICAL";
    }
    return "?";
}

namespace {

void require_positive(const char* name, double v) {
    if (!(std::isfinite(v) && v > 0.0))
        throw InvalidArgument(std::string("Camera: ") + name + " must be a finite number > 0, got " + format_double(v));
}

void require_finite(const char* name, double v) {
    if (!std::isfinite(v))
        throw InvalidArgument(std::string("Camera: ") + name + " must be finite, got " + format_double(v));
}

// splitmix64's finaliser: a cheap, well-mixed 64-bit hash for the per-pixel jitter.
std::uint64_t mix64(std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

// Top 53 bits -> [0, 1): never 1.0, so a jittered sample stays inside its stratum.
double unit_double(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

}  // namespace

Camera::Camera(const CameraParams& p) : params_(p) {
    require_positive("lens", p.lens);
    require_positive("sensor_width", p.sensor_width);
    require_positive("sensor_height", p.sensor_height);
    require_positive("ortho_scale", p.ortho_scale);
    require_positive("pixel_aspect_x", p.pixel_aspect_x);
    require_positive("pixel_aspect_y", p.pixel_aspect_y);
    require_positive("clip_start", p.clip_start);
    require_finite("clip_end", p.clip_end);
    require_finite("shift_x", p.shift_x);
    require_finite("shift_y", p.shift_y);
    if (!(p.clip_start < p.clip_end))
        throw InvalidArgument("Camera: clip_start must be < clip_end, got clip_start=" + format_double(p.clip_start) +
                              ", clip_end=" + format_double(p.clip_end));
    if (p.width <= 0 || p.height <= 0 || p.width > kMaxResolution || p.height > kMaxResolution)
        throw InvalidArgument("Camera: width and height must be in 1 .. " + std::to_string(kMaxResolution) + ", got " +
                              std::to_string(p.width) + " x " + std::to_string(p.height));

    // --- matrix_world -> normalised camera-to-world (Blender: normalize_m4 of the object matrix).
    const glm::dmat4& m = p.matrix_world;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!std::isfinite(m[c][r]))
                throw InvalidArgument("Camera: matrix_world has a non-finite entry at row " + std::to_string(r) +
                                      ", column " + std::to_string(c));
    // Bottom row must be (0, 0, 0, 1): object matrices are affine. The tolerance only forgives
    // round-off of a matrix built by products in double (|error| ~ 1e-16).
    constexpr double affine_tol = 1e-9;
    if (std::abs(m[0][3]) > affine_tol || std::abs(m[1][3]) > affine_tol || std::abs(m[2][3]) > affine_tol ||
        std::abs(m[3][3] - 1.0) > affine_tol)
        throw InvalidArgument("Camera: matrix_world is not affine (its last row is " + format_double(m[0][3]) + " " +
                              format_double(m[1][3]) + " " + format_double(m[2][3]) + " " + format_double(m[3][3]) +
                              ", expected 0 0 0 1)");
    glm::dmat3 axes;
    for (int c = 0; c < 3; ++c) {
        const glm::dvec3 col(m[c]);
        const double len = glm::length(col);
        if (!(len > 0.0) || !std::isfinite(len))
            throw InvalidArgument("Camera: matrix_world is not invertible (its " + std::string(1, "XYZ"[c]) +
                                  " axis has zero length)");
        axes[c] = col / len;
    }
    // The normalised axes have unit length, so |det| <= 1 with equality for orthogonal axes;
    // below 1e-9 the axes are (nearly) coplanar and the view would be degenerate.
    const double det = glm::determinant(axes);
    if (!(std::abs(det) > 1e-9))
        throw InvalidArgument(
            "Camera: matrix_world is not invertible (determinant of its "
            "normalised axes is " +
            format_double(det) + ")");
    const glm::dvec3 position(m[3]);
    camera_to_world_ = glm::dmat4(glm::dvec4(axes[0], 0.0), glm::dvec4(axes[1], 0.0), glm::dvec4(axes[2], 0.0),
                                  glm::dvec4(position, 1.0));
    const glm::dmat3 inv = glm::inverse(axes);
    world_to_camera_ = glm::dmat4(glm::dvec4(inv[0], 0.0), glm::dvec4(inv[1], 0.0), glm::dvec4(inv[2], 0.0),
                                  glm::dvec4(-(inv * position), 1.0));

    // --- view plane (BKE_camera_params_compute_viewplane with zoom 1 and no offset).
    const double W = p.width, H = p.height;
    const double ycor = p.pixel_aspect_y / p.pixel_aspect_x;
    // BKE_camera_sensor_fit: AUTO picks the larger aspect-corrected dimension, ties horizontal.
    if (p.sensor_fit == SensorFit::Auto)
        fit_ = (W * p.pixel_aspect_x >= H * p.pixel_aspect_y) ? SensorFit::Horizontal : SensorFit::Vertical;
    else
        fit_ = p.sensor_fit;
    // BKE_camera_sensor_size looks at the *setting*, not the resolved fit: AUTO uses
    // sensor_width even when it spans the image's height.
    const double sensor = (p.sensor_fit == SensorFit::Vertical) ? p.sensor_height : p.sensor_width;
    // Size of the fitted dimension on the plane at depth 1 (perspective; Blender works at depth
    // clip_start, which scales the plane and leaves the rays unchanged) or in world units (ortho).
    double pixsize = (p.type == CameraType::Orthographic) ? p.ortho_scale : sensor / p.lens;
    // viewfac: the fitted dimension in (aspect-corrected) pixels; shifts are in these units too.
    const double viewfac = (fit_ == SensorFit::Horizontal) ? W : ycor * H;
    pixsize /= viewfac;
    x0_ = (-0.5 * W + p.shift_x * viewfac) * pixsize;
    y0_ = (-0.5 * ycor * H + p.shift_y * viewfac) * pixsize;
    dx_ = pixsize;
    dy_ = ycor * pixsize;
}

glm::dmat4 Camera::projection_matrix() const noexcept {
    const double n = params_.clip_start, f = params_.clip_end;
    double l = x0_, r = x0_ + params_.width * dx_;
    double b = y0_, t = y0_ + params_.height * dy_;
    glm::dmat4 P(0.0);
    if (params_.type == CameraType::Perspective) {
        // Blender's perspective_m4 on the view plane at clip_start.
        l *= n;
        r *= n;
        b *= n;
        t *= n;
        P[0][0] = 2.0 * n / (r - l);
        P[1][1] = 2.0 * n / (t - b);
        P[2][0] = (r + l) / (r - l);
        P[2][1] = (t + b) / (t - b);
        P[2][2] = -(f + n) / (f - n);
        P[2][3] = -1.0;
        P[3][2] = -2.0 * f * n / (f - n);
    } else {
        // Blender's orthographic_m4.
        P[0][0] = 2.0 / (r - l);
        P[1][1] = 2.0 / (t - b);
        P[2][2] = -2.0 / (f - n);
        P[3][0] = -(r + l) / (r - l);
        P[3][1] = -(t + b) / (t - b);
        P[3][2] = -(f + n) / (f - n);
        P[3][3] = 1.0;
    }
    return P;
}

CameraRay Camera::ray(double px, double py) const noexcept {
    const double x = x0_ + px * dx_;
    const double y = y0_ + py * dy_;
    const double n = params_.clip_start;
    glm::dvec4 origin_cam, dir_cam;
    if (params_.type == CameraType::Perspective) {
        dir_cam = glm::dvec4(x, y, -1.0, 0.0);
        origin_cam = glm::dvec4(n * x, n * y, -n, 1.0);
    } else {
        dir_cam = glm::dvec4(0.0, 0.0, -1.0, 0.0);
        origin_cam = glm::dvec4(x, y, -n, 1.0);
    }
    return {glm::dvec3(camera_to_world_ * origin_cam), glm::dvec3(camera_to_world_ * dir_cam)};
}

double Camera::depth_of(const glm::dvec3& world) const noexcept {
    return -(world_to_camera_ * glm::dvec4(world, 1.0)).z;
}

glm::dvec2 Camera::project(const glm::dvec3& world) const noexcept {
    const glm::dvec3 c(world_to_camera_ * glm::dvec4(world, 1.0));
    double x = c.x, y = c.y;
    if (params_.type == CameraType::Perspective) {
        const double depth = -c.z;
        if (!(depth > 0.0)) {
            const double nan = std::numeric_limits<double>::quiet_NaN();
            return {nan, nan};
        }
        x /= depth;
        y /= depth;
    }
    return {(x - x0_) / dx_, (y - y0_) / dy_};
}

glm::dvec2 Camera::sample_position(int col, int row, int s, int samples, bool jitter,
                                   std::uint64_t seed) const noexcept {
    const int sx = s % samples, sy = s / samples;
    double u = 0.5, v = 0.5;
    if (jitter && samples > 1) {  // one sample per pixel is always the pixel centre
        std::uint64_t h = mix64(seed);
        h = mix64(h ^ static_cast<std::uint32_t>(col));
        h = mix64(h ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(row)) << 32));
        h = mix64(h ^ static_cast<std::uint32_t>(s));
        u = unit_double(h);
        v = unit_double(mix64(h));
    }
    const double inv = 1.0 / samples;
    return {col + (sx + u) * inv, row + (sy + v) * inv};
}

void Camera::rays(int samples, bool jitter, std::uint64_t seed, double* origins, double* directions) const {
    if (samples < 1) throw InvalidArgument("Camera.rays: samples must be >= 1, got " + std::to_string(samples));
    const int S = samples * samples;
    std::size_t k = 0;
    for (int row = 0; row < params_.height; ++row)
        for (int col = 0; col < params_.width; ++col)
            for (int s = 0; s < S; ++s, k += 3) {
                const glm::dvec2 q = sample_position(col, row, s, samples, jitter, seed);
                const CameraRay r = ray(q.x, q.y);
                origins[k] = r.origin.x;
                origins[k + 1] = r.origin.y;
                origins[k + 2] = r.origin.z;
                directions[k] = r.direction.x;
                directions[k + 1] = r.direction.y;
                directions[k + 2] = r.direction.z;
            }
}

}  // namespace cdray

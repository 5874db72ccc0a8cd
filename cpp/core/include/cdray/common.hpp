// Basic types shared by every part of the core: sizes, modes, algorithms, limits, errors.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

// Hot-path helpers the compiler must inline (a call per ray or per step costs more than the body).
#if defined(__GNUC__) || defined(__clang__)
#define CDRAY_INLINE inline __attribute__((always_inline))
#elif defined(_MSC_VER)
#define CDRAY_INLINE __forceinline
#else
#define CDRAY_INLINE inline
#endif
// A loop the compiler must keep out of line (its registers are then its own, not the caller's).
#if defined(__GNUC__) || defined(__clang__)
#define CDRAY_NOINLINE __attribute__((noinline))
#elif defined(_MSC_VER)
#define CDRAY_NOINLINE __declspec(noinline)
#else
#define CDRAY_NOINLINE
#endif

// A hint to bring the cache line holding *p towards the core (no fault on any address).
#if defined(__GNUC__) || defined(__clang__)
#define CDRAY_PREFETCH(p) __builtin_prefetch(p)
#else
#define CDRAY_PREFETCH(p) ((void)0)
#endif

namespace cdray {

using index_t = std::int64_t;  // voxel indices and linear offsets: volumes may exceed 2^31 voxels

struct Dims {
    index_t nx = 0, ny = 0, nz = 0;
    index_t operator[](int k) const { return k == 0 ? nx : (k == 1 ? ny : nz); }
    index_t count() const { return nx * ny * nz; }
};

enum class Mode { ZeroOrder, TrilinearCenter, TrilinearVertex, Smooth };
enum class Algorithm { FVT, CD, CDTabulated, CDScaled, Octree };

// Every mode and algorithm, in the order the Python face lists them (bindings export these).
inline constexpr Mode kModes[] = {Mode::ZeroOrder, Mode::TrilinearCenter, Mode::TrilinearVertex, Mode::Smooth};
inline constexpr Algorithm kAlgorithms[] = {Algorithm::FVT, Algorithm::CD, Algorithm::CDTabulated, Algorithm::CDScaled,
                                            Algorithm::Octree};

// Limits checked by the core (and exported by the bindings, so no other layer repeats them).
inline constexpr int kMaxSamples = 64;                 // n x n rays per pixel: n <= kMaxSamples
inline constexpr std::int64_t kMaxLabel = 2147483647;  // 2^31 - 1, the largest label of a uint32 grid
inline constexpr double kMaxVoxels = 1099511627776.0;  // 2^40: one byte each is 1 TiB
// A camera's width or height, and a render tile's side: 2^24 pixels (Blender's resolution_x is at
// most 65536 before its percentage), so that pixel and tile arithmetic in int never overflows.
inline constexpr int kMaxResolution = 1 << 24;

Mode parse_mode(const std::string& s);
Algorithm parse_algorithm(const std::string& s);
const char* mode_name(Mode m);
const char* algorithm_name(Algorithm a);

// A double as error messages print it: every digit that tells it apart (17 significant).
std::string format_double(double v);

// Bad input from the caller: becomes ValueError in Python.
struct InvalidArgument : std::invalid_argument {
    using std::invalid_argument::invalid_argument;
};

// Thrown by the bindings when a render's progress callback asked it to stop (the core itself
// reports a cancelled run through its return value).
struct Cancelled : std::runtime_error {
    using std::runtime_error::runtime_error;
};

}  // namespace cdray

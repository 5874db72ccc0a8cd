// Basic types shared by every part of the core: sizes, modes, algorithms, errors.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace cdray {

using index_t = std::int64_t;  // voxel indices and linear offsets: volumes may exceed 2^31 voxels

struct Dims {
    index_t nx = 0, ny = 0, nz = 0;
    index_t operator[](int k) const { return k == 0 ? nx : (k == 1 ? ny : nz); }
    index_t count() const { return nx * ny * nz; }
    // Linear offset of (x, y, z) in an x-fastest array.
    index_t offset(index_t x, index_t y, index_t z) const { return x + nx * (y + ny * z); }
};

enum class Mode { ZeroOrder, TrilinearCenter, TrilinearVertex };
enum class Algorithm { FVT, CD, CDTabulated, CDScaled, Octree };

Mode parse_mode(const std::string& s);
Algorithm parse_algorithm(const std::string& s);
const char* mode_name(Mode m);
const char* algorithm_name(Algorithm a);

// Bad input from the caller: becomes ValueError in Python.
struct InvalidArgument : std::invalid_argument {
    using std::invalid_argument::invalid_argument;
};

// Thrown by a render or cast whose progress callback asked it to stop.
struct Cancelled : std::runtime_error {
    using std::runtime_error::runtime_error;
};

}  // namespace cdray

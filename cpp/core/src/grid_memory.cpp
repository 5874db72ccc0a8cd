// The memory of a prepared grid (grid.hpp, Buffer).
#include <cstdlib>
#include <new>

#include "cdray/grid.hpp"

namespace cdray {

// Plain 4 KiB pages. Transparent huge pages (2 MiB-aligned arrays advised with MADV_HUGEPAGE) were
// tried and taken out: with walks in flight (kernel.hpp) they no longer changed a frame's time
// (the frog, 32 MB: 18.5 vs 18.6 ms zero_order, 29.5 vs 30.2 ms trilinear_vertex), while the
// first touch of huge pages could wait for the kernel to compact memory (the first Scene() of a
// 512 MB volume: 8.8 s against 1.9 s; bench/PROFILES.md).
void* allocate_grid_memory(std::size_t bytes) {
    void* p = std::malloc(bytes == 0 ? 1 : bytes);
    if (!p) throw std::bad_alloc();
    return p;
}

void free_grid_memory(void* p) { std::free(p); }

}  // namespace cdray

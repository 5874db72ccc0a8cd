// The memory of a prepared grid (grid.hpp, Buffer): huge pages for large arrays on Linux.
#include <cstdlib>
#include <new>

#include "cdray/grid.hpp"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace cdray {

void* allocate_grid_memory(std::size_t bytes) {
    if (bytes == 0) bytes = 1;
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    constexpr std::size_t huge = std::size_t(2) << 20;
    if (bytes >= 2 * huge) {
        const std::size_t rounded = (bytes + huge - 1) / huge * huge;
        void* p = nullptr;
        if (posix_memalign(&p, huge, rounded) != 0) throw std::bad_alloc();
        madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without transparent huge pages, 4 KiB pages
        return p;
    }
#endif
    void* p = std::malloc(bytes);
    if (!p) throw std::bad_alloc();
    return p;
}

void free_grid_memory(void* p) { std::free(p); }

}  // namespace cdray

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
        void* p = nullptr;
        if (posix_memalign(&p, huge, bytes) != 0) throw std::bad_alloc();
        // Advice only (without transparent huge pages, 4 KiB pages), and only for the whole 2 MiB
        // pages inside the array: the tail keeps 4 KiB pages, so the array never takes more
        // resident memory than its elements.
        madvise(p, bytes / huge * huge, MADV_HUGEPAGE);
        return p;
    }
#endif
    void* p = std::malloc(bytes);
    if (!p) throw std::bad_alloc();
    return p;
}

void free_grid_memory(void* p) { std::free(p); }

}  // namespace cdray

#pragma once
// How much memory this process may still take (Linux): the smaller of the address-space limit (ulimit -v,
// less what the process has mapped) and the memory the kernel reports available. Used to refuse work that
// cannot fit, in one line, before it starts.
#include <cstdint>
#include <string>

namespace partface {

struct MemoryRoom {
  std::uint64_t bytes = UINT64_MAX;  // UINT64_MAX when neither is known
  std::string limited_by;            // "the address-space limit (ulimit -v)", "available memory", or ""
};

MemoryRoom memory_room();

std::string format_bytes(std::uint64_t bytes);  // "3.82 GB", "512 MB"

// Hands the allocator's free pages back to the system (glibc: malloc_trim; elsewhere nothing). Many
// mid-sized blocks freed at once (a cohort's faces of a few MB each) stay resident in the allocator's heaps,
// while the next stage's large arrays are mapped afresh: without this the freed faces count in the peak.
void release_free_memory();

}  // namespace partface

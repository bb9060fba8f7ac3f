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

std::string format_bytes(std::uint64_t bytes);  // "3.8 GB", "512 MB"

}  // namespace partface

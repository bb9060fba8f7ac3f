// libFuzzer: the mask reader (JSON, versioned, checked against the reference topology) must throw
// partface::Error or return on any text.
#include "fuzz_support.hpp"
#include "partface/base/error.hpp"
#include "partface/parts/mask.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)partface::parts::parse_mask(text, "fuzz.json", partface::fuzz::fuzz_grid());
  } catch (const partface::Error&) {
  }
  return 0;
}

// libFuzzer: the manifest reader must throw partface::Error or return, never crash, on any bytes.
#include "fuzz_support.hpp"
#include "partface/base/error.hpp"
#include "partface/io/manifest.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = partface::fuzz::as_file(data, size, ".csv");
  try {
    const auto m = partface::io::read_manifest(file);
    partface::io::require_model_splits(m, 2);
  } catch (const partface::Error&) {
  }
  return 0;
}

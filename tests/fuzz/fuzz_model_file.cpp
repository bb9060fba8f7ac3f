// libFuzzer: the model-file loader (HDF5, statismo layout, versioned) must throw partface::Error or return
// on any bytes.
#include "fuzz_support.hpp"
#include "partface/base/error.hpp"
#include "partface/model/model_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = partface::fuzz::as_file(data, size, ".h5");
  try {
    (void)partface::model::load_part_model(file);
  } catch (const partface::Error&) {
  }
  return 0;
}

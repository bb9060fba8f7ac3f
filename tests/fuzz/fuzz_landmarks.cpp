// libFuzzer: the landmark reader (JSON, versioned) must throw partface::Error or return on any text.
#include "fuzz_support.hpp"
#include "partface/base/error.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/measure/measurements.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto lm = partface::measure::parse_landmarks(text, "fuzz.json");
    // What the commands do next: measure a mesh of the landmarks' vertex count.
    if (lm.vertex_count > 0 && lm.vertex_count <= 100000) {
      partface::mesh::Vertices V = partface::mesh::Vertices::Random(lm.vertex_count, 3);
      (void)partface::measure::measure_all(V, lm);
    }
  } catch (const partface::Error&) {
  }
  return 0;
}

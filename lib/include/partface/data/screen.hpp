#pragma once
// Screening a dataset for faces that pass the topology check but would poison a model: a vertex far away,
// a face at another scale, scrambled vertex order. Robust statistics over each cohort (median and MAD), so
// one bad face cannot hide by moving the average.
#include <string>
#include <vector>

#include "partface/io/manifest.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::data {

struct Outlier {
  std::size_t index = 0;  // into the manifest's entries
  std::string problem;    // "RMS distance 412.3 mm to the aligned mean, the cohort's median is 2.1 mm"
};

// faces: one #V by 3 matrix per manifest entry (mm). Per cohort: each face's size (RMS distance to its
// centroid) against the cohort's median size (outside 1/1.3 to 1.3 times is a scale mismatch), and its RMS
// distance to the cohort's mean after a rigid alignment, flagged above max(median + 8 robust sd, 3 times
// the median). Non-finite sizes or distances are outliers too. Cohorts of fewer than 3 faces are skipped.
// The faces' alignments run on `threads` threads; the result does not depend on the count.
std::vector<Outlier> screen_faces(const io::Manifest& manifest, const std::vector<mesh::Vertices>& faces,
                                  int threads = 2);

}  // namespace partface::data

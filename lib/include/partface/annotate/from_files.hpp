#pragma once
// Annotations of any registered template from the user's own files: the part
// labels from a per-vertex label file, the landmarks from points snapped to the template's vertices. Rings,
// blend region, fixed zone and PCA domains then follow from the labels as for the ICT template
// (parts::make_mask).
#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "partface/measure/landmarks.hpp"
#include "partface/mesh/mesh.hpp"
#include "partface/parts/mask.hpp"

namespace partface::annotate {

// The palette of PLY label files, RGB 0-255 per part in parts::Part order: eyes (204, 121, 167), nose
// (0, 158, 115), mouth (213, 94, 0), ears (230, 159, 0), mask (209, 209, 204) (Okabe-Ito, as the parts
// picture draws them). A vertex colour within 12 per channel of one entry takes that part.
const std::array<std::array<int, 3>, parts::kNumParts>& label_palette();

// One label per vertex of `mesh` from FILE, by its extension:
// - .csv: a header `vertex,part`, then one row per vertex (0-based index, part name);
// - .ply: the template itself with vertex colours on the palette (red, green, blue properties);
// - .obj: the template with its faces in groups named after the parts (`g nose`); a vertex takes the part
//   of its faces' groups, a small part winning over the mask where they meet.
// Throws "FILE: problem" for an unlabelled or twice-labelled vertex, an unknown part name, a colour off the
// palette, a vertex count other than the mesh's, a vertex where two small parts meet, a part with no vertex.
std::vector<int> read_part_labels(const std::filesystem::path& file, const mesh::Mesh& mesh);

// Warnings for parts that fall into more pieces than expected (eyes and ears 2, the others 1), and fewer.
std::vector<std::string> part_piece_warnings(const parts::PartMask& mask, const mesh::Mesh& mesh);

// The points of a CSV `name,x,y,z` (a header line, then one landmark a row, Farkas names as
// landmark_names(), each once), in file order, coordinates times `scale`. Throws "FILE: line N: problem".
std::vector<std::pair<std::string, Eigen::RowVector3d>> read_landmark_points(const std::filesystem::path& csv,
                                                                             double scale = 1.0);

// Landmarks from a CSV `name,x,y,z` (Farkas names as landmark_names(), coordinates in the mesh's frame and
// unit times `scale`, i.e. in mm after it), each snapped to the nearest vertex of `mesh`.
struct SnappedLandmarks {
  measure::Landmarks landmarks;  // vertex_count and topology of `mesh`
  std::vector<double> snap_mm;   // per landmark (landmarks.items order): distance to its vertex
};
// Throws "FILE: problem" for an unknown or repeated name, a malformed row, a snap farther than tolerance_mm
// (naming the landmark and the distance), and missing landmarks (named together with the measurements that
// need them).
SnappedLandmarks landmarks_from_points(const std::filesystem::path& csv, const mesh::Mesh& mesh,
                                       double tolerance_mm, double scale = 1.0);

}  // namespace partface::annotate

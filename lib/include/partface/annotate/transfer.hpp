#pragma once
// Carry a template's annotations (part labels, landmarks) to another topology of the same kind of surface:
// align the new mesh to the annotated one (similarity: rotation, translation, uniform scale; iterated closest
// points from a start that matches centroids and sizes, so the two must face roughly the same way), then take
// each vertex's label from the closest point of the annotated surface, and each landmark to the closest
// point of the new surface (barycentric weights on the new vertices, landmark format version 2).
#include <vector>

#include "partface/measure/landmarks.hpp"
#include "partface/mesh/mesh.hpp"
#include "partface/parts/mask.hpp"

namespace partface::annotate {

struct TransferResult {
  std::vector<int> labels;          // #V of the new mesh
  measure::Landmarks landmarks;     // on the new mesh (vertex_count and topology set)
  std::vector<double> landmark_mm;  // per landmark (landmarks.items order): distance between its position on
                                    // the new mesh and on the annotated one (the annotated mesh's mm)
  double mixed_share = 0;  // share of the new vertices whose closest triangle had corners of several parts
  double scale = 1;        // of the alignment (new -> annotated)
  double rms_mm = 0;       // RMS closest-point distance after the alignment
  Eigen::Matrix4d alignment = Eigen::Matrix4d::Identity();  // new mesh -> annotated mesh frame
};

TransferResult transfer_annotations(const mesh::Mesh& from, const std::vector<int>& from_labels,
                                    const measure::Landmarks& from_landmarks, const mesh::Mesh& to,
                                    int iterations = 30);

}  // namespace partface::annotate

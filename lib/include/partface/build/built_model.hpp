#pragma once
// A built part-based model as one value: the per-part PCA model, the eigenvector selection, the blend
// settings and the anthropometric mapping. `partface build` makes it, model files hold it (model_file.hpp),
// every later command reads it.
#include "partface/blend/blender.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/model/part_model.hpp"
#include "partface/select/eigen_selection.hpp"

namespace partface::build {

struct BuiltModel {
  model::PartModel model;
  select::SelectionResult selection;  // empty steps when the model was saved without one
  blend::BlendOptions blend;
  mapping::AnthropometricModel anthropometry;  // empty when not built
  std::string written_by;  // "partface VERSION" that wrote the file (set on load; "" for files before 0.1)
};

}  // namespace partface::build

#include "partface/model/model_file.hpp"

#include <algorithm>
#include <ctime>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/version.hpp"
#include "partface/io/hdf5.hpp"
#include "partface/io/staged_outputs.hpp"
#include "partface/mesh/topology.hpp"

namespace fs = std::filesystem;

namespace partface::model {

namespace h5 = io::h5;
namespace {

using IntMatrix = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic>;

std::string now_iso() {
  char buf[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// Triangles of `tris` whose three vertices are all in the domain, re-indexed into it (3 by m, statismo).
IntMatrix domain_cells(const mesh::Triangles& tris, const std::vector<int>& domain, int n) {
  std::vector<int> pos(static_cast<std::size_t>(n), -1);
  for (std::size_t k = 0; k < domain.size(); ++k) pos[domain[k]] = static_cast<int>(k);
  std::vector<Eigen::Vector3i> kept;
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    const int a = pos[tris(t, 0)], b = pos[tris(t, 1)], c = pos[tris(t, 2)];
    if (a >= 0 && b >= 0 && c >= 0) kept.emplace_back(a, b, c);
  }
  IntMatrix cells(3, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k) cells.col(static_cast<Eigen::Index>(k)) = kept[k];
  return cells;
}

}  // namespace

void write_part_model(const fs::path& path, const MorphableModel& c) {
  const auto& m = c.model;
  {
    h5::File f = h5::File::create(path.string());
    f.create_group("/version");
    f.write_int("/version/majorVersion", 0);
    f.write_int("/version/minorVersion", 9);

    const mesh::Triangles tris = mesh::triangulate(m.reference.F, m.reference.V);
    for (int d = 0; d < parts::kNumParts; ++d) {
      const auto& P = m.parts[d];
      const std::string g = "/parts/" + parts::part_names()[d];
      f.create_group(g + "/model");
      f.write_vector(g + "/model/mean", P.mean);
      f.write_matrix(g + "/model/pcaBasis", P.basis);
      f.write_vector(g + "/model/pcaVariance", P.variance);
      f.write_scalar(g + "/model/noiseVariance", 0.0);
      f.create_group(g + "/representer");
      f.write_string_attr(g + "/representer", "name", "vtkPolyDataRepresenter");
      f.write_string_attr(g + "/representer", "datasetType", "POLYGON_MESH");
      f.write_matrix(g + "/representer/points", mesh::gather(m.reference.V, P.domain).transpose());
      f.write_int_matrix(g + "/representer/cells", domain_cells(tris, P.domain, m.reference.num_vertices()));
      f.create_group(g + "/modelinfo");
      f.write_string_attr(g + "/modelinfo", "build-time", now_iso());
      f.write_string_attr(
          g + "/modelinfo", "basis-scaling",
          P.weights.size() == 0
              ? "orthonormal: pcaBasis columns have unit norm; pcaVariance holds the "
                "eigenvalues (mm^2)"
              : "orthonormal in the area inner product: pcaBasis^T W pcaBasis = I, W the "
                "per-vertex weights /parts/<part>/partface/vertexWeights (each vertex's three "
                "rows); pcaVariance holds the eigenvalues (mm^2); a face's weights are "
                "pcaBasis^T W (face - mean)");
      f.write_string_attr(g + "/modelinfo", "modelBuilder",
                          "partface build (PCA of the part's domain, Gram method)");
      if (m.scores[d].size() > 0) f.write_matrix(g + "/modelinfo/scores", m.scores[d]);
      f.create_group(g + "/partface");
      f.write_ints(g + "/partface/domain", P.domain);
      f.write_int(g + "/partface/selected", m.selected[d]);
      // Only for an area-weighted PCA (a file without them is Euclidean, as every file before them).
      if (P.weights.size() > 0) f.write_vector(g + "/partface/vertexWeights", P.weights);
    }

    f.create_group("/partface/mask");
    f.write_string_attr("/partface", "format", "partface-model");
    f.write_string_attr("/partface", "cohort", m.cohort);
    f.write_string_attr("/partface", "units", "mm");
    f.write_string_attr("/partface", "writer", "partface " + partface::version());
    f.write_int("/partface/formatVersion",
                pca_weighting(m) == ErrorWeighting::area ? kModelFormatVersion : kOldestModelFormatVersion);
    f.write_int("/partface/trainCount", m.train_count);
    f.write_matrix("/partface/reference", m.reference.V);
    std::vector<int> offsets{0}, indices;
    for (const auto& p : m.reference.F) {
      indices.insert(indices.end(), p.begin(), p.end());
      offsets.push_back(static_cast<int>(indices.size()));
    }
    f.write_ints("/partface/polygonOffsets", offsets);
    f.write_ints("/partface/polygonIndices", indices);
    f.write_ints("/partface/mask/labels", m.mask.labels);
    f.write_string_attr("/partface/mask", "generator", m.mask.generator);
    // Written only for a width mask (a file without it has the three rings, as every file before it).
    if (m.mask.transition_mm > 0) f.write_scalar("/partface/mask/transitionMm", m.mask.transition_mm);

    f.create_group("/partface/blend");
    f.write_int("/partface/blend/maxIterations", c.blend.max_iterations);
    f.write_scalar("/partface/blend/tolerance", c.blend.tolerance);
    f.write_int("/partface/blend/rotations", c.blend.rotations ? 1 : 0);

    f.create_group("/partface/selection");
    f.write_ints("/partface/selection/counts", std::vector<int>(m.selected.begin(), m.selected.end()));
    f.write_string_attr("/partface/selection", "stopReason", c.selection.stop_reason);
    // Written only when not the paper's per-vertex means, which a file without it means (files before it
    // were all per-vertex; a per-vertex model's file stays the same bytes).
    if (m.error_weighting != ErrorWeighting::vertex)
      f.write_string_attr("/partface/selection", "errorWeighting", to_string(m.error_weighting));
    // The same for the alignment: absent means every vertex alike (every file before it).
    if (m.alignment != Alignment::every_vertex)
      f.write_string_attr("/partface/selection", "alignment", to_string(m.alignment));
    // One row per step: step, part, error, train median, validation median, 5 part errors, 5 counts.
    Eigen::MatrixXd steps(static_cast<Eigen::Index>(c.selection.steps.size()), 15);
    for (std::size_t k = 0; k < c.selection.steps.size(); ++k) {
      const auto& s = c.selection.steps[k];
      auto row = steps.row(static_cast<Eigen::Index>(k));
      row(0) = s.step;
      row(1) = s.part;
      row(2) = s.error;
      row(3) = s.train_median;
      row(4) = s.validation_median;
      for (int d = 0; d < parts::kNumParts; ++d) {
        row(5 + d) = s.part_error[d];
        row(10 + d) = s.counts[d];
      }
    }
    f.write_matrix("/partface/selection/steps", steps);

    const auto& a = c.anthropometry;
    if (!a.empty()) {
      const std::string g = "/partface/anthropometry";
      f.create_group(g);
      f.write_string_attr(g, "landmarks", measure::landmarks_to_json(a.landmarks));
      f.write_vector(g + "/mean", a.standardizer.mean);
      f.write_vector(g + "/sd", a.standardizer.sd);
      f.write_vector(g + "/min", a.standardizer.min);
      f.write_vector(g + "/max", a.standardizer.max);
      f.write_ints(g + "/constant",
                   std::vector<int>(a.standardizer.constant.begin(), a.standardizer.constant.end()));
      f.write_matrix(g + "/correlation", a.correlation);
      for (int d = 0; d < parts::kNumParts; ++d) {
        const std::string pg = g + "/" + parts::part_names()[d];
        f.create_group(pg);
        f.write_ints(pg + "/measurements", a.parts[d].measurements);
        f.write_matrix(pg + "/M", a.parts[d].M);
        f.write_string_attr(pg, "stopReason", a.selection[d].stop_reason);
        Eigen::MatrixXd t(static_cast<Eigen::Index>(a.selection[d].trajectory.size()), 5);
        for (std::size_t k = 0; k < a.selection[d].trajectory.size(); ++k) {
          const auto& st = a.selection[d].trajectory[k];
          t.row(static_cast<Eigen::Index>(k)) << st.step, st.measurement, st.mean_dge, st.dni, st.quality;
        }
        f.write_matrix(pg + "/trajectory", t);
      }
    }
  }
}

void export_statismo(const MorphableModel& c, int part, const fs::path& file) {
  const auto& m = c.model;
  if (part < 0 || part >= parts::kNumParts) throw Error("export-statismo: no part " + std::to_string(part));
  const auto& P = m.parts[part];
  const std::string name = parts::part_names()[part];
  const int k = m.selected[part];
  if (k <= 0) throw file_error(file.string(), "part " + name + " has no selected component to export");
  const mesh::Triangles tris = mesh::triangulate(m.reference.F, m.reference.V);
  write_atomically(file, [&](const fs::path& tmp) {
    h5::File f = h5::File::create(tmp.string());
    f.create_group("/representer");
    f.write_string_attr("/representer", "name", "vtkStandardMeshRepresenter");
    f.write_string_attr("/representer", "datasetType", "POLYGON_MESH");
    f.write_matrix_f32("/representer/points", mesh::gather(m.reference.V, P.domain).transpose());
    f.write_uint_matrix("/representer/cells", domain_cells(tris, P.domain, m.reference.num_vertices()));
    f.create_group("/model");
    f.write_vector_f32("/model/mean", P.mean);
    // statismo's basis is orthonormal: an area-weighted part's first k components as the same Gaussian in
    // a Euclidean-orthonormal basis (pca::euclidean_basis; the same faces, mean and covariance).
    const pca::EuclideanBasis E = pca::euclidean_basis(P, k);
    f.write_matrix_f32("/model/pcaBasis", E.basis);
    f.write_vector_f32("/model/pcaVariance", E.variance);
    f.write_scalar_f32("/model/noiseVariance", 0.0);
    f.create_group("/modelinfo/modelBuilder-0/parameters");
    f.create_group("/modelinfo/modelBuilder-0/dataInfo");
    const std::string when = now_iso();
    f.write_string("/modelinfo/build-time", when);
    if (m.scores[part].size() > 0)
      f.write_matrix_f32("/modelinfo/scores", E.change * m.scores[part].topRows(k));
    f.write_string("/modelinfo/modelBuilder-0/builderName",
                   "partface build (PCA of the " + name + " domain)");
    f.write_string("/modelinfo/modelBuilder-0/buildTime", when);
    f.write_string("/modelinfo/modelBuilder-0/parameters/selectedComponents", std::to_string(k));
    f.write_string("/modelinfo/modelBuilder-0/parameters/units", "mm");
    f.write_string("/modelinfo/modelBuilder-0/dataInfo/cohort", m.cohort);
    f.write_string("/modelinfo/modelBuilder-0/dataInfo/trainCount", std::to_string(m.train_count));
    f.create_group("/version");
    f.write_int("/version/majorVersion", 0);
    f.write_int("/version/minorVersion", 9);
  });
}

void save_part_model(const fs::path& file, const MorphableModel& c) {
  write_atomically(file, [&](const fs::path& tmp) { write_part_model(tmp, c); });
}

MorphableModel load_part_model(const fs::path& file, Components components) {
  const std::string src = file.string();
  // A build killed in the middle of committing its outputs left this file old or new beside tables of the
  // other run (see io::OutputSet): refused, naming the command that finishes the commit. Reading changes
  // nothing on disk.
  const fs::path folder = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  if (const auto journals = io::interrupted_commits(folder, file.filename().string()); !journals.empty())
    throw file_error(src, "a build was killed while replacing it and its tables (" +
                              journals.front().filename().string() + "); `partface repair " +
                              folder.string() + "` finishes that build's outputs");
  h5::File f = h5::File::open_read(src);
  if (!f.exists("/partface/formatVersion"))
    throw file_error(src, "not a PartFace model file (no /partface group)");
  if (f.read_string_attr("/partface", "format") != "partface-model") {
    throw file_error(src, "not a PartFace model file (/partface@format is not partface-model)");
  }
  const int version = f.read_int("/partface/formatVersion");
  if (version < kOldestModelFormatVersion || version > kModelFormatVersion) {
    throw file_error(src, "unsupported model file version " + std::to_string(version) +
                              " (this build reads " + std::to_string(kOldestModelFormatVersion) + " to " +
                              std::to_string(kModelFormatVersion) + ")");
  }
  MorphableModel c;
  auto& m = c.model;
  if (f.has_attr("/partface", "writer")) c.written_by = f.read_string_attr("/partface", "writer");
  m.cohort = f.read_string_attr("/partface", "cohort");
  m.train_count = f.read_int("/partface/trainCount");
  m.reference.V = f.read_matrix("/partface/reference");
  if (m.reference.V.cols() != 3) throw file_error(src, "/partface/reference must be #V by 3");
  const int n = static_cast<int>(m.reference.V.rows());
  const auto offsets = f.read_ints("/partface/polygonOffsets");
  const auto indices = f.read_ints("/partface/polygonIndices");
  for (std::size_t k = 0; k + 1 < offsets.size(); ++k) {
    if (offsets[k] < 0 || offsets[k + 1] < offsets[k] || offsets[k + 1] > static_cast<int>(indices.size())) {
      throw file_error(src, "corrupt polygon offsets");
    }
    mesh::Polygon p(indices.begin() + offsets[k], indices.begin() + offsets[k + 1]);
    for (int v : p)
      if (v < 0 || v >= n)
        throw file_error(src, "polygon " + std::to_string(k) + " has an out-of-range vertex");
    m.reference.F.push_back(std::move(p));
  }
  const auto labels = f.read_ints("/partface/mask/labels");
  if (static_cast<int>(labels.size()) != n)
    throw file_error(src, "mask labels do not match the reference mesh");
  try {
    const bool width = f.exists("/partface/mask/transitionMm");
    const double transition_mm = width ? f.read_scalar("/partface/mask/transitionMm") : 0.0;
    if (width && !(transition_mm > 0))
      throw Error("/partface/mask/transitionMm must be a width in mm above 0");
    m.mask = parts::make_mask(labels, m.reference, f.read_string_attr("/partface/mask", "generator"),
                              transition_mm);
  } catch (const Error& e) {
    throw file_error(src, e.what());
  }
  for (int d = 0; d < parts::kNumParts; ++d) {
    const std::string g = "/parts/" + parts::part_names()[d];
    if (!f.exists(g + "/model/pcaBasis")) throw file_error(src, "missing part model " + g);
    auto& P = m.parts[d];
    P.mean = f.read_vector(g + "/model/mean");
    P.variance = f.read_vector(g + "/model/pcaVariance");
    P.domain = f.read_ints(g + "/partface/domain");
    m.selected[d] = f.read_int(g + "/partface/selected");
    const auto shape = f.shape(g + "/model/pcaBasis");
    const auto n3 = static_cast<Eigen::Index>(P.domain.size()) * 3;
    if (P.mean.size() != n3 || shape.size() != 2 || static_cast<Eigen::Index>(shape[0]) != n3 ||
        static_cast<Eigen::Index>(shape[1]) != P.variance.size()) {
      throw file_error(src, g + ": mean, basis, variance and domain sizes disagree");
    }
    if (m.selected[d] < 0 || m.selected[d] > P.variance.size()) {
      throw file_error(src, g + ": selected count " + std::to_string(m.selected[d]) + " exceeds the basis");
    }
    const bool selected_only = components == Components::selected;
    P.basis = f.read_matrix(g + "/model/pcaBasis", selected_only ? m.selected[d] : -1);
    if (f.exists(g + "/partface/vertexWeights")) {
      P.weights = f.read_vector(g + "/partface/vertexWeights");
      if (P.weights.size() != static_cast<Eigen::Index>(P.domain.size()))
        throw file_error(src, g + ": " + std::to_string(P.weights.size()) +
                                  " vertex weights for a domain of " + std::to_string(P.domain.size()) +
                                  " vertices");
      if (!P.weights.allFinite() || !(P.weights.array() > 0).all())
        throw file_error(src, g + ": a vertex weight is not a finite number above 0 (a damaged model file)");
    }
    if (version < 2 && P.weights.size() > 0)
      throw file_error(src, g + ": vertex weights in a version " + std::to_string(version) + " file");
    if ((P.weights.size() > 0) != (m.parts[0].weights.size() > 0))
      throw file_error(src, g + ": vertex weights on some parts only (a damaged model file)");
    if (selected_only) P.variance.conservativeResize(m.selected[d]);
    if (f.exists(g + "/modelinfo/scores")) {
      m.scores[d] = f.read_matrix(g + "/modelinfo/scores");
      if (selected_only && m.scores[d].rows() > m.selected[d])
        m.scores[d].conservativeResize(m.selected[d], Eigen::NoChange);
    }
    if (!P.mean.allFinite() || !P.basis.allFinite() || !P.variance.allFinite()) {
      throw file_error(src, g + ": the mean, basis or variance holds a NaN or Inf (a damaged model file)");
    }
    for (int v : P.domain)
      if (v < 0 || v >= n)
        throw file_error(src, g + ": domain vertex " + std::to_string(v) + " out of range");
  }
  c.blend.max_iterations = f.read_int("/partface/blend/maxIterations");
  c.blend.tolerance = f.read_scalar("/partface/blend/tolerance");
  c.blend.rotations = f.read_int("/partface/blend/rotations") != 0;
  c.selection.stop_reason = f.read_string_attr("/partface/selection", "stopReason");
  // An optional word of the selection group (absent: the value every earlier file means), parsed by `parse`.
  const auto word = [&](const char* attr, const char* what, auto parse, auto& value) {
    if (!f.has_attr("/partface/selection", attr)) return;
    const std::string w = f.read_string_attr("/partface/selection", attr);
    try {
      value = parse(w);
    } catch (const Error&) {
      throw file_error(src, std::string("unknown ") + what + " '" + w + "' (a newer partface wrote it?)");
    }
  };
  word("errorWeighting", "error weighting", parse_error_weighting, m.error_weighting);
  word("alignment", "alignment", parse_alignment, m.alignment);
  const auto counts = f.read_ints("/partface/selection/counts");
  if (counts.size() != parts::kNumParts) throw file_error(src, "selection counts must list 5 parts");
  // The counts are the parts' selected ones (stored once in memory); the file lists them twice.
  for (int d = 0; d < parts::kNumParts; ++d)
    if (counts[static_cast<std::size_t>(d)] != m.selected[d])
      throw file_error(src,
                       "selection counts disagree with part " + parts::part_names()[d] + "'s selected count");
  const Eigen::MatrixXd steps = f.read_matrix("/partface/selection/steps");
  if (steps.rows() > 0 && steps.cols() != 15) throw file_error(src, "selection steps must have 15 columns");
  for (Eigen::Index k = 0; k < steps.rows(); ++k) {
    SelectionStep s;
    s.step = static_cast<int>(steps(k, 0));
    s.part = static_cast<int>(steps(k, 1));
    s.error = steps(k, 2);
    s.train_median = steps(k, 3);
    s.validation_median = steps(k, 4);
    for (int d = 0; d < parts::kNumParts; ++d) {
      s.part_error[d] = steps(k, 5 + d);
      s.counts[d] = static_cast<int>(steps(k, 10 + d));
    }
    c.selection.steps.push_back(s);
  }
  if (f.exists("/partface/anthropometry")) {
    auto& a = c.anthropometry;
    const std::string g = "/partface/anthropometry";
    a.landmarks = measure::parse_landmarks(f.read_string_attr(g, "landmarks"), src + ":" + g + "@landmarks");
    if (a.landmarks.vertex_count != n)
      throw file_error(src, "anthropometry landmarks are for another topology");
    a.standardizer.mean = f.read_vector(g + "/mean");
    a.standardizer.sd = f.read_vector(g + "/sd");
    a.standardizer.min = f.read_vector(g + "/min");
    a.standardizer.max = f.read_vector(g + "/max");
    const auto constant = f.read_ints(g + "/constant");
    a.standardizer.constant.assign(constant.begin(), constant.end());
    a.correlation = f.read_matrix(g + "/correlation");
    const auto nm = a.standardizer.mean.size();
    if (a.standardizer.sd.size() != nm || a.correlation.rows() != nm || a.correlation.cols() != nm ||
        static_cast<Eigen::Index>(constant.size()) != nm) {
      throw file_error(src, g + ": measurement arrays disagree in size");
    }
    for (int d = 0; d < parts::kNumParts; ++d) {
      const std::string pg = g + "/" + parts::part_names()[d];
      a.parts[d].measurements = f.read_ints(pg + "/measurements");
      a.parts[d].M = f.read_matrix(pg + "/M");
      for (int mi : a.parts[d].measurements)
        if (mi < 0 || mi >= nm)
          throw file_error(src, pg + ": measurement index " + std::to_string(mi) + " out of range");
      if (a.parts[d].M.rows() != m.selected[d] ||
          a.parts[d].M.cols() != static_cast<Eigen::Index>(a.parts[d].measurements.size()) + 1) {
        throw file_error(src, pg + ": mapping matrix is not k by (|S| + 1)");
      }
      a.selection[d].selected = a.parts[d].measurements;
      a.selection[d].stop_reason = f.read_string_attr(pg, "stopReason");
      const Eigen::MatrixXd t = f.read_matrix(pg + "/trajectory");
      for (Eigen::Index k = 0; k < t.rows(); ++k) {
        a.selection[d].trajectory.push_back(
            {static_cast<int>(t(k, 0)), static_cast<int>(t(k, 1)), t(k, 2), t(k, 3), t(k, 4)});
      }
    }
  }
  return c;
}

}  // namespace partface::model

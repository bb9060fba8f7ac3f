// `import partface`: the library from Python (pybind11), numpy arrays in and out. Vertices are float64
// arrays #V by 3 (mm); polygons an int array #F by k when every polygon has k corners, else a list of
// int arrays. Errors raise partface.Error with the library's one-line message; arrays of the wrong shape
// or dtype raise ValueError.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "partface/base/error.hpp"
#include "partface/base/version.hpp"
#include "partface/blend/blender.hpp"
#include "partface/build/build.hpp"
#include "partface/build/model_tools.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/experiments/context.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/io.hpp"
#include "partface/model/model_file.hpp"
#include "partface/registration/register_scan.hpp"

namespace py = pybind11;
using namespace partface;

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A #V by 3 float64 array (any layout numpy gives, no implicit casts) as library vertices.
mesh::Vertices to_vertices(const py::handle& obj, const char* what) {
  if (!py::isinstance<py::array>(obj)) throw py::value_error(std::string(what) + ": expected a numpy array");
  const auto a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<double>()))
    throw py::value_error(std::string(what) + ": expected dtype float64, got " +
                          std::string(py::str(a.dtype())));
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(
        std::string(what) + ": expected shape (#V, 3), got " +
        std::string(py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))));
  const auto c = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  return Eigen::Map<const RowMatrix>(c.data(), c.shape(0), 3);  // one copy, row-major to the library's layout
}

// {measurement abbreviation: value} over an edit's edited measurements.
template <class F>
py::dict per_edited(const edit::EditResult& r, F value) {
  py::dict d;
  for (int e : r.edited) d[measure::measurement_table()[static_cast<std::size_t>(e)].abbr.c_str()] = value(e);
  return d;
}

py::array_t<double> to_array(const Eigen::Ref<const RowMatrix>& M) {
  py::array_t<double> a({M.rows(), M.cols()});
  std::copy(M.data(), M.data() + M.size(), a.mutable_data());
  return a;
}
py::array_t<double> vertices_array(const mesh::Vertices& V) {
  return to_array(RowMatrix(V));
}
py::array_t<double> vector_array(const Eigen::VectorXd& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

py::object polygons_object(const mesh::Polygons& F) {
  const std::size_t k = F.empty() ? 3 : F.front().size();
  bool uniform = true;
  for (const auto& f : F) uniform = uniform && f.size() == k;
  if (uniform) {
    py::array_t<int> a({static_cast<py::ssize_t>(F.size()), static_cast<py::ssize_t>(k)});
    auto w = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < F.size(); ++i)
      for (std::size_t j = 0; j < k; ++j) w(i, j) = F[i][j];
    return a;
  }
  py::list out;
  for (const auto& f : F) out.append(py::array_t<int>(f.size(), f.data()));
  return out;
}

mesh::Polygons to_polygons(const py::handle& obj) {
  mesh::Polygons F;
  if (py::isinstance<py::array>(obj)) {
    const auto a = py::reinterpret_borrow<py::array>(obj);
    if (a.ndim() != 2 || a.shape(1) < 3) throw py::value_error("F: expected shape (#F, k) with k >= 3");
    if (a.dtype().kind() != 'i' && a.dtype().kind() != 'u')
      throw py::value_error("F: expected an integer array, got " + std::string(py::str(a.dtype())));
    const auto c = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(a);
    const auto r = c.unchecked<2>();
    for (py::ssize_t i = 0; i < c.shape(0); ++i) {
      mesh::Polygon p;
      for (py::ssize_t j = 0; j < c.shape(1); ++j) p.push_back(static_cast<int>(r(i, j)));
      F.push_back(std::move(p));
    }
    return F;
  }
  for (const auto& f : obj) F.push_back(py::cast<mesh::Polygon>(f));
  return F;
}

// {"NB": 3.0} (a change in the measurement's unit) or {"NB": "52mm"} (parse_change's forms).
std::vector<mapping::MeasurementChange> to_changes(const py::dict& d) {
  std::vector<mapping::MeasurementChange> out;
  for (const auto& [k, v] : d) {
    const std::string abbr = py::cast<std::string>(k);
    if (py::isinstance<py::str>(v)) {
      out.push_back(mapping::parse_change(abbr + "=" + py::cast<std::string>(v)));
    } else {
      mapping::MeasurementChange c;
      c.measurement = measure::measurement_index(abbr);
      c.value = py::cast<double>(v);
      c.relative = true;
      out.push_back(c);
    }
  }
  return out;
}

// A built model and the editor over it (made on first use, shared by every edit).
struct Model {
  std::shared_ptr<const model::MorphableModel> file;
  std::string path;
  mutable std::shared_ptr<const edit::FaceEditor> editor_;
  mutable std::shared_ptr<const blend::Blender> blender_;
  const edit::FaceEditor& editor() const {
    if (!editor_) editor_ = std::make_shared<const edit::FaceEditor>(file);
    return *editor_;
  }
  const blend::Blender& blender() const {  // the direct solve: any eigenvector count, in double
    if (!blender_) blender_ = std::make_shared<const blend::Blender>(file->model.reference, file->model.mask);
    return *blender_;
  }
};

mapping::EditRequest make_request(const py::dict& changes, const std::string& coupling,
                                  const std::vector<std::string>& locks,
                                  const std::optional<std::string>& part, bool global) {
  mapping::EditRequest req;
  req.changes = to_changes(changes);
  req.coupling = mapping::coupling_from_name(coupling);
  for (const auto& l : locks) req.locks.push_back(measure::measurement_index(l));
  if (part) req.part = parts::part_from_name(*part);
  req.global = global;
  return req;
}

py::dict measurement_dict(const Eigen::VectorXd& values) {
  py::dict d;
  const auto& table = measure::measurement_table();
  for (std::size_t i = 0; i < table.size(); ++i)
    d[table[i].abbr.c_str()] = values(static_cast<Eigen::Index>(i));
  return d;
}

std::vector<std::string> part_list(const std::vector<int>& parts) {
  std::vector<std::string> out;
  for (int d : parts) out.push_back(parts::part_names()[d]);
  return out;
}

// The parts a default edit of the measurement moves (what it measures).
std::vector<std::string> home_parts_of(const std::string& abbr) {
  return part_list(edit::home_parts({measure::measurement_index(abbr)}));
}

// Python callables progress(stage, done, total) and note(line) as a Reporter (called from worker threads:
// the GIL is taken for each call).
Reporter python_reporter(const py::object& progress, const py::object& note = py::none()) {
  Reporter r;
  if (!progress.is_none()) {
    auto fn = std::make_shared<py::object>(progress);
    r.progress = [fn](const std::string& stage, std::size_t done, std::size_t total) {
      py::gil_scoped_acquire gil;
      (*fn)(stage, done, total);
    };
  }
  if (!note.is_none()) {
    auto fn = std::make_shared<py::object>(note);
    r.note = [fn](const std::string& line) {
      py::gil_scoped_acquire gil;
      (*fn)(line);
    };
  }
  return r;
}

baselines::Protocol protocol_from_name(const std::string& name) {
  if (name == "open") return baselines::Protocol::open_loop;
  if (name == "closed") return baselines::Protocol::closed_loop;
  throw py::value_error("protocol: open or closed, not '" + name + "'");
}

// Every comparison method (ours and the baselines) built on a model's train faces.
struct Methods {
  std::shared_ptr<const experiments::Context> context;
  std::shared_ptr<const experiments::Methods> methods;
};

}  // namespace

PYBIND11_MODULE(_partface, m) {
  m.doc() = "PartFace: part-based 3D face morphable models with anthropometric local control";
  m.attr("__version__") = partface::version();
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      error(e.what());
    }
  });

  m.def(
      "read_mesh",
      [](const std::filesystem::path& path) {
        const mesh::Mesh mm = mesh::read_mesh(path);
        return py::make_tuple(vertices_array(mm.V), polygons_object(mm.F));
      },
      py::arg("path"), "(V, F) of an OBJ, PLY or OFF file, in the file's units");
  m.def(
      "write_mesh",
      [](const std::filesystem::path& path, const py::object& V, const py::object& F) {
        mesh::write_mesh(path, {to_vertices(V, "V"), to_polygons(F)});
      },
      py::arg("path"), py::arg("V"), py::arg("F"), "Writes OBJ, PLY or OFF (by the extension), atomically");
  m.def(
      "write_field",
      [](const std::filesystem::path& path, const py::object& V, const py::object& F,
         const py::kwargs& arrays) {
        const mesh::Mesh mm{to_vertices(V, "V"), to_polygons(F)};
        std::vector<io::PointField> fields;
        std::vector<io::PointLabels> labels;
        for (const auto& [k, v] : arrays) {
          const auto a = py::array::ensure(v);
          const std::string name = py::cast<std::string>(k);
          if (!a || a.shape(0) != mm.V.rows())
            throw py::value_error(name + ": expected an array of #V = " + std::to_string(mm.V.rows()) +
                                  " rows");
          if (a.dtype().kind() == 'i' || a.dtype().kind() == 'u' || a.dtype().kind() == 'b') {
            if (a.ndim() != 1) throw py::value_error(name + ": integer labels must be one value per vertex");
            labels.push_back({name, py::cast<std::vector<int>>(a)});
          } else {
            const auto c = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
            if (c.ndim() > 2 || (c.ndim() == 2 && c.shape(1) != 1 && c.shape(1) != 3))
              throw py::value_error(name + ": expected #V values or #V by 3");
            const Eigen::Index cols = c.ndim() == 1 ? 1 : c.shape(1);
            Eigen::MatrixXd M(mm.V.rows(), cols);
            for (Eigen::Index i = 0; i < M.rows(); ++i)
              for (Eigen::Index j = 0; j < cols; ++j) M(i, j) = c.data()[i * cols + j];
            fields.push_back({name, std::move(M)});
          }
        }
        io::write_vtp(path, mm, fields, labels);
      },
      py::arg("path"), py::arg("V"), py::arg("F"),
      "A .vtp ParaView opens: each keyword a per-vertex field (float: #V or #V by 3) or labels (int: #V)");
  m.def(
      "measure",
      [](const py::object& V, const std::string& landmarks) {
        const mesh::Vertices X = to_vertices(V, "V");
        const measure::Landmarks lm = measure::read_landmarks(landmarks);
        if (X.rows() != lm.vertex_count)
          throw py::value_error("V: " + std::to_string(X.rows()) + " vertices, " + landmarks + " is for " +
                                std::to_string(lm.vertex_count));
        return measurement_dict(measure::measure_all(X, lm));
      },
      py::arg("V"), py::arg("landmarks"),
      "The 33 measurements of a face (mm) with a landmark file of its topology (JSON, `partface "
      "make-landmarks`)");
  m.def("measurement_names", [] {
    std::vector<std::string> out;
    for (const auto& d : measure::measurement_table()) out.push_back(d.abbr);
    return out;
  });
  m.def("part_names", [] { return parts::part_names(); });
  m.def("home_parts", home_parts_of, py::arg("measurement"),
        "The parts a default edit of the measurement moves (what it measures)");

  py::class_<edit::EditResult>(m, "EditResult")
      .def_property_readonly("written", [](const edit::EditResult& r) { return vertices_array(r.written); })
      .def_property_readonly("displacement",
                             [](const edit::EditResult& r) { return vector_array(r.displacement); })
      .def_property_readonly("before", [](const edit::EditResult& r) { return vertices_array(r.before); })
      .def_property_readonly("after", [](const edit::EditResult& r) { return vertices_array(r.after); })
      .def_property_readonly("requested",
                             [](const edit::EditResult& r) {
                               return per_edited(r, [&](int e) { return r.requested_change(e); });
                             })
      .def_property_readonly(
          "achieved",
          [](const edit::EditResult& r) { return per_edited(r, [&](int e) { return r.shown_change(e); }); })
      .def_property_readonly("moved_parts",
                             [](const edit::EditResult& r) { return part_list(r.moved_parts); })
      .def_property_readonly("home_parts", [](const edit::EditResult& r) { return part_list(r.home); })
      .def_property_readonly("zone",
                             [](const edit::EditResult& r) {
                               py::array_t<bool> a(static_cast<py::ssize_t>(r.zone.size()));
                               for (std::size_t i = 0; i < r.zone.size(); ++i)
                                 a.mutable_data()[i] = r.zone[i] != 0;
                               return a;
                             })
      .def_readonly("locality", &edit::EditResult::locality)
      .def_readonly("crease", &edit::EditResult::crease_deg)
      .def_readonly("max_mm", &edit::EditResult::max_mm)
      .def_readonly("max_outside_mm", &edit::EditResult::max_outside_mm)
      .def_readonly("reached", &edit::EditResult::reached)
      .def_readonly("warnings", &edit::EditResult::warnings)
      .def("__repr__", [](const edit::EditResult& r) {
        return "<EditResult moved " + std::to_string(r.moved_parts.size()) + " part(s), locality " +
               std::to_string(r.locality) + ", reached " + (r.reached ? "yes" : "no") + ">";
      });

  py::class_<Model>(m, "Model")
      .def_static(
          "load",
          [](const std::string& path) {
            Model mm;
            mm.file = std::make_shared<const model::MorphableModel>(model::load_part_model(path));
            mm.path = path;
            return mm;
          },
          py::arg("path"), "A model file written by `partface build`")
      .def(
          "save", [](const Model& mm, const std::string& path) { model::write_part_model(path, *mm.file); },
          py::arg("path"), "Writes the model file (HDF5), atomically; `partface` reads it")
      .def_property_readonly("cohort", [](const Model& mm) { return mm.file->model.cohort; })
      .def_property_readonly("reference",
                             [](const Model& mm) {
                               return py::make_tuple(vertices_array(mm.file->model.reference.V),
                                                     polygons_object(mm.file->model.reference.F));
                             })
      .def_property_readonly("labels",
                             [](const Model& mm) {
                               const auto& l = mm.file->model.mask.labels;
                               return py::array_t<int>(static_cast<py::ssize_t>(l.size()), l.data());
                             })
      .def_property_readonly(
          "alignment", [](const Model& mm) { return model::to_string(mm.file->model.alignment); },
          "What the faces' rigid alignment weighs: 'face-parts' or 'every-vertex'")
      .def_property_readonly(
          "alignment_weights",
          [](const Model& mm) {
            const Eigen::VectorXd w = model::alignment_weights(mm.file->model);
            return py::array_t<double>(static_cast<py::ssize_t>(w.size()), w.data());
          },
          "The #V weights of the Kabsch fit that puts a face in the model's frame (empty: every vertex "
          "alike)")
      .def_property_readonly(
          "pca_weighting",
          [](const Model& mm) { return model::to_string(model::pca_weighting(mm.file->model)); },
          "What the part PCAs' covariance weighs: 'area' (vertex areas) or 'vertex' (the paper's)")
      .def_property_readonly("selected",
                             [](const Model& mm) {
                               py::dict d;
                               for (int p = 0; p < parts::kNumParts; ++p)
                                 d[parts::part_names()[p].c_str()] = mm.file->model.selected[p];
                               return d;
                             })
      .def_property_readonly("eigenvectors",
                             [](const Model& mm) {
                               py::dict d;
                               for (int p = 0; p < parts::kNumParts; ++p)
                                 d[parts::part_names()[p].c_str()] = mm.file->model.parts[p].num_components();
                               return d;
                             })
      .def_property_readonly("landmarks",
                             [](const Model& mm) {
                               py::dict d;
                               for (const auto& l : mm.file->anthropometry.landmarks.items)
                                 d[l.name.c_str()] = l.vertices;  // one vertex, or a set (its centroid)
                               return d;
                             })
      .def(
          "landmark_positions",
          [](const Model& mm, const py::object& V) {
            const mesh::Vertices X = to_vertices(V, "V");
            const auto& lm = mm.file->anthropometry.landmarks;
            if (X.rows() != lm.vertex_count)
              throw py::value_error("V: " + std::to_string(X.rows()) + " vertices, the landmarks are for " +
                                    std::to_string(lm.vertex_count));
            py::dict d;
            for (const auto& l : lm.items) {
              const Eigen::Vector3d p = lm.position(X, l.name);
              d[l.name.c_str()] = vector_array(p);
            }
            return d;
          },
          py::arg("V"), "Each landmark's position on a face in the model's topology (mm)")
      .def_property_readonly(
          "measurements",
          [](const Model& mm) {
            py::dict d;
            const auto& a = mm.file->anthropometry;
            for (int p = 0; p < parts::kNumParts; ++p) {
              std::vector<std::string> names;
              if (!a.empty())
                for (int k : a.parts[p].measurements)
                  names.push_back(measure::measurement_table()[static_cast<std::size_t>(k)].abbr);
              d[parts::part_names()[p].c_str()] = names;
            }
            return d;
          })
      .def(
          "measure",
          [](const Model& mm, const py::object& V) {
            const auto& lm = mm.file->anthropometry.landmarks;
            if (lm.items.empty()) throw Error(mm.path + ": has no landmarks (built with --no-measurements)");
            const mesh::Vertices X = to_vertices(V, "V");
            if (X.rows() != mm.file->model.reference.V.rows())
              throw py::value_error("V: " + std::to_string(X.rows()) + " vertices, the model has " +
                                    std::to_string(mm.file->model.reference.V.rows()));
            return measurement_dict(measure::measure_all(X, lm));
          },
          py::arg("V"), "The 33 measurements of a face in the model's topology (mm, ratios, indices)")
      .def(
          "edit",
          [](const Model& mm, const py::object& V, const py::dict& changes, const std::string& mode,
             const std::string& coupling, const std::vector<std::string>& locks,
             const std::optional<std::string>& part, bool global) {
            const mesh::Vertices X = to_vertices(V, "V");
            const auto req = make_request(changes, coupling, locks, part, global);
            edit::EditOptions o;
            o.mode = edit::mode_from_name(mode);
            const auto& ed = mm.editor();
            py::gil_scoped_release release;
            return ed.edit(X, req, o);
          },
          py::arg("V"), py::arg("changes"), py::arg("mode") = "local", py::arg("coupling") = "dependent",
          py::arg("locks") = std::vector<std::string>{}, py::arg("part") = std::nullopt,
          py::arg("global_") = false,
          "Edits a face by measurements ({\"NB\": 3.0}: +3 mm; {\"NB\": \"52mm\"}: to 52 mm); the result's "
          "`written` is what `partface edit --out` writes")
      .def(
          "edit_many",
          [](const Model& mm, const py::object& V, const std::vector<py::dict>& requests,
             const std::string& mode, const std::string& coupling) {
            const mesh::Vertices X = to_vertices(V, "V");
            std::vector<mapping::EditRequest> reqs;
            for (const auto& r : requests) reqs.push_back(make_request(r, coupling, {}, std::nullopt, false));
            edit::EditOptions o;
            o.mode = edit::mode_from_name(mode);
            const auto& ed = mm.editor();
            py::gil_scoped_release release;
            return ed.edit_many(X, reqs, o);
          },
          py::arg("V"), py::arg("requests"), py::arg("mode") = "local", py::arg("coupling") = "dependent",
          "edit() for each request on one face (the GIL released while they run)")
      .def(
          "reconstruct",
          [](const Model& mm, const py::object& V, bool all) {
            const mesh::Vertices X = to_vertices(V, "V");
            build::Reconstruction r;
            {
              py::gil_scoped_release release;
              r = build::reconstruct(*mm.file, X, all);
            }
            py::dict d;
            d["V"] = vertices_array(r.V);
            d["error_mm"] = vector_array(r.error_mm);
            d["dge"] = r.error.dge;
            return d;
          },
          py::arg("V"), py::arg("all") = false,
          "The face projected on the model and blended (its frame kept): V, per-vertex error_mm, D_GE")
      .def(
          "part",
          [](const Model& mm, const std::string& name) {
            const auto& P = mm.file->model.parts[static_cast<int>(parts::part_from_name(name))];
            const auto n = static_cast<py::ssize_t>(P.domain.size());
            py::dict d;
            d["domain"] = py::array_t<int>(n, P.domain.data());
            d["mean"] = vertices_array(mesh::unflatten(P.mean));
            // basis[j]: eigenvector j as #domain by 3 (a k by #domain by 3 array)
            py::array_t<double> basis({static_cast<py::ssize_t>(P.basis.cols()), n, py::ssize_t{3}});
            for (Eigen::Index j = 0; j < P.basis.cols(); ++j)
              std::copy(P.basis.col(j).data(), P.basis.col(j).data() + 3 * n,
                        basis.mutable_data() + j * 3 * n);
            d["basis"] = basis;
            d["variance"] = vector_array(P.variance);
            d["weights"] = vector_array(P.weights);
            return d;
          },
          py::arg("name"),
          "One part's PCA: domain (vertex indices), mean (#domain by 3, mm), basis (k by #domain by 3, "
          "eigenvectors orthonormal in the inner product of weights), variance (k eigenvalues, mm^2), "
          "weights (#domain vertex weights, or empty: Euclidean); a face's weights are "
          "basis . (weights * (face[domain] - mean))")
      .def(
          "blend",
          [](const Model& mm, const py::dict& weights) {
            const auto& pm = mm.file->model;
            model::PartWeights b;  // a part not given: no eigenvector (its mean)
            for (const auto& [k, v] : weights) {
              const int p = static_cast<int>(parts::part_from_name(py::cast<std::string>(k)));
              const auto w = py::cast<std::vector<double>>(v);
              if (static_cast<int>(w.size()) > pm.parts[p].num_components())
                throw py::value_error(py::cast<std::string>(k) + ": " + std::to_string(w.size()) +
                                      " weights, the part has " +
                                      std::to_string(pm.parts[p].num_components()) + " eigenvectors");
              b[p] = Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(w.size()));
            }
            const auto& blender = mm.blender();
            blend::BlendResult r;
            {
              py::gil_scoped_release release;
              r = blender.blend(model::part_positions(pm, b), mm.file->blend);
            }
            return vertices_array(r.V);
          },
          py::arg("weights"),
          "The blended face (Eq. 1 and 5, the model's frame) for part weights {part: [b_0, b_1, ...]} (a "
          "part "
          "not given: its mean; weights in mm along the unit eigenvectors; the direct solve, in double)")
      .def("home_part", [](const Model&, const std::string& abbr) { return home_parts_of(abbr); });

  m.def(
      "build",
      [](const std::vector<py::object>& train, const std::vector<py::object>& validation, const py::object& F,
         const std::string& mask, const std::optional<std::string>& landmarks, double threshold,
         std::uint64_t seed, const std::string& dge, const std::optional<std::string>& align,
         const std::optional<std::string>& pca, int threads, const std::string& cohort,
         const py::object& progress, const py::object& note) {
        model::CohortFaces faces;
        faces.cohort = cohort;
        for (const auto& V : train) faces.train.push_back(to_vertices(V, "train face"));
        for (const auto& V : validation) faces.validation.push_back(to_vertices(V, "validation face"));
        if (faces.train.empty()) throw py::value_error("train: no faces");
        const mesh::Mesh reference{faces.train.front(), to_polygons(F)};
        const parts::PartMask part_mask = parts::read_mask(mask, reference);
        std::optional<measure::Landmarks> lm;
        if (landmarks) lm = measure::read_landmarks(*landmarks);
        build::BuildOptions o;
        o.selection.threshold_mm = threshold;
        o.selection.seed = seed;
        o.selection.threads = threads;
        o.landmarks = lm ? &*lm : nullptr;
        o.error_weighting = model::parse_error_weighting(dge);
        if (align) o.alignment = model::parse_alignment(*align);
        if (pca) o.pca_weighting = model::parse_error_weighting(*pca);
        o.keep_aligned = false;
        o.report = python_reporter(progress, note);
        Model out;
        {
          py::gil_scoped_release release;
          auto r = build::build_part_model(std::move(faces), reference.F, part_mask, o);
          out.file = std::make_shared<const model::MorphableModel>(std::move(r.file));
        }
        out.path = "(built in Python)";
        return out;
      },
      py::arg("train"), py::arg("validation"), py::arg("F"), py::arg("mask"),
      py::arg("landmarks") = std::nullopt, py::arg("threshold") = 1.0, py::arg("seed") = 1,
      py::arg("dge") = "area", py::arg("align") = std::nullopt, py::arg("pca") = std::nullopt,
      py::arg("threads") = 2, py::arg("cohort") = "faces", py::arg("progress") = py::none(),
      py::arg("note") = py::none(),
      "A part-based model from faces in one topology (mm, #V by 3 each; at least 2 train and 1 validation): "
      "Procrustes, per-part PCA, eigenvector selection, and with landmarks the measurement selection and "
      "mapping, as `partface build`; dge 'area' or 'vertex', align 'face-parts' or 'every-vertex' and pca "
      "'area' or 'vertex' as its flags (None: as dge); progress(stage, done, total) and note(line) follow "
      "it");

  m.def(
      "register",
      [](const Model& mm, const py::object& V, const py::object& F, const py::object& progress) {
        const mesh::Mesh scan{to_vertices(V, "scan V"), to_polygons(F)};
        const auto& lm = mm.file->anthropometry.landmarks;
        registration::RegisterResult r;
        {
          py::gil_scoped_release release;
          r = registration::register_scan(mm.file->model, lm.items.empty() ? nullptr : &lm, scan, {},
                                          python_reporter(progress));
        }
        py::dict d;
        d["V"] = vertices_array(r.V);
        d["pose"] = to_array(RowMatrix(r.pose));
        d["distance_mm"] = vector_array(r.distance);
        d["median_mm"] = r.median_mm;
        d["p95_mm"] = r.p95_mm;
        d["matched_share"] = r.matched_share;
        d["refusal"] = r.refusal;
        d["warnings"] = r.warnings;
        return d;
      },
      py::arg("model"), py::arg("V"), py::arg("F"), py::arg("progress") = py::none(),
      "A raw scan (any topology and pose, mm) brought to the model's template, as `partface register`: V "
      "(the "
      "template's topology in the scan's frame), pose (model -> scan, 4x4), distance_mm, median_mm, p95_mm, "
      "matched_share, refusal (empty when it passes the quality gate), warnings");

  // For the benchmark (tests/bench/bench_python_edit.py): the same edit as Model.edit, `repeats` times in
  // C++, each call's seconds, so the cost of the Python boundary is the difference.
  m.def(
      "_edit_seconds_in_cpp",
      [](const Model& mm, const py::object& V, const py::dict& changes, int repeats) {
        const mesh::Vertices X = to_vertices(V, "V");
        const auto req = make_request(changes, "dependent", {}, std::nullopt, false);
        const auto& ed = mm.editor();
        std::vector<double> seconds;
        py::gil_scoped_release release;
        for (int i = 0; i < repeats; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          const edit::EditResult r = ed.edit(X, req, {});
          seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
          if (!r.reached) throw Error("benchmark edit did not reach its target");
        }
        return seconds;
      },
      py::arg("model"), py::arg("V"), py::arg("changes"), py::arg("repeats"));

  py::class_<Methods>(m, "Methods")
      .def(py::init([](const std::string& model, const std::string& manifest,
                       const std::vector<std::string>& names, int clusters, const py::object& progress) {
             Methods out;
             const Reporter report = python_reporter(progress);
             experiments::MethodOptions o;
             o.report = report;
             o.clustering.clusters = clusters;
             for (const auto& n : names) (void)experiments::parse_methods(n);  // unknown names fail first
             py::gil_scoped_release release;
             out.context = std::make_shared<const experiments::Context>(
                 experiments::load_context(model, manifest, report));
             out.methods = std::make_shared<const experiments::Methods>(
                 experiments::build_methods(*out.context, names, o));
             return out;
           }),
           py::arg("model"), py::arg("manifest"), py::arg("methods") = experiments::method_names(),
           py::arg("clusters") = 12, py::arg("progress") = py::none(),
           "The comparison methods (ours-local, ours-global, ours-paper-local, ours-paper-global, global, "
           "splocs-local, splocs-local-refit, splocs-global, cpca) built on the model's train faces (the "
           "manifest "
           "it was built from); progress(stage, done, total) follows the long steps")
      .def_property_readonly("names",
                             [](const Methods& mm) {
                               std::vector<std::string> out;
                               for (const auto& x : mm.methods->models) out.push_back(x->name());
                               return out;
                             })
      .def_property_readonly("train_faces",
                             [](const Methods& mm) {
                               py::list out;
                               for (const auto& V : mm.context->data.train) out.append(vertices_array(V));
                               return out;
                             })
      .def_property_readonly("validation_faces",
                             [](const Methods& mm) {
                               py::list out;
                               for (const auto& V : mm.context->data.validation)
                                 out.append(vertices_array(V));
                               return out;
                             })
      .def(
          "edit",
          [](const Methods& mm, const std::string& method, const py::object& V, const py::dict& changes,
             const std::string& protocol, const std::string& coupling) {
            const auto& file = mm.context->file();
            const auto& a = file.anthropometry;
            const mesh::Vertices X = to_vertices(V, "V");
            if (X.rows() != file.model.reference.V.rows())
              throw py::value_error("V: " + std::to_string(X.rows()) + " vertices, the model has " +
                                    std::to_string(file.model.reference.V.rows()));
            const auto req = make_request(changes, coupling, {}, std::nullopt, false);
            const auto p = protocol_from_name(protocol);
            const auto& model = mm.methods->get(method);
            baselines::FaceEdit e;
            std::vector<char> zone;
            {
              py::gil_scoped_release release;
              const mesh::Vertices aligned = mesh::apply(mesh::kabsch(X, file.model.reference.V), X);
              const auto goal = baselines::make_goal(a, measure::measure_all(aligned, a.landmarks), req);
              e = model.edit_face(aligned, goal, p);
              zone = baselines::target_zone(file, goal.edited);
            }
            const Eigen::VectorXd disp = e.displacement();
            const Eigen::VectorXd f0 = measure::measure_all(e.before, a.landmarks);
            const Eigen::VectorXd f1 = measure::measure_all(e.after, a.landmarks);
            py::dict achieved;
            for (const auto& c : req.changes)
              achieved[measure::measurement_table()[static_cast<std::size_t>(c.measurement)].abbr.c_str()] =
                  f1(c.measurement) - f0(c.measurement);
            py::dict d;
            d["before"] = vertices_array(e.before);
            d["after"] = vertices_array(e.after);
            d["displacement"] = vector_array(disp);
            d["locality"] = baselines::locality_score(disp, zone);
            d["achieved"] = achieved;
            d["converged"] = e.converged;
            return d;
          },
          py::arg("method"), py::arg("V"), py::arg("changes"), py::arg("protocol") = "open",
          py::arg("coupling") = "dependent",
          "One method's edit of a face (aligned to the model first; before and after in the model's frame): "
          "before, after, displacement (#V, mm), locality (the share of it outside the home parts and their "
          "rings), achieved (per edited measurement), converged")
      .def(
          "random_edits",
          [](const Methods& mm, int count, std::uint64_t seed, const std::string& protocol,
             const std::vector<std::string>& methods, const std::string& coupling, int threads,
             const py::object& progress) {
            experiments::RandomEditOptions o;
            o.count = count;
            o.seed = seed;
            o.protocol = protocol_from_name(protocol);
            o.methods = methods;
            o.coupling = mapping::coupling_from_name(coupling);
            o.threads = threads;
            o.report = python_reporter(progress);
            experiments::RandomEditsResult r;
            {
              py::gil_scoped_release release;
              r = experiments::random_edits(*mm.context, *mm.methods, o);
            }
            py::list rows;
            const auto& table = measure::measurement_table();
            for (const auto& row : r.rows)
              for (std::size_t k = 0; k < r.methods.size(); ++k) {
                py::dict d;
                d["method"] = r.methods[k];
                d["face"] = row.face;
                d["measurement"] = table[static_cast<std::size_t>(row.measurement)].abbr;
                d["target"] = row.target;
                d["start"] = row.start[k];
                d["achieved"] = row.achieved[k];
                d["share_outside"] = row.share_outside[k];
                d["max_outside_mm"] = row.max_outside_mm[k];
                d["crease_deg"] = row.crease_deg[k];
                d["max_mm"] = row.max_mm[k];
                rows.append(d);
              }
            py::dict out;
            out["rows"] = rows;
            out["csv"] = experiments::random_edits_csv(r);
            out["summary_csv"] = experiments::random_edits_summary_csv(r);
            return out;
          },
          py::arg("count") = 1000, py::arg("seed") = 1, py::arg("protocol") = "open",
          py::arg("methods") = std::vector<std::string>{}, py::arg("coupling") = "dependent",
          py::arg("threads") = 2, py::arg("progress") = py::none(),
          "Fig. 15's random edits (the report's, the same seed the same edits): rows (one per edit and "
          "method), "
          "csv and summary_csv as `partface experiment random-edits` writes them");
}

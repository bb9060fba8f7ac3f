// `import partface`: the library from Python (pybind11), numpy arrays in and out. Vertices are float64
// arrays #V by 3 (mm); polygons an int array #F by k when every polygon has k corners, else a list of
// int arrays. Errors raise partface.Error with the library's one-line message; arrays of the wrong shape
// or dtype raise ValueError.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <memory>
#include <string>
#include <vector>

#include "partface/base/error.hpp"
#include "partface/base/version.hpp"
#include "partface/build/model_file.hpp"
#include "partface/build/model_tools.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/io.hpp"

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
  mesh::Vertices V(c.shape(0), 3);
  const auto r = c.unchecked<2>();
  for (py::ssize_t i = 0; i < c.shape(0); ++i)
    for (int k = 0; k < 3; ++k) V(i, k) = r(i, k);
  return V;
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
  std::shared_ptr<const build::BuiltModel> file;
  std::string path;
  mutable std::shared_ptr<const edit::FaceEditor> editor_;
  const edit::FaceEditor& editor() const {
    if (!editor_) editor_ = std::make_shared<const edit::FaceEditor>(file);
    return *editor_;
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
  m.def("measurement_names", [] {
    std::vector<std::string> out;
    for (const auto& d : measure::measurement_table()) out.push_back(d.abbr);
    return out;
  });
  m.def("part_names", [] { return parts::part_names(); });
  m.def(
      "home_parts",
      [](const std::string& abbr) { return part_list(edit::home_parts({measure::measurement_index(abbr)})); },
      py::arg("measurement"), "The parts a default edit of the measurement moves (what it measures)");

  py::class_<edit::EditResult>(m, "EditResult")
      .def_property_readonly("written", [](const edit::EditResult& r) { return vertices_array(r.written); })
      .def_property_readonly("displacement",
                             [](const edit::EditResult& r) { return vector_array(r.displacement); })
      .def_property_readonly("before", [](const edit::EditResult& r) { return vertices_array(r.before); })
      .def_property_readonly("after", [](const edit::EditResult& r) { return vertices_array(r.after); })
      .def_property_readonly("requested",
                             [](const edit::EditResult& r) {
                               py::dict d;
                               for (int e : r.edited)
                                 d[measure::measurement_table()[static_cast<std::size_t>(e)].abbr.c_str()] =
                                     r.requested_change(e);
                               return d;
                             })
      .def_property_readonly("achieved",
                             [](const edit::EditResult& r) {
                               py::dict d;
                               for (int e : r.edited)
                                 d[measure::measurement_table()[static_cast<std::size_t>(e)].abbr.c_str()] =
                                     r.shown_change(e);
                               return d;
                             })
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
            mm.file = std::make_shared<const build::BuiltModel>(build::load_part_model(path));
            mm.path = path;
            return mm;
          },
          py::arg("path"), "A model file written by `partface build`")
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
      .def("home_part", [](const Model&, const std::string& abbr) {
        return part_list(edit::home_parts({measure::measurement_index(abbr)}));
      });
}

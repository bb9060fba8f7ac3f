// partface register: a raw scan (any topology, pose and unit, holes, a cut neck) brought to the model's
// template topology (registration/register_scan.hpp).
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "partface/annotate/from_files.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/vtp.hpp"
#include "partface/mesh/io.hpp"
#include "partface/model/model_file.hpp"
#include "partface/registration/register_scan.hpp"

namespace partface::app {
namespace {

namespace fs = std::filesystem;

// More than this many scan vertices: decimate first (the closest-point tree and the scan's copies would
// take several GB; a face needs a few hundred thousand at most).
constexpr int kMaxScanVertices = 5'000'000;

struct RegisterArgs {
  std::string model, scan, out, landmarks, frame = "scan", field, unit = "auto";
  bool accept_poor = false, no_model_fit = false, part_prior = false, quiet = false;
};

int run_register(const RegisterArgs& a) {
  partface::refuse_overwriting_inputs({{"model", a.model}, {"--scan", a.scan}, {"--landmarks", a.landmarks}},
                                      {{"--out", a.out}, {"--field", a.field}});
  if (a.frame != "scan" && a.frame != "model")
    throw Error("register: --frame must be scan or model, not '" + a.frame + "'");
  const model::MorphableModel built = model::load_part_model(a.model);
  const auto& m = built.model;
  double scale = 1.0;  // mm per scan unit
  const mesh::Mesh scan = read_mesh_mm(a.scan, a.unit, &scale);
  if (scan.num_vertices() > kMaxScanVertices)
    throw file_error(a.scan, format("%d vertices, more than the %d registration takes: decimate it first "
                                    "(a face needs a few hundred thousand)",
                                    scan.num_vertices(), kMaxScanVertices));
  registration::RegisterOptions o;
  o.model_fit = !a.no_model_fit;
  o.fit.joint_prior = !a.part_prior;
  if (!a.landmarks.empty())
    for (const auto& [name, p] : annotate::read_landmark_points(a.landmarks, scale))
      o.landmarks.push_back({name, p.transpose()});
  const registration::RegisterResult r =
      register_or_refuse(built, scan, a.scan, o, a.accept_poor, "writes it", terminal_reporter(a.quiet));
  std::printf("scan: %d vertices, %zu polygons, unit %s (%g mm per unit)\n", scan.num_vertices(),
              scan.F.size(),
              scale == 1.0      ? "mm"
              : scale == 10.0   ? "cm"
              : scale == 1000.0 ? "m"
                                : "given",
              scale);
  // The model fit's distance is the one the gate reads (the non-rigid step's soft end lands on the scan).
  const std::string fit_figures =
      o.model_fit ? format(
                        " (surface distance median %.3f mm, 95th percentile %.3f mm, at most %.2f; "
                        "%.2f sd per eigenvector from the mean)",
                        r.model_fit_median_mm, r.model_fit_p95_mm, o.max_p95_mm, r.shape_sd)
                  : "";
  std::printf("start: %s; model fit: %s%s\n",
              o.landmarks.empty() ? "automatic (rotations tried, coarse rigid ICP)" : "landmarks",
              !o.model_fit        ? "none (--no-model-fit)"
              : o.fit.joint_prior ? "part model, pose, the parts' joint weights then each part's"
                                  : "part model, pose and per-part weights (--part-prior)",
              fit_figures.c_str());
  std::printf(
      "registered: surface distance median %.3f mm, 95th percentile %.3f mm over the matched face "
      "region (the non-rigid step's soft end lands them on the scan); %.1f%% of the face region matched\n",
      r.median_mm, r.p95_mm, 100 * r.matched_share);
  for (const auto& [name, d] : r.landmark_mm)
    std::printf("landmark %-6s %.2f mm from the given point\n", name.c_str(), d);
  std::printf("time: start %.2f s, model fit %.2f s, non-rigid ICP %.2f s\n", r.start_s, r.fit_s, r.nicp_s);
  if (!r.refusal.empty())
    std::fprintf(stderr, "partface: warning: %s: poor registration written (--accept-poor): %s\n",
                 a.scan.c_str(), r.refusal.c_str());

  // The scan's frame and unit (it overlays the scan), or the model's frame in mm.
  mesh::Vertices V = r.V / scale;
  if (a.frame == "model") V = registration::inverse_rigid_transform(r.pose, r.V);
  const mesh::Mesh out{V, m.reference.F};
  mesh::write_mesh(a.out, out);
  if (!a.field.empty()) {
    std::vector<int> matched(r.matched.begin(), r.matched.end()), face(r.face.begin(), r.face.end());
    io::write_vtp(a.field, out, {{"residual_mm", r.distance}}, {{"matched", matched}, {"face_region", face}});
  }
  std::printf("wrote %s (%s frame%s)%s%s\n", a.out.c_str(), a.frame.c_str(),
              a.frame == "model" ? ", mm" : ", the scan's unit", a.field.empty() ? "" : " and ",
              a.field.c_str());
  return 0;
}

}  // namespace

void add_register_commands(CLI::App& app) {
  auto a = std::make_shared<RegisterArgs>();
  auto* c = app.add_subcommand("register",
                               "Register a raw scan (any topology, pose and unit) to the model's template");
  c->add_option("model", a->model, "Model file (its template, mask and landmarks)")->required();
  c->add_option("--scan", a->scan, "Raw scan mesh (OBJ, PLY, OFF)")->required();
  c->add_option("--out", a->out, "Registered face: the template's topology (OBJ or PLY)")->required();
  c->add_option("--landmarks", a->landmarks,
                "Landmark points on the scan (CSV name,x,y,z in the scan's frame and unit; at least 5 of "
                "the 44): a landmark start and a landmark term (default: the automatic start)");
  c->add_option("--frame", a->frame,
                "Frame of the output: scan (the scan's frame and unit: it overlays the scan) or model "
                "(the model's frame, mm)")
      ->capture_default_str();
  c->add_option("--field", a->field, "Per-vertex residual (mm) and matched / face-region labels (.vtp)");
  c->add_option("--unit", a->unit, "Unit of the scan: mm, cm, m or auto")->capture_default_str();
  c->add_flag("--accept-poor", a->accept_poor,
              "Write a registration that fails the quality gate (under 70% of the face matched, or a 95th "
              "percentile over 2 mm) instead of exit 1");
  c->add_flag("--no-model-fit", a->no_model_fit,
              "Non-rigid ICP from the rigid start of the mean (holes follow a membrane, not the prior)");
  c->add_flag("--part-prior", a->part_prior,
              "The model fit with each part's own prior only (the parts independent), not the parts' joint "
              "prior over the model's train faces first");
  c->add_flag("--quiet,-q", a->quiet, "No progress output");
  c->callback([a] { run_register(*a); });
}

}  // namespace partface::app

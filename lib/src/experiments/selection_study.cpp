#include "partface/experiments/selection_study.hpp"

#include <sstream>

#include "partface/base/error.hpp"
#include "partface/base/random.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/measurements.hpp"

namespace partface::experiments {

Eigen::MatrixXd measure_faces_with_landmark_noise(const std::vector<mesh::Vertices>& faces,
                                                  const measure::Landmarks& lm, double sigma,
                                                  std::uint64_t seed) {
  if (!(sigma >= 0)) throw Error("landmark noise: sigma must be >= 0 mm");
  SplitMix64 rng(seed);
  NormalDeviates normal(rng);
  const auto nl = static_cast<Eigen::Index>(lm.items.size());
  Eigen::MatrixXd F(static_cast<Eigen::Index>(measure::measurement_table().size()),
                    static_cast<Eigen::Index>(faces.size()));
  Eigen::MatrixX3d offsets(nl, 3);
  for (std::size_t i = 0; i < faces.size(); ++i) {
    for (Eigen::Index l = 0; l < nl; ++l)
      for (int a = 0; a < 3; ++a) offsets(l, a) = sigma * normal();
    F.col(static_cast<Eigen::Index>(i)) = measure::measure_all(faces[i], lm, offsets);
  }
  return F;
}

namespace {

double validation_mean(const select::PartPredictionData& d, const std::vector<int>& set) {
  const auto e = select::prediction_errors(d, set);
  const Eigen::Index nt = d.Z_train.cols(), nv = d.Z_validation.cols();
  double s = 0;
  for (Eigen::Index i = nt; i < nt + nv; ++i) s += e[static_cast<std::size_t>(i)];
  return nv > 0 ? s / static_cast<double>(nv) : 0.0;
}

}  // namespace

std::vector<SelectionVariant> selection_study(const Context& c, const SelectionStudyOptions& o) {
  const auto& file = c.file();
  const auto& lm = file.anthropometry.landmarks;
  if (file.anthropometry.empty()) throw Error("selection study: the model has no anthropometry");
  if (c.data.validation.empty()) throw Error("selection study: the cohort has no validation faces");
  struct Spec {
    std::string name;
    int folds;
    double sigma;
  };
  const std::vector<Spec> specs = {{"in-sample", 0, 0.0},
                                   {"held-out", o.folds, 0.0},
                                   {"held-out-landmark-noise", o.folds, o.landmark_sigma}};
  std::vector<SelectionVariant> out;
  Progress p(o.report, "selection study", specs.size() * parts::kNumParts);
  for (const auto& spec : specs) {
    SelectionVariant v;
    v.name = spec.name;
    v.folds = spec.folds;
    v.landmark_sigma = spec.sigma;
    Eigen::MatrixXd Ft = c.F_train, Fv = c.F_validation;
    if (spec.sigma > 0) {
      // Train and validation faces from separate streams of the one seed.
      Ft = measure_faces_with_landmark_noise(c.data.train, lm, spec.sigma, o.seed);
      Fv = measure_faces_with_landmark_noise(c.data.validation, lm, spec.sigma, o.seed + 1);
    }
    const auto standardizer = regression::fit_standardizer(Ft);
    for (int d = 0; d < parts::kNumParts; ++d) {
      const auto data = mapping::prediction_data(file.model, d, c.data, standardizer, Ft, Fv);
      select::MeasurementSelectionOptions so;
      so.threads = o.threads;
      so.folds = spec.folds;
      so.seed = o.seed;
      // In-sample on the clean measurements is the build's own selection when it ran one.
      const auto& built = file.anthropometry.selection[d];
      const bool reuse = spec.folds == 0 && spec.sigma == 0 && !built.trajectory.empty();
      v.selection[d] = reuse ? built : select::select_measurements(data, so);
      std::vector<int> all;
      for (int m = 0; m < static_cast<int>(Ft.rows()); ++m)
        if (!standardizer.constant[static_cast<std::size_t>(m)]) all.push_back(m);
      v.validation_selected[d] = validation_mean(data, v.selection[d].selected);
      v.validation_all[d] = validation_mean(data, all);
      p.step();
    }
    out.push_back(std::move(v));
  }
  p.done();
  return out;
}

std::string selection_study_csv(const std::vector<SelectionVariant>& variants) {
  std::ostringstream o;
  o << "variant,part,count,stop_reason,validation_selected_mm,validation_all_mm,measurements\n";
  for (const auto& v : variants)
    for (int d = 0; d < parts::kNumParts; ++d) {
      const auto& s = v.selection[d];
      std::string names;
      for (int m : s.selected)
        names += (names.empty() ? "" : " ") + measure::measurement_table()[static_cast<std::size_t>(m)].abbr;
      o << v.name << "," << parts::part_names()[d] << "," << s.selected.size() << "," << s.stop_reason << ","
        << format("%.6f", v.validation_selected[d]) << "," << format("%.6f", v.validation_all[d]) << ","
        << names << "\n";
    }
  return o.str();
}

std::string selection_study_curves_csv(const std::vector<SelectionVariant>& variants) {
  std::ostringstream o;
  o << "variant,part,step,measurement,mean_dge_mm,dni,quality\n";
  for (const auto& v : variants)
    for (int d = 0; d < parts::kNumParts; ++d)
      for (const auto& st : v.selection[d].trajectory)
        o << v.name << "," << parts::part_names()[d] << "," << st.step << ","
          << (st.measurement < 0
                  ? std::string("start")
                  : measure::measurement_table()[static_cast<std::size_t>(st.measurement)].abbr)
          << "," << format("%.6f", st.mean_dge) << "," << format("%.6f", st.dni) << ","
          << format("%.6f", st.quality) << "\n";
  return o.str();
}

}  // namespace partface::experiments

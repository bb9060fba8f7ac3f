#include "partface/experiments/tables.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

#include "partface/base/progress.hpp"
#include "partface/base/random.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/model/geometric_error.hpp"

namespace partface::experiments {

std::string selection_csv(const model::SelectionRecord& s) {
  std::ostringstream o;
  o << "step,part,error_mm,train_median_mm,validation_median_mm";
  for (const auto& n : parts::part_names()) o << "," << n << "_error_mm";
  for (const auto& n : parts::part_names()) o << "," << n << "_eigenvectors";
  o << "\n";
  for (const auto& st : s.steps) {
    o << st.step << "," << (st.part < 0 ? "start" : parts::part_names()[st.part]) << ","
      << format("%.6f", st.error) << "," << format("%.6f", st.train_median) << ","
      << format("%.6f", st.validation_median);
    for (double e : st.part_error) o << "," << format("%.6f", e);
    for (int c : st.counts) o << "," << c;
    o << "\n";
  }
  return o.str();
}

std::string table3_csv(const mapping::AnthropometricModel& a) {
  std::ostringstream o;
  o << "part,count,measurements\n";
  for (int d = 0; d < parts::kNumParts; ++d) {
    std::vector<std::string> names;
    for (int m : a.parts[d].measurements)
      names.push_back(measure::measurement_table()[static_cast<std::size_t>(m)].abbr);
    std::sort(names.begin(), names.end());
    o << parts::part_names()[d] << "," << names.size() << ",\"";
    for (std::size_t k = 0; k < names.size(); ++k) o << (k ? " " : "") << names[k];
    o << "\"\n";
  }
  return o.str();
}

std::string table3_markdown(const mapping::AnthropometricModel& a, const std::string& cohort) {
  std::ostringstream o;
  o << "Table 3 (" << cohort
    << "): selected measurements per part\n\n| part | # | selected measures |\n|---|---|---|\n";
  for (int d = 0; d < parts::kNumParts; ++d) {
    std::vector<std::string> names;
    for (int m : a.parts[d].measurements)
      names.push_back(measure::measurement_table()[static_cast<std::size_t>(m)].abbr);
    std::sort(names.begin(), names.end());
    o << "| " << parts::part_names()[d] << " | " << names.size() << " | ";
    for (std::size_t k = 0; k < names.size(); ++k) o << (k ? ", " : "") << names[k];
    o << " |\n";
  }
  return o.str();
}

std::string measurement_trajectory_csv(const mapping::AnthropometricModel& a) {
  std::ostringstream o;
  o << "part,step,measurement,mean_dge_mm,dni,quality\n";
  for (int d = 0; d < parts::kNumParts; ++d)
    for (const auto& s : a.selection[d].trajectory)
      o << parts::part_names()[d] << "," << s.step << ","
        << (s.measurement < 0 ? std::string("start")
                              : measure::measurement_table()[static_cast<std::size_t>(s.measurement)].abbr)
        << "," << format("%.6f", s.mean_dge) << "," << format("%.4f", s.dni) << ","
        << format("%.4f", s.quality) << "\n";
  return o.str();
}

std::string table1_csv(const std::array<int, parts::kNumParts>& counts) {
  std::ostringstream table;
  table << "part,eigenvectors\n";
  for (int d = 0; d < parts::kNumParts; ++d) table << parts::part_names()[d] << "," << counts[d] << "\n";
  return table.str();
}

std::vector<BlendTrace> blend_convergence(const model::MorphableModel& f, int meshes, int iterations,
                                          std::uint64_t seed) {
  const auto& m = f.model;
  const blend::Blender blender(m.reference, m.mask);
  SplitMix64 rng(seed);
  std::vector<BlendTrace> traces;
  const Eigen::VectorXd weights = model::error_weights(m);
  for (int k = 0; k < meshes; ++k) {
    model::PartWeights b;
    for (int d = 0; d < parts::kNumParts; ++d) {
      const int kd = m.parts[d].num_components();
      b[d] = Eigen::VectorXd::Zero(std::min(kd, 10));
      if (kd == 0) continue;
      const int j = static_cast<int>(rng.next() % static_cast<std::uint64_t>(b[d].size()));
      b[d](j) = (4.0 * rng.uniform01() - 2.0) * std::sqrt(m.parts[d].variance(j));
    }
    const auto X = model::part_positions(m, b);
    mesh::Vertices truth = X[static_cast<int>(parts::Part::mask)];
    for (int v = 0; v < m.reference.num_vertices(); ++v) truth.row(v) = X[m.mask.labels[v]].row(v);
    blend::BlendOptions opt;
    opt.max_iterations = iterations;
    opt.tolerance = -1.0;  // run every iteration to draw the curve; the stop rule is recorded
    BlendTrace t;
    const auto r = blender.blend(X, opt, [&](int, const mesh::Vertices& V) {
      t.dge_mm.push_back(model::geometric_error(V, truth, m.mask, weights).dge);
    });
    for (std::size_t it = 0; it < r.iterations.size(); ++it) {
      t.rotation_change.push_back(r.iterations[it].rotation_change);
      if (t.stop_iteration < 0 && r.iterations[it].rotation_change < f.blend.tolerance)
        t.stop_iteration = static_cast<int>(it);
    }
    traces.push_back(std::move(t));
  }
  return traces;
}

std::string blend_convergence_csv(const std::vector<BlendTrace>& traces) {
  std::ostringstream o;
  o << "mesh,iteration,rotation_change,dge_mm,stop_rule\n";
  for (std::size_t k = 0; k < traces.size(); ++k) {
    const auto& t = traces[k];
    for (std::size_t it = 0; it < t.rotation_change.size(); ++it)
      o << k + 1 << "," << it + 1 << "," << format("%.6g", t.rotation_change[it]) << ","
        << format("%.6f", t.dge_mm[it]) << "," << (static_cast<int>(it) == t.stop_iteration ? 1 : 0) << "\n";
  }
  return o.str();
}

std::vector<std::pair<std::string, std::optional<std::string>>> model_tables(
    const model::MorphableModel& file, const std::string& cohort) {
  const auto& sel = file.selection;
  const auto& anth = file.anthropometry;
  std::vector<std::pair<std::string, std::optional<std::string>>> out;
  const auto table = [&](const char* suffix, bool written, const std::function<std::string()>& text) {
    out.emplace_back(suffix, written ? std::optional<std::string>(text()) : std::nullopt);
  };
  table(".table1.csv", true, [&] { return table1_csv(file.model.selected); });
  table(".selection.csv", !sel.steps.empty(), [&] { return selection_csv(sel); });
  table(".table3.csv", !anth.empty(), [&] { return table3_csv(anth); });
  table(".table3.md", !anth.empty(), [&] { return table3_markdown(anth, cohort); });
  table(".measurement_selection.csv", !anth.empty(), [&] { return measurement_trajectory_csv(anth); });
  return out;
}

std::string build_summary(const build::BuildResult& r, const std::string& cohort, std::size_t train,
                          std::size_t validation, const std::string& out) {
  std::string s;
  const auto line = [&](const char* f, auto... args) {
    char buf[1024];
    std::snprintf(buf, sizeof buf, f, args...);
    s += buf;
  };
  const auto& sel = r.file.selection;
  const auto& anth = r.file.anthropometry;
  const auto& m = r.file.model;
  if (!anth.empty()) {
    line("  Table 3 (measurements per part):");
    for (int d = 0; d < parts::kNumParts; ++d)
      line(" %s %zu", parts::part_names()[d].c_str(), anth.parts[d].measurements.size());
    line("\n");
  }
  line("cohort %s: %zu train, %zu validation faces -> %s\n", cohort.c_str(), train, validation, out.c_str());
  if (m.mask.transition_mm <= 0)
    line("  transition zone: three rings, %.2f mm wide on the mean face\n",
         parts::transition_width_mm(m.mask, m.reference));
  line("  Table 1 (eigenvectors per part):");
  for (int d = 0; d < parts::kNumParts; ++d)
    line(" %s %d", parts::part_names()[d].c_str(), r.file.model.selected[d]);
  line("\n");
  if (sel.steps.size() > 1) {
    const auto& s0 = sel.steps.front();
    const auto& s1 = sel.steps.back();
    line(
        "  global error %.3f mm at 0 eigenvectors -> %.3f mm after %d steps (%s); medians train %.3f, "
        "validation %.3f mm\n",
        s0.error, s1.error, s1.step, sel.stop_reason.c_str(), s1.train_median, s1.validation_median);
  }
  line("  time:");
  for (const auto& [name, seconds] : r.stage_seconds) line(" %s %.2f s;", name.c_str(), seconds);
  line("\n");
  return s;
}

}  // namespace partface::experiments

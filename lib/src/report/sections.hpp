#pragma once
// The report's stages (report.cpp runs them): each writes its tables under the report folder, asks for its
// charts and figures through the Drawing, and writes its section into `page`; the work that draws nothing
// (the *_run, selection_variants, mean_locality, every_eigenvector_edits) returns data for a stage to show.
#include <algorithm>
#include <filesystem>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/baselines/splocs.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/experiments/selection_study.hpp"
#include "partface/io/manifest.hpp"
#include "partface/report/page.hpp"
#include "partface/report/report.hpp"

namespace partface::report::detail {

namespace fs = std::filesystem;

// The sections --skip can leave out, by heading (the section, or its "Not run" line, carries it).
constexpr const char* kHeldOutHeading = "Table 3 held out, and with landmark noise";
constexpr const char* kBudgetHeading = "Fig. 15 at one coefficient budget";

inline bool skipped(const ReportOptions& a, const std::string& work) {
  return std::find(a.skip.begin(), a.skip.end(), work) != a.skip.end();
}

inline std::string num(double v, int digits = 2) {
  return partface::format("%.*f", digits, v);
}

struct BudgetRun {
  experiments::Methods methods;
  experiments::RandomEditsResult edits;
};

struct Findings {
  std::vector<experiments::SelectionVariant> variants;
  experiments::MeasurementExperiment measurements;
  experiments::RandomEditsResult random, budget;
  std::optional<experiments::NoseHeightResult> nose;
  int cpca_coefficients = 0;
};

struct ReportFaces {
  io::Manifest manifest;
  std::vector<mesh::Vertices> faces;
};

struct EveryEigenvector {
  experiments::RandomEditsResult edits;
  std::string error;
};

// ---- the stages: each writes its tables, charts and figures under `out` and its section of the page ----

void selection_stage(const model::MorphableModel& file, const fs::path& out, const Drawing& draw, Page& page);

void blend_convergence_stage(const model::MorphableModel& file, std::uint64_t seed, const fs::path& out,
                             const Drawing& draw, Page& page);

experiments::MeasurementExperiment measurement_stage(const experiments::Context& ctx, const fs::path& out,
                                                     const Drawing& draw, Page& page);

// Table 3's three variants: in-sample (the paper's rule as printed), held out and held out with landmark
// noise. Draws nothing: the report runs it beside the stages before its own.
std::vector<experiments::SelectionVariant> selection_variants(const experiments::Context& ctx,
                                                              const ReportOptions& a, Reporter report);

void selection_study_stage(const std::vector<experiments::SelectionVariant>& variants, const ReportOptions& a,
                           const fs::path& out, const Drawing& draw, Page& page);

// Ours' total eigenvector count (the equal budget of Fig. 15).
int ours_budget(const model::MorphableModel& file);

// splocs: shared with the budget's SPLOCS fit (baselines::SplocsShared).
experiments::Methods baselines_stage(const experiments::Context& ctx, const ReportOptions& a,
                                     const std::shared_ptr<baselines::SplocsShared>& splocs,
                                     const fs::path& out, const Drawing& draw, Page& page);

// Fig. 15's edits under both protocols. Draws nothing: the report runs it beside the stages (its progress
// goes to `report`, a BesideProgress recorder).
experiments::RandomEditsPair random_edits_run(const experiments::Context& ctx,
                                              const experiments::Methods& methods, const ReportOptions& a,
                                              Reporter report);

experiments::RandomEditsResult random_edits_stage(const experiments::RandomEditsPair& both,
                                                  const ReportOptions& a, const fs::path& out,
                                                  const Drawing& draw, Page& page);

// Eigenvectors a method edits with: ours' selected counts, a linear baseline's columns.
int coefficient_count(const baselines::FaceModel& m, int ours);

// Fig. 15 at one budget: every baseline with ours' total eigenvector count, beside the methods'
// own defaults; the same edits (seed and count) as the open-loop Fig. 15. budget_run makes the baselines and
// their edits; it draws nothing, so the report runs it beside the stages (its progress to `report`). The
// baselines that need nothing of the defaults (global PCA, SPLOCS) are built while the defaults are; the
// clustered PCA is cut from the default fit once `defaults` holds it.
BudgetRun budget_run(const experiments::Context& ctx,
                     const std::shared_future<const experiments::Methods*>& defaults, const ReportOptions& a,
                     const std::shared_ptr<baselines::SplocsShared>& splocs, const Reporter& report);

experiments::RandomEditsResult equal_budget_stage(const experiments::Context& ctx,
                                                  const experiments::Methods& methods,
                                                  const experiments::RandomEditsResult& defaults,
                                                  const BudgetRun& run, const ReportOptions& a,
                                                  const fs::path& out, const Drawing& draw, Page& page);

// Fig. 9-12's mean locality over every selected measurement. Draws nothing: the report runs it beside the
// stages.
experiments::LocalityResult mean_locality(const experiments::Context& ctx,
                                          const experiments::Methods& methods, const ReportOptions& a);

void locality_stage(const experiments::Context& ctx, const experiments::Methods& methods,
                    const experiments::LocalityResult& loc, const fs::path& out, const Drawing& draw,
                    Page& page, const Reporter& report);

std::optional<experiments::NoseHeightResult> nose_height_stage(const experiments::Context& ctx, Page& page);

// Fig. 15's ours-paper rows with every eigenvector kept: the model `partface build --all` makes from the same
// faces and the model's own mask and landmarks (built in memory from the faces the report read), the same
// edits. Draws nothing: the report runs it beside the stages.
experiments::RandomEditsResult every_eigenvector_edits(const ReportOptions& a,
                                                       const experiments::Context& ctx, const ReportFaces& in,
                                                       Reporter report);

// every_eigenvector_edits' result, or why it could not run.
void differences_stage(const experiments::Context& ctx, const EveryEigenvector& every_run, const Findings& f,
                       const ReportOptions& a, const fs::path& out, Page& page);

// The paper's figures of faces, shaded (Fig. 4, 7, 13), each with the numbers behind it.
void faces_stage(const experiments::Context& ctx, std::uint64_t seed, const fs::path& out,
                 const Drawing& draw, Page& page, const Reporter& report);

void parts_stage(const model::MorphableModel& file, const fs::path& out, const Drawing& draw, Page& page);

}  // namespace partface::report::detail

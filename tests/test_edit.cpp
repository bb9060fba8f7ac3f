// edit: the closed-loop solver on a problem with a known answer, and the one edit path on the ICT fixture:
// every part's showcase edit reaches its target on the written mesh, nothing outside the home parts and
// their rings moves (the nose's measurements that read the nasion included), edits on two parts compose, the
// written mesh is the input plus the edit, and the paper's pipeline stays reproducible.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "partface/base/error.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/model/model_file.hpp"
#include "support/test_support.hpp"

using namespace partface;

TEST(ClosedLoop, TakesTheSmallestMahalanobisChangeThatReachesTheTarget) {
  // Two landmark vertices al_r, al_l at x = -1, +1: NB = 2. Coefficient 0 moves al_r by -1 in x, coefficient
  // 1 moves al_l by +1 in x, with scales 1 and 2: NB = 2 + x0 + x1, and the smallest ||(x0 / 1, x1 / 2)||
  // that reaches NB = 5 is x = (3/5, 12/5) (each in proportion to its variance).
  measure::Landmarks lm;
  lm.vertex_count = 2;
  lm.items = {{"al_r", {0}, "", {}}, {"al_l", {1}, "", {}}};
  const auto frame = edit::landmark_frame(lm);
  ASSERT_EQ(frame.vertices.size(), 2u);
  edit::ClosedLoopProblem p;
  p.frame = &frame;
  p.base.resize(2, 3);
  p.base << -1, 0, 0, 1, 0, 0;
  p.columns = Eigen::MatrixXd::Zero(6, 2);
  p.columns(0, 0) = -1;
  p.columns(3, 1) = 1;
  p.sd = Eigen::Vector2d(1, 2);
  p.start = Eigen::Vector2d::Zero();
  const int nb = measure::measurement_index("NB");
  p.constraints = {{nb, 5.0, 1e-9}};
  const auto r = edit::solve_closed_loop(p);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.achieved(0), 5.0, 1e-9);
  EXPECT_NEAR(r.x(0), 0.6, 1e-6);
  EXPECT_NEAR(r.x(1), 2.4, 1e-6);
  // From a start, the correction is the smallest one: start (1, 0) needs 2 more, split 1 : 4.
  p.start = Eigen::Vector2d(1, 0);
  const auto s = edit::solve_closed_loop(p);
  EXPECT_NEAR(s.x(0), 1.4, 1e-6);
  EXPECT_NEAR(s.x(1), 1.6, 1e-6);
  // A nonlinear constraint: the pair moves in y too; Gauss-Newton still lands on the distance.
  p.columns(1, 0) = 0.5;
  p.start.setZero();
  const auto t = edit::solve_closed_loop(p);
  EXPECT_TRUE(t.converged);
  EXPECT_NEAR(t.achieved(0), 5.0, 1e-9);
  // Unreachable: no coefficient moves the landmarks.
  p.columns.setZero();
  EXPECT_FALSE(edit::solve_closed_loop(p).converged);
}

namespace {

class IctEdit : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    built_ = test::ict_model(24, 6);
    if (!built_) return;
    data_ = test::ict_dataset(24, 6);
    editor_ = new edit::FaceEditor(std::make_shared<const model::MorphableModel>(built_->file));
  }
  void SetUp() override {
    if (!built_) GTEST_SKIP() << "ICT data not found";
  }
  // A validation face as a user gives it: its own pose (not aligned), in mm.
  static const mesh::Vertices& face(int i) { return data_->validation_raw[static_cast<std::size_t>(i)]; }
  // "NB=+3mm" on face V: the fixture's 24 faces span a narrower range than the default data, so the change
  // is turned around when +3 mm would leave the train range (and clamped only if -3 mm leaves it too).
  static mapping::EditRequest request(const std::string& text, const mesh::Vertices& V) {
    mapping::EditRequest r;
    auto c = mapping::parse_change(text);
    const auto& a = built_->file.anthropometry;
    const double f = measure::measure_all(V, a.landmarks)(c.measurement);
    if (f + c.value > a.standardizer.max(c.measurement) || f + c.value < a.standardizer.min(c.measurement))
      c.value = -c.value;
    r.changes.push_back(c);
    r.range = mapping::RangePolicy::clamp;
    return r;
  }
  static const build::BuildResult* built_;
  static const test::IctDataset* data_;
  static edit::FaceEditor* editor_;
};
const build::BuildResult* IctEdit::built_ = nullptr;
const test::IctDataset* IctEdit::data_ = nullptr;
edit::FaceEditor* IctEdit::editor_ = nullptr;

}  // namespace

TEST_F(IctEdit, ShowcaseEditsReachTheirTargetAndMoveNothingElse) {
  const auto& lm = built_->file.anthropometry.landmarks;
  const auto& mask = built_->file.model.mask;
  struct Case {
    std::string edit;
    std::vector<std::string> home;
  };
  // NH, NL, NRLB and NRTP read the nasion or the maxillofrontale, on the mask: anchors, not parts to move.
  const std::vector<Case> cases = {
      {"LL=+5mm", {"mouth"}},   {"NB=+3mm", {"nose"}},    {"EH=+3mm", {"ears"}},
      {"BB=+6mm", {"mask"}},    {"NH=+3mm", {"nose"}},    {"NL=+2mm", {"nose"}},
      {"NRLB=+0.05", {"nose"}}, {"NRTP=+0.05", {"nose"}}, {"MFW=+2", {"mouth", "mask"}}};
  for (int fi = 0; fi < 3; ++fi) {
    const mesh::Vertices& V = face(fi);
    const Eigen::VectorXd before = measure::measure_all(V, lm);
    for (const auto& c : cases) {
      SCOPED_TRACE(c.edit + " on validation face " + std::to_string(fi));
      const auto req = request(c.edit, V);
      const int m = req.changes[0].measurement;
      const auto r = editor_->edit(V, req);
      std::vector<std::string> home;
      for (int d : r.home) home.push_back(parts::part_names()[d]);
      EXPECT_EQ(home, c.home);
      EXPECT_EQ(r.moved_parts, r.home);
      // The target, on the written mesh (in the input's own frame), measured as `partface measure` does.
      const double wanted = r.target(m) - before(m);
      const bool ratio = measure::measurement_table()[static_cast<std::size_t>(m)].unit != measure::Unit::mm;
      EXPECT_GT(std::abs(wanted), ratio ? 0.01 : 0.5) << "the clamped change is too small to test anything";
      const double got = measure::measure_all(r.written, lm)(m) - before(m);
      EXPECT_LE(std::abs(got - wanted),
                ratio ? 0.01 * std::abs(wanted) : std::max(0.01 * std::abs(wanted), 0.02))
          << got << " of " << wanted;
      EXPECT_TRUE(r.reached);
      EXPECT_TRUE(r.unreached.empty());
      // Outside the home parts and their rings: exactly the input, bit for bit.
      const auto zone = edit::part_zone(mask, r.home);
      EXPECT_EQ(zone, edit::home_zone(mask, {m}));
      int moved_outside = 0, moved_inside = 0;
      for (Eigen::Index v = 0; v < V.rows(); ++v) {
        const bool same = (r.written.row(v).array() == V.row(v).array()).all();
        if (!zone[static_cast<std::size_t>(v)])
          moved_outside += !same;
        else
          moved_inside += !same;
      }
      EXPECT_EQ(moved_outside, 0);
      EXPECT_GT(moved_inside, 50);
      EXPECT_EQ(r.max_outside_mm, 0.0);
      EXPECT_EQ(r.locality, 0.0);
      // The written mesh is the input plus the edit: its difference from the input is the displacement.
      EXPECT_NEAR((r.written - V).rowwise().norm().maxCoeff(), r.max_mm, 1e-9);
      EXPECT_GT(r.crease_deg, 0.0);
      EXPECT_LT(r.crease_deg, 180.0);
      // The crease field peaks at the readout's crease, at the vertex the readout names.
      const Eigen::VectorXd crease = mesh::dihedral_change_field(r.before, r.after, editor_->edges());
      EXPECT_NEAR(crease.maxCoeff(), r.crease_deg, 1e-9);
      ASSERT_GE(r.crease_vertex, 0);
      EXPECT_EQ(crease(r.crease_vertex), crease.maxCoeff());
    }
  }
}

// Many edits of one face at once are the edits one at a time, bit for bit: two that move the same set (their
// fields read in one pass), one of another set, a global one, a repeated one; in both modes.
TEST_F(IctEdit, ManyEditsOfOneFaceAreEachEditAlone) {
  const mesh::Vertices& V = face(2);
  std::vector<mapping::EditRequest> reqs = {request("NB=+3mm", V), request("LL=+4mm", V),
                                            request("NB=-2mm", V), request("NB=+3mm", V)};
  auto global = request("BB=+5mm", V);
  global.global = true;
  reqs.insert(reqs.begin() + 2, global);
  for (const auto mode : {edit::Mode::local, edit::Mode::paper}) {
    SCOPED_TRACE(mode == edit::Mode::local ? "local" : "paper");
    edit::EditOptions o;
    o.mode = mode;
    const auto many = editor_->edit_many(V, reqs, o);
    ASSERT_EQ(many.size(), reqs.size());
    for (std::size_t e = 0; e < reqs.size(); ++e) {
      SCOPED_TRACE("edit " + std::to_string(e));
      const auto one = editor_->edit(V, reqs[e], o);
      EXPECT_TRUE(one.after == many[e].after);
      EXPECT_TRUE(one.written == many[e].written);
      EXPECT_TRUE(one.target == many[e].target);
      EXPECT_EQ(one.moved_parts, many[e].moved_parts);
      EXPECT_EQ(one.iterations, many[e].iterations);
      EXPECT_EQ(one.crease_deg, many[e].crease_deg);
      EXPECT_EQ(one.reached, many[e].reached);
      EXPECT_EQ(one.warnings, many[e].warnings);
    }
  }
  // The two nose edits move one set and differ: a pass shared between them must keep their weights apart.
  const auto many = editor_->edit_many(V, reqs);
  EXPECT_EQ(many[0].moved_parts, many[3].moved_parts);
  EXPECT_FALSE(many[0].after == many[3].after);
  EXPECT_TRUE(many[0].after == many[4].after);
}

// Edits on two parts compose: NB +3 mm with LL +4 mm moves the nose's core exactly as NB +3 mm alone moves it
// and the mouth's exactly as LL +4 mm alone; one solve over both parts (the rule before) let the lip edit
// reshape the nose.
TEST_F(IctEdit, EditsOnTwoPartsComposeCoreByCore) {
  const auto& mask = built_->file.model.mask;
  for (int fi = 0; fi < 3; ++fi) {
    SCOPED_TRACE("validation face " + std::to_string(fi));
    const mesh::Vertices& V = face(fi);
    const auto nb = request("NB=+3mm", V), ll = request("LL=+4mm", V);
    mapping::EditRequest both = nb;
    both.changes.push_back(ll.changes[0]);
    const auto r_nb = editor_->edit(V, nb), r_ll = editor_->edit(V, ll), r = editor_->edit(V, both);
    EXPECT_TRUE(r.reached);
    EXPECT_EQ(r.moved_parts,
              (std::vector<int>{static_cast<int>(parts::Part::nose), static_cast<int>(parts::Part::mouth)}));
    const auto core_difference = [&](parts::Part p, const edit::EditResult& alone) {
      double worst = 0;
      for (int v : mask.zones.members[static_cast<int>(p)])
        worst = std::max(worst, (r.written.row(v) - alone.written.row(v)).norm());
      return worst;
    };
    EXPECT_LE(core_difference(parts::Part::nose, r_nb), 1e-6);
    EXPECT_LE(core_difference(parts::Part::mouth, r_ll), 1e-6);
    // Both moved: each core really moves in the composed edit.
    EXPECT_GT((r.written - V).rowwise().norm().maxCoeff(), 0.5);
    for (int m : r.edited) EXPECT_NEAR(r.shown_change(m), r.requested_change(m), 0.03);
    EXPECT_EQ(r.locality, 0.0);
  }
  // A mask edit moves the nose's anchor (the nasion lies in the nose's rings, on the mask): the composed
  // mesh still shows both targets (the group that misses corrects its own weights).
  const mesh::Vertices& V = face(0);
  mapping::EditRequest both = request("NH=+2mm", V);
  both.changes.push_back(request("FH=+4mm", V).changes[0]);
  const auto r = editor_->edit(V, both);
  EXPECT_TRUE(r.reached) << (r.warnings.empty() ? "" : r.warnings.front());
  EXPECT_EQ(r.moved_parts,
            (std::vector<int>{static_cast<int>(parts::Part::nose), static_cast<int>(parts::Part::mask)}));
}

TEST_F(IctEdit, LocksHoldAndPartsMustOwnTheMeasurement) {
  auto req = request("NB=+2mm", face(1));
  const int nb = req.changes[0].measurement, nh = measure::measurement_index("NH");
  req.locks = {nh};
  const auto r = editor_->edit(face(1), req);
  EXPECT_TRUE(r.reached);
  EXPECT_NEAR(r.shown_change(nh), 0.0, 1e-3);
  EXPECT_NEAR(r.shown_change(nb), r.requested_change(nb), 0.02);
  // A part that cannot move the measurement (not its home, no landmark of it, not in its selected set) is
  // refused with the parts that can named.
  const auto choices = editor_->part_choices(nb);
  EXPECT_NE(std::find(choices.begin(), choices.end(), static_cast<int>(parts::Part::nose)), choices.end());
  for (int d = 0; d < parts::kNumParts; ++d) {
    if (std::find(choices.begin(), choices.end(), d) != choices.end()) continue;
    auto bad = request("NB=+2mm", face(1));
    bad.part = static_cast<parts::Part>(d);
    const auto msg = test::error_of([&] { editor_->edit(face(1), bad); });
    EXPECT_NE(msg.find("part " + parts::part_names()[d] + " cannot move NB"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--part can be: "), std::string::npos) << msg;
  }
  // --part may name a part holding a landmark that is not the home part: NH with the mask (the nasion's).
  auto nh_mask = request("NH=+2mm", face(1));
  nh_mask.part = parts::Part::mask;
  const auto on_mask = editor_->edit(face(1), nh_mask);
  EXPECT_EQ(on_mask.moved_parts, std::vector<int>{static_cast<int>(parts::Part::mask)});
  EXPECT_EQ(on_mask.home, std::vector<int>{static_cast<int>(parts::Part::nose)});
  EXPECT_GT(on_mask.locality, 0.0) << "the mask moves outside the nose's zone, and the score says so";
  // A measurement at home on two parts by its definition (mouth-face width index) moves both.
  const auto mfw = editor_->edit(face(1), request("MFW=+2", face(1)));
  EXPECT_EQ(mfw.home,
            (std::vector<int>{static_cast<int>(parts::Part::mouth), static_cast<int>(parts::Part::mask)}));
  EXPECT_EQ(mfw.moved_parts, mfw.home);
  EXPECT_TRUE(mfw.reached);
  EXPECT_EQ(mfw.locality, 0.0);
}

TEST_F(IctEdit, PaperModeIsTheMappingAndTheFullBlend) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const auto req = request("NB=+2mm", face(2));
  const auto r = editor_->edit(face(2), req, {edit::Mode::paper, edit::Calibration::none});
  // The same by hand: align, project, Eq. 9 with the dependent coupling, fast blend.
  const auto to_model = mesh::kabsch(face(2), m.reference.V);
  const mesh::Vertices aligned = mesh::apply(to_model, face(2));
  const auto b = model::project_face(m, aligned);
  const auto plan = mapping::plan_edit(m, a, b, measure::measure_all(aligned, a.landmarks), req);
  const auto& fast = editor_->fast_blender();
  EXPECT_LT((r.after - fast.blend(plan.after, built_->file.blend).V).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((r.before - fast.blend(plan.before, built_->file.blend).V).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(r.moved_parts, std::vector<int>{static_cast<int>(parts::Part::nose)});
  // The written mesh is the reconstruction, back in the input's frame.
  EXPECT_LT((mesh::apply(to_model, r.written) - r.after).cwiseAbs().maxCoeff(), 1e-9);
  // The locality readout is against the home part (the nose) even though the blend moves its region.
  EXPECT_EQ(r.zone, edit::part_zone(m.mask, {static_cast<int>(parts::Part::nose)}));
  EXPECT_GT(r.max_outside_mm, 0.0);
}

// Every measurement, each part's included (ears and mask too): a one-standard-deviation edit (turned around
// when it would leave the train range) reaches its target on the written mesh and moves nothing outside its
// home parts and their rings; the readout names what else moved.
TEST_F(IctEdit, EveryMeasurementReachesItsTarget) {
  const auto& a = built_->file.anthropometry;
  const auto& table = measure::measurement_table();
  const mesh::Vertices& V = face(0);
  const Eigen::VectorXd f = measure::measure_all(V, a.landmarks);
  std::vector<char> parts_seen(parts::kNumParts, 0);
  int tried = 0;
  for (int m = 0; m < static_cast<int>(table.size()); ++m) {
    if (a.standardizer.constant[static_cast<std::size_t>(m)]) continue;
    SCOPED_TRACE(table[static_cast<std::size_t>(m)].abbr);
    mapping::EditRequest req;
    double change = a.standardizer.sd(m);
    if (f(m) + change > a.standardizer.max(m)) change = -change;
    req.changes.push_back({m, change, true});
    req.range = mapping::RangePolicy::clamp;
    const auto r = editor_->edit(V, req);
    const double wanted = r.target(m) - f(m);
    const double got = measure::measure_all(r.written, a.landmarks)(m) - f(m);
    EXPECT_LE(std::abs(got - wanted), edit::acceptance_tolerance(m, wanted, f(m))) << got << " of " << wanted;
    EXPECT_EQ(r.max_outside_mm, 0.0);
    EXPECT_EQ(r.locality, 0.0);
    EXPECT_EQ(r.moved_parts, edit::home_parts({m}));
    // What else moved: the largest other changes, largest first, never the edited one; the largest
    // displacement is on a moved part.
    ASSERT_GE(r.side.vertex, 0);
    EXPECT_NEAR(r.side.mm, r.max_mm, 1e-12);
    EXPECT_NE(std::find(r.moved_parts.begin(), r.moved_parts.end(), r.side.part), r.moved_parts.end());
    EXPECT_LE(r.side.largest.size(), 3u);
    for (std::size_t i = 0; i < r.side.largest.size(); ++i) {
      EXPECT_NE(r.side.largest[i].measurement, m);
      EXPECT_NEAR(r.side.largest[i].change, r.shown_change(r.side.largest[i].measurement), 1e-12);
      if (i) {
        EXPECT_GE(r.side.largest[i - 1].sds, r.side.largest[i].sds);
      }
    }
    for (int d : r.home) parts_seen[static_cast<std::size_t>(d)] = 1;
    ++tried;
  }
  EXPECT_GE(tried, 31);
  for (int d = 0; d < parts::kNumParts; ++d) EXPECT_TRUE(parts_seen[d]) << parts::part_names()[d];
}

// An edit from a model loaded with its selected eigenvectors only (what `partface edit` and the window read)
// is the edit from the whole model, bit for bit: in both modes, paper's calibration included, on two parts.
TEST_F(IctEdit, AnEditFromTheSelectedEigenvectorsIsTheEditFromTheWholeModel) {
  test::TempDir tmp;
  model::save_part_model(tmp / "m.h5", built_->file);
  const auto selected = model::load_part_model(tmp / "m.h5", model::Components::selected);
  for (int d = 0; d < parts::kNumParts; ++d)
    EXPECT_EQ(selected.model.parts[d].num_components(), built_->file.model.selected[d]);
  const edit::FaceEditor from_selected(std::make_shared<const model::MorphableModel>(selected));
  const edit::FaceEditor from_all(
      std::make_shared<const model::MorphableModel>(model::load_part_model(tmp / "m.h5")));
  for (const std::string change : {"NB=+3mm", "LL=+5mm", "BB=+6mm"}) {
    const auto req = request(change, face(1));
    for (const auto& opt : {edit::EditOptions{edit::Mode::local, edit::Calibration::none},
                            edit::EditOptions{edit::Mode::paper, edit::Calibration::blended}}) {
      SCOPED_TRACE(change + " in mode " + edit::mode_name(opt.mode));
      const auto a = from_all.edit(face(1), req, opt), b = from_selected.edit(face(1), req, opt);
      EXPECT_EQ(a.written, b.written);
      EXPECT_EQ(a.after, b.after);
      EXPECT_EQ(a.target, b.target);
      EXPECT_EQ(a.moved_parts, b.moved_parts);
    }
  }
}

// A model file written by an earlier version of PartFace loads and edits as the same model written by this
// version: the reader keeps reading the files users have (a reader of a later format version migrates them).
// tests/fixtures/synthetic_model_v1.h5 is format version 1, the model of the synthetic surface's 16 + 4 faces
// (test::synthetic_model: every eigenvector, measurements selected). Its numbers are the toolchain's that
// wrote it (the synthetic faces come from the standard library's distributions), so the test compares the
// file with itself written again, not with a fresh build. Written again by (one command)
//   PARTFACE_WRITE_FIXTURE=tests/fixtures/synthetic_model_v1.h5 build/tests/test_edit
//     --gtest_filter=ModelFixture.*
// only when the format's version changes and the old file is kept beside it.
TEST(ModelFixture, AModelWrittenByAnEarlierVersionLoadsAndEditsAsToday) {
  if (const char* out = std::getenv("PARTFACE_WRITE_FIXTURE"))
    model::save_part_model(out, test::synthetic_model().file);
  const std::filesystem::path fixture = test::source_dir() / "tests/fixtures/synthetic_model_v1.h5";
  ASSERT_TRUE(std::filesystem::exists(fixture)) << fixture;
  const auto old = model::load_part_model(fixture);
  ASSERT_FALSE(old.anthropometry.empty());
  test::TempDir tmp;
  model::save_part_model(tmp / "today.h5", old);
  const auto today = model::load_part_model(tmp / "today.h5");
  const auto& a = old.model;
  const auto& b = today.model;
  EXPECT_EQ(a.reference.V, b.reference.V);
  EXPECT_EQ(a.reference.F, b.reference.F);
  EXPECT_EQ(a.mask.labels, b.mask.labels);
  EXPECT_EQ(a.selected, b.selected);
  for (int d = 0; d < parts::kNumParts; ++d) {
    EXPECT_EQ(a.parts[d].domain, b.parts[d].domain);
    EXPECT_EQ(a.parts[d].mean, b.parts[d].mean);
    EXPECT_EQ(a.parts[d].basis, b.parts[d].basis);
    EXPECT_EQ(old.anthropometry.selection[d].selected, today.anthropometry.selection[d].selected);
    EXPECT_EQ(old.anthropometry.parts[d].M, today.anthropometry.parts[d].M);
  }
  // The same edit through each: NB and LL (the nose and the mouth) on the model's mean face, clamped to the
  // train range; it moves the face and reaches its targets.
  const mesh::Vertices& V = a.reference.V;
  mapping::EditRequest req;
  req.changes = {mapping::parse_change("NB=+1mm"), mapping::parse_change("LL=+1mm")};
  req.range = mapping::RangePolicy::clamp;
  const edit::FaceEditor from_file(std::make_shared<const model::MorphableModel>(old));
  const edit::FaceEditor written_today(std::make_shared<const model::MorphableModel>(today));
  const auto x = from_file.edit(V, req), y = written_today.edit(V, req);
  EXPECT_EQ(x.home, y.home);
  EXPECT_EQ(x.written, y.written);
  EXPECT_TRUE(x.reached);
  EXPECT_GT((x.written - V).cwiseAbs().maxCoeff(), 0.1) << "the edit moves the face";
}

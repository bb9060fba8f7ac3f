#include "test_support.hpp"

#include <Eigen/Geometry>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "partface/base/error.hpp"
#include "partface/data/ict.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/parts/mask.hpp"

namespace fs = std::filesystem;

namespace partface::test {

mesh::Mesh quad_grid(int nx, int ny, double h) {
  mesh::Mesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.V.row(j * (nx + 1) + i) << (i - nx / 2.0) * h, j * h, 0.0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i;
      m.F.push_back({a, a + 1, a + nx + 2, a + nx + 1});
    }
  return m;
}

mesh::Mesh triangle_grid(int nx, int ny, double h) {
  mesh::Mesh q = quad_grid(nx, ny, h);
  mesh::Mesh m;
  m.V = q.V;
  for (const auto& p : q.F) {
    m.F.push_back({p[0], p[1], p[2]});
    m.F.push_back({p[0], p[2], p[3]});
  }
  return m;
}

mesh::Mesh uv_sphere(int rings, int sectors, double r) {
  mesh::Mesh m;
  std::vector<Eigen::RowVector3d> v;
  v.emplace_back(0, 0, r);
  for (int i = 1; i < rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j < sectors; ++j) {
      const double ph = 2 * M_PI * j / sectors;
      v.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th));
    }
  }
  v.emplace_back(0, 0, -r);
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t k = 0; k < v.size(); ++k) m.V.row(static_cast<Eigen::Index>(k)) = v[k];
  auto idx = [&](int i, int j) { return 1 + (i - 1) * sectors + (j % sectors); };
  const int south = static_cast<int>(v.size()) - 1;
  for (int j = 0; j < sectors; ++j) m.F.push_back({0, idx(1, j), idx(1, j + 1)});
  for (int i = 1; i < rings - 1; ++i)
    for (int j = 0; j < sectors; ++j) {
      m.F.push_back({idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)});
      m.F.push_back({idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)});
    }
  for (int j = 0; j < sectors; ++j) m.F.push_back({idx(rings - 1, j), south, idx(rings - 1, j + 1)});
  return m;
}

mesh::Mesh box(int n, double sx, double sy, double sz) {
  // The lattice points (i, j, k) in [0, n]^3 on the cube's surface, numbered as met.
  std::map<std::array<int, 3>, int> index;
  std::vector<Eigen::RowVector3d> v;
  const auto at = [&](std::array<int, 3> p) {
    const auto [it, added] = index.emplace(p, static_cast<int>(v.size()));
    if (added)
      v.emplace_back((p[0] / double(n) - 0.5) * sx, (p[1] / double(n) - 0.5) * sy,
                     (p[2] / double(n) - 0.5) * sz);
    return it->second;
  };
  mesh::Mesh m;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          std::array<std::array<int, 3>, 4> q;
          const int di[4] = {0, 1, 1, 0}, dj[4] = {0, 0, 1, 1};
          for (int c = 0; c < 4; ++c) {
            q[c][axis] = side * n;
            q[c][a] = i + di[c];
            q[c][b] = j + dj[c];
          }
          // (a, b, axis) is right-handed: counter-clockwise in (a, b) faces +axis.
          if (side == 1)
            m.F.push_back({at(q[0]), at(q[1]), at(q[2]), at(q[3])});
          else
            m.F.push_back({at(q[0]), at(q[3]), at(q[2]), at(q[1])});
        }
    }
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t k = 0; k < v.size(); ++k) m.V.row(static_cast<Eigen::Index>(k)) = v[k];
  return m;
}

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  path_ = fs::temp_directory_path() /
          ("partface_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

fs::path shared_fixture(const std::string& name, const std::string& key,
                        const std::function<void(const fs::path&)>& make) {
  const fs::path root = fs::path(PARTFACE_TEST_FIXTURES);
  fs::create_directories(root);
  const fs::path lock_file = root / (name + ".lock"), dir = root / name, stamp = dir / ".fixture-key";
  const int fd = ::open(lock_file.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (fd < 0 || ::flock(fd, LOCK_EX) != 0) throw std::runtime_error("cannot lock " + lock_file.string());
  struct Unlock {
    int fd;
    ~Unlock() { ::close(fd); }  // closing releases the lock
  } unlock{fd};
  // The fixture also depends on the code that makes it: the test binary itself.
  const std::string full_key = key + "\n" + modification_key(fs::read_symlink("/proc/self/exe"));
  if (fs::exists(stamp) && read_text(stamp) == full_key) return dir;
  const fs::path fresh = root / (name + ".making");
  fs::remove_all(fresh);
  fs::create_directories(fresh);
  try {
    make(fresh);
  } catch (...) {
    fs::remove_all(fresh);
    throw;
  }
  write_text(fresh / ".fixture-key", full_key);
  fs::remove_all(dir);
  fs::rename(fresh, dir);
  return dir;
}

std::string modification_key(const fs::path& file) {
  return std::to_string(fs::last_write_time(file).time_since_epoch().count()) + " " +
         std::to_string(fs::file_size(file));
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::optional<fs::path> ict_dir() {
  try {
    return data::locate_ict(
        std::nullopt, {"../shared/ict-facekit", fs::path(PARTFACE_SOURCE_DIR) / "../shared/ict-facekit"});
  } catch (const Error&) {
    return std::nullopt;
  }
}

fs::path source_dir() {
  return PARTFACE_SOURCE_DIR;
}

std::vector<fs::path> list_files(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace partface::test

#include <map>
#include <memory>
#include <mutex>

namespace partface::test {

const IctDataset* ict_dataset(int train, int validation, unsigned seed) {
  static std::mutex m;
  static std::unique_ptr<data::IctModel> model;
  static bool tried = false;
  static std::map<std::tuple<int, int, unsigned>, std::unique_ptr<IctDataset>> cache;
  std::lock_guard<std::mutex> lock(m);
  if (!tried) {
    tried = true;
    if (auto dir = ict_dir()) model = std::make_unique<data::IctModel>(data::load_ict(*dir));
  }
  if (!model) return nullptr;
  auto& slot = cache[{train, validation, seed}];
  if (!slot) {
    slot = std::make_unique<IctDataset>();
    const Eigen::MatrixXd W =
        data::sample_identity_weights(train + validation, data::kIctIdentityModes, seed);
    for (int i = 0; i < train + validation; ++i) {
      (i < train ? slot->train_raw : slot->validation_raw)
          .push_back(data::synthesize_face(*model, W.row(i).transpose()));
    }
    slot->F = model->neutral.F;
  }
  return slot.get();
}

const build::BuildResult* ict_model(int train, int validation) {
  static std::mutex m;
  static std::map<std::pair<int, int>, std::unique_ptr<build::BuildResult>> cache;
  const auto* data = ict_dataset(train, validation);
  if (!data) return nullptr;
  std::lock_guard<std::mutex> lock(m);
  auto& slot = cache[{train, validation}];
  if (!slot) {
    static const measure::Landmarks lm = measure::read_landmarks(source_dir() / "scans/ict/landmarks.json");
    model::CohortFaces faces{"ict", data->train_raw, data->validation_raw, {}, {}};
    const auto mask =
        parts::read_mask(source_dir() / "scans/ict/mask.json", mesh::Mesh{data->train_raw[0], data->F});
    build::BuildOptions opt;
    opt.run_selection = false;  // every eigenvector: each part can respond to its measurements
    opt.landmarks = &lm;
    // The paper's per-vertex D_GE: the experiments' tests check its figures (Fig. 16 needs NH among the
    // nose's measurements, which the area-weighted selection on these 24 faces leaves out).
    opt.error_weighting = model::ErrorWeighting::vertex;
    slot = std::make_unique<build::BuildResult>(build::build_part_model(faces, data->F, mask, opt));
  }
  return slot.get();
}

}  // namespace partface::test

namespace partface::test {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace partface::test

namespace partface::test {

const SyntheticFaces& synthetic_faces() {
  static const SyntheticFaces data = [] {
    constexpr int nx = 61, ny = 45;
    SyntheticFaces s;
    mesh::Mesh& m = s.reference;
    m.V.resize(nx * ny, 3);
    std::vector<int> labels(static_cast<std::size_t>(nx * ny), static_cast<int>(parts::Part::mask));
    const auto in = [](int a, int lo, int hi) { return a >= lo && a <= hi; };
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const double x = 2.0 * (i - 30), y = 2.0 * (j - 22);
        const double nose = 12.0 * std::exp(-(x * x + (y + 2) * (y + 2)) / (2 * 6.0 * 6.0));
        m.V.row(j * nx + i) << x, y, 40.0 * std::exp(-(x * x + y * y) / (2 * 45.0 * 45.0)) + nose;
        int label = static_cast<int>(parts::Part::mask);
        if ((in(i, 12, 19) || in(i, 41, 48)) && in(j, 30, 35)) label = static_cast<int>(parts::Part::eyes);
        if (in(i, 26, 34) && in(j, 16, 25)) label = static_cast<int>(parts::Part::nose);
        if (in(i, 22, 38) && in(j, 4, 10)) label = static_cast<int>(parts::Part::mouth);
        if ((in(i, 0, 4) || in(i, 56, 60)) && in(j, 14, 28)) label = static_cast<int>(parts::Part::ears);
        labels[static_cast<std::size_t>(j * nx + i)] = label;
      }
    }
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i)
        m.F.push_back({j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i});
    s.mask = parts::make_mask(labels, m.F, "synthetic blocks (tests/support)");
    // Landmarks at grid cells (i, j), the subject's left mirrored to i' = 60 - i; the comment names the part
    // each lands in (the part of its ICT template vertex).
    const std::vector<std::tuple<std::string, int, int>> at = {
        {"n", 30, 28},   {"prn", 30, 20}, {"sn", 30, 16},   {"sto", 30, 7},  // mask, nose, nose, mouth
        {"gn", 30, 1},   {"tr", 30, 43},                                     // mask
        {"al", 26, 19},  {"ac", 27, 17},  {"sbal", 28, 16},                  // nose
        {"mf", 22, 32},  {"zy", 8, 24},   {"go", 8, 4},                      // mask
        {"ft", 10, 40},  {"fw", 14, 42},  {"mfb", 21, 38},                   // mask
        {"en", 19, 32},  {"ex", 12, 32},  {"p", 16, 33},    {"ps", 16, 35}, {"pi", 16, 30},  // eyes
        {"cph", 29, 10}, {"ch", 22, 7},                                                      // mouth
        {"t", 4, 22},    {"sa", 2, 28},   {"sba", 2, 14}};                                   // ears
    s.landmarks.vertex_count = nx * ny;
    for (const auto& name : measure::landmark_names()) {
      const auto us = name.find('_');
      const std::string base = name.substr(0, us);
      const auto it =
          std::find_if(at.begin(), at.end(), [&](const auto& e) { return std::get<0>(e) == base; });
      if (it == at.end()) throw Error("synthetic landmarks: no cell for '" + name + "'");
      const int i =
          us != std::string::npos && name.substr(us + 1) == "l" ? 60 - std::get<1>(*it) : std::get<1>(*it);
      s.landmarks.items.push_back({name, {std::get<2>(*it) * nx + i}, "synthetic grid cell"});
    }
    // Deformation fields: three smooth bumps around each part's centre (widths 4-8 mm, along the normal-ish
    // z and sideways) and a widening there, and three broad bumps and a widening over the surface.
    std::vector<Eigen::MatrixXd> fields;
    const auto bump = [&](double cx, double cy, double width, const Eigen::RowVector3d& dir) {
      Eigen::MatrixXd f(m.V.rows(), 3);
      for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
        const double dx = m.V(v, 0) - cx, dy = m.V(v, 1) - cy;
        f.row(v) = dir * std::exp(-(dx * dx + dy * dy) / (2 * width * width));
      }
      return f;
    };
    // A widening about (cx, cy): the in-plane offset over the width, fading with distance (breadths vary).
    const auto spread = [&](double cx, double cy, double width) {
      Eigen::MatrixXd f = Eigen::MatrixXd::Zero(m.V.rows(), 3);
      for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
        const double dx = m.V(v, 0) - cx, dy = m.V(v, 1) - cy;
        const double g = std::exp(-(dx * dx + dy * dy) / (2 * width * width)) / width;
        f(v, 0) = dx * g;
        f(v, 1) = dy * g;
      }
      return f;
    };
    const Eigen::RowVector3d Z(0, 0, 1), X(1, 0, 0), Y(0, 1, 0);
    for (int d = 0; d < parts::kNumBlendParts; ++d) {
      for (const auto& piece : parts::part_components(s.mask, m, static_cast<parts::Part>(d))) {
        Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
        for (int v : piece) c += m.V.row(v);
        c /= static_cast<double>(piece.size());
        fields.push_back(bump(c(0), c(1), 5.0, Z));
        fields.push_back(bump(c(0), c(1), 8.0, X));
        fields.push_back(bump(c(0), c(1), 4.0, Y));
        fields.push_back(spread(c(0), c(1), 6.0));
      }
    }
    fields.push_back(bump(0, 0, 40.0, Z));
    fields.push_back(bump(0, 20, 30.0, Y));
    fields.push_back(bump(-30, -10, 35.0, X));
    fields.push_back(spread(0, 0, 40.0));
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int face = 0; face < 20; ++face) {
      mesh::Vertices V = m.V;
      for (const auto& f : fields) V += 2.0 * normal(rng) * f;
      const Eigen::Vector3d axis = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      const Eigen::Matrix3d R = Eigen::AngleAxisd(0.05 * normal(rng), axis).toRotationMatrix();
      const Eigen::RowVector3d t(5 * normal(rng), 5 * normal(rng), 5 * normal(rng));
      V = (V * R.transpose()).rowwise() + t;
      (face < 16 ? s.train : s.validation).push_back(V);
    }
    return s;
  }();
  return data;
}

const build::BuildResult& synthetic_model() {
  static const build::BuildResult built = [] {
    const auto& s = synthetic_faces();
    model::CohortFaces faces{"synthetic", s.train, s.validation, {}, {}};
    build::BuildOptions opt;
    opt.run_selection = false;  // every eigenvector, as ict_model
    opt.landmarks = &s.landmarks;
    return build::build_part_model(faces, s.reference.F, s.mask, opt);
  }();
  return built;
}

}  // namespace partface::test

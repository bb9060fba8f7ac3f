#include "partface/edit/closed_loop.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "partface/base/error.hpp"
#include "partface/measure/measurements.hpp"

namespace partface::edit {

LandmarkFrame landmark_frame(const measure::Landmarks& lm) {
  LandmarkFrame f;
  for (const auto& item : lm.items)
    f.vertices.insert(f.vertices.end(), item.vertices.begin(), item.vertices.end());
  std::sort(f.vertices.begin(), f.vertices.end());
  f.vertices.erase(std::unique(f.vertices.begin(), f.vertices.end()), f.vertices.end());
  f.frame_index.assign(static_cast<std::size_t>(lm.vertex_count), -1);
  for (std::size_t k = 0; k < f.vertices.size(); ++k) {
    if (f.vertices[k] < 0 || f.vertices[k] >= lm.vertex_count) throw Error("landmark vertex out of range");
    f.frame_index[static_cast<std::size_t>(f.vertices[k])] = static_cast<int>(k);
  }
  f.landmarks = lm;
  f.landmarks.vertex_count = static_cast<int>(f.vertices.size());
  for (auto& item : f.landmarks.items)
    for (int& v : item.vertices) v = f.frame_index[static_cast<std::size_t>(v)];
  return f;
}

double acceptance_tolerance(int m, double change, double value) {
  const auto& def = measure::measurement_table()[static_cast<std::size_t>(m)];
  if (def.unit == measure::Unit::mm) return std::max(0.01 * std::abs(change), 0.02);
  return std::max(0.01 * std::abs(change), 1e-4 * std::abs(value));
}

double solver_tolerance(int m, double change, double value) {
  return 1e-3 * acceptance_tolerance(m, change, value);
}

namespace {

struct Evaluator {
  const ClosedLoopProblem& p;
  std::vector<std::vector<int>> verts;  // per constraint: frame vertices its measurement reads

  mesh::Vertices positions(const Eigen::VectorXd& x) const {
    const Eigen::VectorXd d = p.columns * x;
    mesh::Vertices P = p.base;
    for (Eigen::Index v = 0; v < P.rows(); ++v) P.row(v) += d.segment<3>(3 * v).transpose();
    return P;
  }
  Eigen::VectorXd values(const mesh::Vertices& P) const {
    Eigen::VectorXd out(static_cast<Eigen::Index>(p.constraints.size()));
    for (std::size_t c = 0; c < p.constraints.size(); ++c)
      out(static_cast<Eigen::Index>(c)) =
          measure::measure_one(p.constraints[c].measurement, P, p.frame->landmarks);
    return out;
  }
  // Residual scaled by each constraint's tolerance (the line search compares these).
  Eigen::VectorXd scaled(const Eigen::VectorXd& r) const {
    Eigen::VectorXd s(r.size());
    for (Eigen::Index c = 0; c < r.size(); ++c)
      s(c) = r(c) / p.constraints[static_cast<std::size_t>(c)].tolerance;
    return s;
  }
  // d value / d x (#constraints by k): central differences on the frame positions, chained with the columns.
  Eigen::MatrixXd jacobian(mesh::Vertices P) const {
    Eigen::MatrixXd J =
        Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(p.constraints.size()), p.columns.cols());
    for (std::size_t c = 0; c < p.constraints.size(); ++c) {
      const int m = p.constraints[c].measurement;
      for (int v : verts[c]) {
        for (int a = 0; a < 3; ++a) {
          const double x0 = P(v, a), h = 1e-5 * std::max(1.0, std::abs(x0));
          P(v, a) = x0 + h;
          const double up = measure::measure_one(m, P, p.frame->landmarks);
          P(v, a) = x0 - h;
          const double down = measure::measure_one(m, P, p.frame->landmarks);
          P(v, a) = x0;
          const double g = (up - down) / (2 * h);
          if (g != 0) J.row(static_cast<Eigen::Index>(c)) += g * p.columns.row(3 * v + a);
        }
      }
    }
    return J;
  }
};

}  // namespace

ClosedLoopResult solve_closed_loop(const ClosedLoopProblem& p) {
  if (!p.frame) throw Error("closed loop: no landmark frame");
  const Eigen::Index k = p.columns.cols();
  if (p.columns.rows() != 3 * static_cast<Eigen::Index>(p.frame->vertices.size()) || p.sd.size() != k ||
      p.start.size() != k || p.base.rows() != static_cast<Eigen::Index>(p.frame->vertices.size()))
    throw Error("closed loop: inconsistent problem sizes");
  Evaluator ev{p, {}};
  for (const auto& c : p.constraints) {
    if (!(c.tolerance > 0)) throw Error("closed loop: a constraint needs a positive tolerance");
    std::vector<int> vs;
    for (int v : measure::measurement_vertices(c.measurement, p.frame->landmarks)) vs.push_back(v);
    ev.verts.push_back(std::move(vs));
  }
  Eigen::VectorXd target(static_cast<Eigen::Index>(p.constraints.size()));
  for (std::size_t c = 0; c < p.constraints.size(); ++c)
    target(static_cast<Eigen::Index>(c)) = p.constraints[c].target;

  ClosedLoopResult out;
  out.x = p.start;
  mesh::Vertices P = ev.positions(out.x);
  Eigen::VectorXd r = target - ev.values(P);
  double err = ev.scaled(r).cwiseAbs().maxCoeff();
  for (int it = 0; it < p.max_iterations && err > 1.0 && k > 0; ++it) {
    out.iterations = it + 1;
    // Minimum-norm step in the metric diag(1/sd^2): y = x / sd, J_y = J S, step_y = J_y^+ r.
    const Eigen::MatrixXd Jy = ev.jacobian(P) * p.sd.asDiagonal();
    const Eigen::MatrixXd G = Jy * Jy.transpose();  // #constraints square
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
    const double top = es.eigenvalues().cwiseAbs().maxCoeff();
    if (!(top > 0)) break;  // no coefficient moves the measurements
    Eigen::VectorXd inv = es.eigenvalues();
    for (Eigen::Index i = 0; i < inv.size(); ++i) inv(i) = inv(i) > 1e-12 * top ? 1.0 / inv(i) : 0.0;
    const Eigen::VectorXd lambda = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose() * r;
    const Eigen::VectorXd step = p.sd.asDiagonal() * (Jy.transpose() * lambda);
    double alpha = 1.0;
    bool improved = false;
    for (int ls = 0; ls < 12; ++ls, alpha *= 0.5) {
      const Eigen::VectorXd x = out.x + alpha * step;
      const mesh::Vertices Pn = ev.positions(x);
      const Eigen::VectorXd rn = target - ev.values(Pn);
      const double e = ev.scaled(rn).cwiseAbs().maxCoeff();
      if (e < err) {
        out.x = x;
        P = Pn;
        r = rn;
        err = e;
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  out.achieved = target - r;
  out.converged = err <= 1.0;
  out.mahalanobis = (out.x.array() / p.sd.array()).matrix().norm();
  return out;
}

}  // namespace partface::edit

#include "partface/numerics/kmeans.hpp"

#include <algorithm>
#include <limits>

#include "partface/base/parallel.hpp"
#include "partface/base/random.hpp"

namespace partface::numerics {

// Restart r's seeding takes exactly k draws, so it starts r k draws into the seed's stream, as it would one
// after the other; each point is read as one contiguous column of Y's transpose, each distance summed in
// coordinate order.
KMeans kmeans(const Eigen::MatrixXd& Y, int k, int restarts, std::uint64_t seed, int threads) {
  const Eigen::Index n = Y.rows(), dim = Y.cols();
  const Eigen::MatrixXd Yt = Y.transpose();  // dim by #points
  const auto distance2 = [dim](const double* a, const double* b) {
    double s = 0;
    for (Eigen::Index j = 0; j < dim; ++j) s += (a[j] - b[j]) * (a[j] - b[j]);
    return s;
  };
  struct Run {
    std::vector<int> label;
    double inertia = 0;
  };
  std::vector<Run> runs(static_cast<std::size_t>(std::max(restarts, 0)));
  parallel_for(restarts, threads, [&](int r) {
    SplitMix64 rng(seed);
    for (long d = 0; d < static_cast<long>(r) * k; ++d) rng.next();
    Eigen::MatrixXd centres(dim, k);  // one centre per column
    centres.col(0) = Yt.col(static_cast<Eigen::Index>(rng.uniform01() * static_cast<double>(n - 1)));
    Eigen::VectorXd d2(n);
    for (Eigen::Index i = 0; i < n; ++i) d2(i) = distance2(Yt.col(i).data(), centres.col(0).data());
    for (int c = 1; c < k; ++c) {
      double u = rng.uniform01() * d2.sum();
      Eigen::Index pick = n - 1;
      for (Eigen::Index i = 0; i < n; ++i) {
        u -= d2(i);
        if (u <= 0) {
          pick = i;
          break;
        }
      }
      centres.col(c) = Yt.col(pick);
      for (Eigen::Index i = 0; i < n; ++i)
        d2(i) = std::min(d2(i), distance2(Yt.col(i).data(), centres.col(c).data()));
    }
    std::vector<int> label(static_cast<std::size_t>(n), -1);
    double inertia = 0;
    for (int it = 0; it < 300; ++it) {
      bool changed = false;
      inertia = 0;
      for (Eigen::Index i = 0; i < n; ++i) {
        int c = 0;
        double best = distance2(centres.col(0).data(), Yt.col(i).data());
        for (int q = 1; q < k; ++q) {
          const double dq = distance2(centres.col(q).data(), Yt.col(i).data());
          if (dq < best) {
            best = dq;
            c = q;
          }
        }
        inertia += best;
        if (label[static_cast<std::size_t>(i)] != c) {
          label[static_cast<std::size_t>(i)] = c;
          changed = true;
        }
      }
      if (!changed) break;
      Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(dim, k);
      Eigen::VectorXd count = Eigen::VectorXd::Zero(k);
      for (Eigen::Index i = 0; i < n; ++i) {
        sum.col(label[static_cast<std::size_t>(i)]) += Yt.col(i);
        count(label[static_cast<std::size_t>(i)]) += 1;
      }
      for (int c = 0; c < k; ++c)
        if (count(c) > 0) centres.col(c) = sum.col(c) / count(c);
    }
    runs[static_cast<std::size_t>(r)] = {std::move(label), inertia};
  });
  KMeans best;
  best.inertia = std::numeric_limits<double>::infinity();
  for (auto& run : runs)
    if (run.inertia < best.inertia) {
      best.inertia = run.inertia;
      best.labels = std::move(run.label);
    }
  return best;
}

}  // namespace partface::numerics

#include "partface/data/screen.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/statistics.hpp"
#include "partface/mesh/align.hpp"

namespace partface::data {
namespace {

double rms(const mesh::Vertices& A) {
  return std::sqrt(A.rowwise().squaredNorm().mean());
}

std::string fmt(const char* f, double a, double b) {
  char buf[200];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

std::vector<Outlier> screen_faces(const io::Manifest& manifest, const std::vector<mesh::Vertices>& faces,
                                  int threads) {
  if (faces.size() != manifest.entries.size()) throw Error("screen: one face per manifest entry expected");
  std::map<std::string, std::vector<std::size_t>> cohorts;
  for (std::size_t i = 0; i < faces.size(); ++i) cohorts[manifest.entries[i].cohort].push_back(i);
  std::vector<Outlier> out;
  for (const auto& cohort : cohorts) {
    const std::vector<std::size_t>& members = cohort.second;  // a plain name: lambdas below capture it
    if (members.size() < 3) continue;
    // Scale: RMS distance to the centroid.
    const int n = static_cast<int>(members.size());
    std::vector<double> size(members.size());
    parallel_for(n, threads, [&](int k) {
      const auto& V = faces[members[static_cast<std::size_t>(k)]];
      size[static_cast<std::size_t>(k)] = rms(V.rowwise() - V.colwise().mean());
    });
    std::vector<double> finite_size;
    for (double s : size)
      if (std::isfinite(s)) finite_size.push_back(s);
    const double size_median = finite_size.empty() ? 0.0 : median(finite_size);
    std::vector<char> bad(members.size(), 0);
    for (std::size_t k = 0; k < members.size(); ++k) {
      const double ratio = size[k] / size_median;
      if (!std::isfinite(size[k]) || !(ratio >= 1 / 1.3 && ratio <= 1.3)) {
        bad[k] = 1;
        const auto& V = faces[members[k]];
        Eigen::Index far = 0;
        const double far_mm = (V.rowwise() - V.colwise().mean()).rowwise().norm().maxCoeff(&far);
        char buf[320];
        std::snprintf(
            buf, sizeof buf,
            "its size (RMS distance to its centroid) is %.4g mm, %.3g times the cohort's median; its "
            "farthest vertex, %ld, is %.4g mm from the centroid: a far vertex, or a scale or unit "
            "mismatch",
            size[k], ratio, static_cast<long>(far), far_mm);
        out.push_back({members[k], buf});
      }
    }
    // Shape: rigidly aligned to the median-sized face, then to the mean of the good faces.
    std::size_t ref = members.front();
    double best = 1e300;
    for (std::size_t k = 0; k < members.size(); ++k)
      if (!bad[k] && std::abs(size[k] - size_median) < best) {
        best = std::abs(size[k] - size_median);
        ref = members[k];
      }
    // The transforms only: each aligned face is made again where it is needed (a dense cohort's aligned
    // copies would double the memory the faces take).
    std::vector<mesh::Rigid> to_ref(members.size());
    parallel_for(n, threads, [&](int i) {
      const auto k = static_cast<std::size_t>(i);
      if (!bad[k]) to_ref[k] = mesh::kabsch(faces[members[k]], faces[ref]);
    });
    int good = 0;
    for (std::size_t k = 0; k < members.size(); ++k) good += bad[k] ? 0 : 1;
    if (good < 3) continue;
    // The mean in blocks of rows, each summed over the faces in member order (for any thread count).
    const Eigen::Index nv = faces[ref].rows(), block = 4096;
    mesh::Vertices mean = mesh::Vertices::Zero(nv, 3);
    parallel_for(static_cast<int>((nv + block - 1) / block), threads, [&](int b) {
      const Eigen::Index lo = b * block, h = std::min(block, nv - lo);
      for (std::size_t k = 0; k < members.size(); ++k)
        if (!bad[k]) mean.middleRows(lo, h) += mesh::apply(to_ref[k], faces[members[k]].middleRows(lo, h));
    });
    mean /= good;
    std::vector<double> dist(members.size(), 0.0), finite;
    parallel_for(n, threads, [&](int i) {
      const auto k = static_cast<std::size_t>(i);
      if (bad[k]) return;
      const mesh::Vertices aligned = mesh::apply(to_ref[k], faces[members[k]]);
      dist[k] = rms(mesh::apply(mesh::kabsch(aligned, mean), aligned) - mean);
    });
    for (std::size_t k = 0; k < members.size(); ++k)
      if (!bad[k] && std::isfinite(dist[k])) finite.push_back(dist[k]);
    const double dmed = finite.empty() ? 0.0 : median(finite);
    std::vector<double> dev;
    for (double d : finite) dev.push_back(std::abs(d - dmed));
    const double robust_sd = dev.empty() ? 0.0 : 1.4826 * median(dev);
    const double limit = std::max(dmed + 8.0 * robust_sd, 3.0 * dmed);
    for (std::size_t k = 0; k < members.size(); ++k) {
      if (bad[k] || (std::isfinite(dist[k]) && dist[k] <= limit)) continue;
      out.push_back(
          {members[k], fmt("RMS distance %.1f mm to the cohort's rigidly aligned mean, the cohort's "
                           "median is %.2f mm: a far vertex, a broken scan or scrambled vertex order",
                           dist[k], dmed)});
    }
  }
  std::sort(out.begin(), out.end(), [](const Outlier& a, const Outlier& b) { return a.index < b.index; });
  return out;
}

}  // namespace partface::data

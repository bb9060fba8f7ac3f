#pragma once
// k-means clustering (the spectral clustering of the clustered-PCA baseline runs it on the Laplacian's
// eigenvectors).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace partface::numerics {

// k-means of the rows of Y (#points by dim): k-means++ seeding, Lloyd iterations, the best of `restarts`
// runs by inertia (the first on ties). Restart r seeds from the stream of `seed` r k draws in, as the
// restarts run one after the other, so the result does not depend on `threads`.
struct KMeans {
  std::vector<int> labels;  // #points, in [0, k)
  double inertia = 0;       // sum of squared distances to the assigned centres
};
KMeans kmeans(const Eigen::MatrixXd& Y, int k, int restarts, std::uint64_t seed, int threads = 1);

}  // namespace partface::numerics

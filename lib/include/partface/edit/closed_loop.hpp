#pragma once
// Closed-loop measurement edits for any linear displacement model (ours and the baselines alike): find the
// coefficient change x that makes the edited face V0 + D x show each prescribed measurement value, with the
// smallest change in the model's own Mahalanobis norm ||x / sd|| away from a start (the mapping's open-loop
// change, Eq. 9/11). Locks are constraints like any other (their target is their current value).
//
// Gauss-Newton with the minimum-norm step x += S (J S)^+ r (S = diag(sd), J = d measurements / d x), the
// measurement gradients taken by central differences on the landmark vertices alone, and a halving line
// search on the normalised residual.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "partface/measure/landmarks.hpp"

namespace partface::edit {

// The vertices every landmark uses, and the landmarks re-indexed to them: a measurement needs only these
// rows of a face (#frame by 3), so a closed-loop iteration never touches the whole mesh.
struct LandmarkFrame {
  std::vector<int> vertices;     // indices into the full mesh, sorted
  measure::Landmarks landmarks;  // vertex_count = vertices.size(), indices into `vertices`
  std::vector<int> frame_index;  // #V of the full mesh: position in `vertices`, -1 when not a landmark vertex
  mesh::Vertices gather(const mesh::Vertices& V) const { return mesh::gather(V, vertices); }
};
LandmarkFrame landmark_frame(const measure::Landmarks& landmarks);

struct Constraint {
  int measurement = 0;
  double target = 0;     // value on the edited face (the measurement's unit)
  double tolerance = 0;  // |achieved - target| accepted
};

struct ClosedLoopProblem {
  const LandmarkFrame* frame = nullptr;
  mesh::Vertices base;      // #frame by 3: the frame vertices before the edit
  Eigen::MatrixXd columns;  // (3 #frame) by k: displacement of the frame vertices per unit of each
                            // coefficient, rows [x0 y0 z0 x1 ...]
  Eigen::VectorXd sd;       // k: the coefficients' scale (their train standard deviation)
  Eigen::VectorXd start;    // k: where the search starts and what the step's norm is measured from
  std::vector<Constraint> constraints;
  int max_iterations = 30;
};

struct ClosedLoopResult {
  Eigen::VectorXd x;         // k
  Eigen::VectorXd achieved;  // per constraint, its value at x
  int iterations = 0;
  bool converged = false;  // every constraint within its tolerance
  double mahalanobis = 0;  // ||x / sd||
};

ClosedLoopResult solve_closed_loop(const ClosedLoopProblem& problem);

// Tolerance the solver aims for on a measurement change: a thousandth of the acceptance tolerance
// max(1% of the change, 0.02 mm) for distances, 1% of the change for ratios and indices (floored at 1e-6
// of the value so that a zero change, a lock, is still reachable).
double solver_tolerance(int measurement, double change, double value);
// The acceptance tolerance itself.
double acceptance_tolerance(int measurement, double change, double value);

}  // namespace partface::edit

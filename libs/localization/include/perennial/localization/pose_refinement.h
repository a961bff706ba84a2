#pragma once
// The pose solver's refinement: a rig pose body_from_map that minimizes a robust sum of pixel
// reprojection errors, by Levenberg-Marquardt on six unknowns.
//
// Why not Ceres, which refines everything else (triangulation, the session's adjustment): with six
// unknowns and ~500 residuals, Ceres's per-solve set-up (a Problem, a Program, block evaluators,
// one cost-function object per residual) and per-residual virtual evaluation cost ~0.25 ms an
// iteration, four times the arithmetic; the refinement was the largest piece of the localization
// iteration (bench/localization_iteration/README.md). The problem is the same: the cost is
// Ceres's (1/2 sum of the loss of the squared residual norms), the step is a Gauss-Newton step
// damped as Ceres's Levenberg-Marquardt damps it (D = diag(J^T W J), trust-region radius updated
// from the gain ratio), and it stops on Ceres's tolerances.
//
// The pose is updated on the left, in the body frame: body_from_map <- (Exp(dw) R, Exp(dw) t + dt),
// so point_in_body = R p + t moves by -[point_in_body]x dw + dt. The robust loss enters as
// iteratively re-weighted least squares: a residual r of squared norm s has weight rho'(s) in
// J^T W J and J^T W r, whose zero is the robust cost's stationary point.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>

#include "perennial/geometry/camera.h"
#include "perennial/geometry/rigid3d.h"

namespace perennial::localization {

// Huber is quadratic below the scale and linear above; Cauchy grows as log(1 + (r/scale)^2).
enum class RobustLoss : uint8_t { kHuber, kCauchy };

// A landmark seen by a camera of the rig: the residual is Project(camera_from_body * (R p + t))
// - pixel for body_from_map = (R, t).
struct ReprojectionTerm {
  const geometry::Camera* camera = nullptr;
  Eigen::Matrix3d camera_from_body_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d camera_from_body_translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_in_map = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

// The term's residual (pixels) at body_from_map = (rotation, translation) and, when `jacobian` is
// not null, its derivative with respect to (dw, dt) of the update above. False when the point
// projects outside the camera model (behind a perspective camera, beyond a fish-eye's one-to-one
// range): no residual exists there. A point projecting outside the image has one.
bool TermResidual(const ReprojectionTerm& term, const Eigen::Matrix3d& rotation,
                  const Eigen::Vector3d& translation, Eigen::Vector2d* residual,
                  Eigen::Matrix<double, 2, 6>* jacobian = nullptr);

struct PoseRefinementOptions {
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 1.5;
  int max_iterations = 25;  // steps tried, accepted or not (Ceres counts them so)
  // Ceres's defaults for the cost and gradient; the step's is the pose solver's (see there).
  double function_tolerance = 1e-6;    // stop when a step lowers the cost by less, relatively
  double gradient_tolerance = 1e-10;   // stop when max |J^T W r| is below it (px^2)
  double parameter_tolerance = 1e-12;  // stop when |step| < it * (|x| + it), x = (q, t)
};

struct PoseRefinementResult {
  int iterations = 0;  // steps tried
  double initial_cost = 0.0;
  double final_cost = 0.0;  // 1/2 sum of rho(|r|^2) at the returned pose (px^2)
  // False when a term had no residual at the start or the pose or cost became non-finite; the
  // pose is then the last finite one and `message` says why.
  bool ok = true;
  std::string message;
};

// Refines `body_from_map` on the terms `active` of `terms` (indices into it). Throws InputError
// for an index out of range or a term without a camera.
PoseRefinementResult RefinePose(std::span<const ReprojectionTerm> terms, std::span<const int> active,
                                const PoseRefinementOptions& options, geometry::Rigid3d* body_from_map);

}  // namespace perennial::localization

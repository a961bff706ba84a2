#include "perennial/localization/pose_refinement.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <utility>

#include "perennial/common/error.h"

namespace perennial::localization {

using geometry::Skew;

namespace {

// rho(s) and rho'(s) of the loss at squared norm s (Ceres's HuberLoss and CauchyLoss).
struct Loss {
  RobustLoss kind;
  double a2;  // scale^2
  double a;

  double Rho(double s) const {
    if (kind == RobustLoss::kHuber) return s <= a2 ? s : 2.0 * a * std::sqrt(s) - a2;
    return a2 * std::log1p(s / a2);
  }
  double Weight(double s) const {
    if (kind == RobustLoss::kHuber) return s <= a2 ? 1.0 : a / std::sqrt(s);
    return 1.0 / (1.0 + s / a2);
  }
};

struct Pose {
  Eigen::Quaterniond rotation;
  Eigen::Vector3d translation;
};

// (Exp(dw) R, Exp(dw) t + dt).
Pose Plus(const Pose& x, const Eigen::Matrix<double, 6, 1>& step) {
  const Eigen::Vector3d dw = step.head<3>();
  const double angle = dw.norm();
  // Below 1e-12 rad the first-order quaternion is exact to round-off.
  const Eigen::Quaterniond exp_dw =
      angle > 1e-12 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, dw / angle))
                    : Eigen::Quaterniond(1.0, 0.5 * dw.x(), 0.5 * dw.y(), 0.5 * dw.z()).normalized();
  return {(exp_dw * x.rotation).normalized(), exp_dw * x.translation + step.tail<3>()};
}

double Norm(const Pose& x) {
  return std::sqrt(x.rotation.coeffs().squaredNorm() + x.translation.squaredNorm());
}

// The cost at `x` and the Gauss-Newton system there (H = J^T W J, g = J^T W r, W the loss's
// weights): one pass does both, since an accepted step's point is the next linearization point.
// False when a term has no residual at `x` or the cost is not finite.
struct Linearization {
  double cost = 0.0;
  Eigen::Matrix<double, 6, 6> hessian;
  Eigen::Matrix<double, 6, 1> gradient;
};

bool Linearize(std::span<const ReprojectionTerm> terms, std::span<const int> active, const Loss& loss,
               const Pose& x, Linearization* out) {
  const Eigen::Matrix3d rotation = x.rotation.toRotationMatrix();
  Eigen::Vector2d residual;
  Eigen::Matrix<double, 2, 6> jacobian;
  double sum = 0.0;
  out->hessian.setZero();
  out->gradient.setZero();
  for (int i : active) {
    if (!TermResidual(terms[i], rotation, x.translation, &residual, &jacobian)) return false;
    const double s = residual.squaredNorm();
    sum += loss.Rho(s);
    // Fixed-size products (Eigen unrolls them); a rank update goes through its general kernel,
    // which measured slower than the arithmetic at this size.
    const Eigen::Matrix<double, 6, 2> weighted = loss.Weight(s) * jacobian.transpose();
    out->hessian.noalias() += weighted * jacobian;
    out->gradient.noalias() += weighted * residual;
  }
  out->cost = 0.5 * sum;
  return std::isfinite(out->cost) && out->hessian.allFinite() && out->gradient.allFinite();
}

}  // namespace

bool TermResidual(const ReprojectionTerm& term, const Eigen::Matrix3d& rotation,
                  const Eigen::Vector3d& translation, Eigen::Vector2d* residual,
                  Eigen::Matrix<double, 2, 6>* jacobian) {
  const Eigen::Vector3d point_in_body = rotation * term.point_in_map + translation;
  const Eigen::Vector3d point_in_camera =
      term.camera_from_body_rotation * point_in_body + term.camera_from_body_translation;
  Eigen::Matrix<double, 2, 3> d_pixel_d_camera;
  const geometry::Projection projection = jacobian != nullptr
                                              ? term.camera->Project(point_in_camera, &d_pixel_d_camera)
                                              : term.camera->Project(point_in_camera);
  if (projection.status != geometry::ProjectionStatus::kValid &&
      projection.status != geometry::ProjectionStatus::kOutsideImage) {
    return false;
  }
  *residual = projection.pixel - term.pixel;
  if (jacobian == nullptr) return true;
  const Eigen::Matrix<double, 2, 3> d_pixel_d_body = d_pixel_d_camera * term.camera_from_body_rotation;
  jacobian->leftCols<3>() = -d_pixel_d_body * Skew(point_in_body);
  jacobian->rightCols<3>() = d_pixel_d_body;
  return true;
}

PoseRefinementResult RefinePose(std::span<const ReprojectionTerm> terms, std::span<const int> active,
                                const PoseRefinementOptions& options, geometry::Rigid3d* body_from_map) {
  for (int i : active) {
    if (i < 0 || static_cast<size_t>(i) >= terms.size()) {
      throw InputError("RefinePose: term index " + std::to_string(i) + " out of range (" +
                       std::to_string(terms.size()) + " terms)");
    }
    if (terms[i].camera == nullptr) throw InputError("RefinePose: term " + std::to_string(i) + " has no camera");
  }
  const Loss loss{options.loss, options.loss_scale_px * options.loss_scale_px, options.loss_scale_px};
  PoseRefinementResult result;
  Pose x{body_from_map->rotation.normalized(), body_from_map->translation};
  Linearization at_x;
  if (!Linearize(terms, active, loss, x, &at_x)) {
    result.ok = false;
    result.message = "a term has no residual at the initial pose";
    return result;
  }
  result.initial_cost = at_x.cost;

  // Ceres's Levenberg-Marquardt strategy: the initial trust-region radius and its updates, the
  // diagonal's clamp and the least gain ratio of an accepted step are Ceres's defaults.
  constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32, kMinRelativeDecrease = 1e-3;
  constexpr double kMinRadius = 1e-32, kMaxRadius = 1e16;
  double radius = 1e4;
  double decrease_factor = 2.0;
  Linearization at_candidate;
  while (result.iterations < options.max_iterations) {
    if (at_x.gradient.cwiseAbs().maxCoeff() <= options.gradient_tolerance) break;
    ++result.iterations;
    Eigen::Matrix<double, 6, 6> damped = at_x.hessian;
    damped.diagonal() += at_x.hessian.diagonal().cwiseMax(kMinDiagonal).cwiseMin(kMaxDiagonal) / radius;
    const Eigen::Matrix<double, 6, 1> step = damped.ldlt().solve(-at_x.gradient);
    if (!step.allFinite()) {
      result.ok = false;
      result.message = "the damped normal equations have no finite solution";
      break;
    }
    if (step.norm() <= options.parameter_tolerance * (Norm(x) + options.parameter_tolerance)) break;
    const Pose candidate = Plus(x, step);
    const double model_decrease = -(at_x.gradient.dot(step) + 0.5 * step.dot(at_x.hessian * step));
    const bool evaluated = Linearize(terms, active, loss, candidate, &at_candidate);
    const double gain =
        evaluated && model_decrease > 0.0 ? (at_x.cost - at_candidate.cost) / model_decrease : -1.0;
    if (gain > kMinRelativeDecrease) {
      const double decrease = at_x.cost - at_candidate.cost;
      x = candidate;
      std::swap(at_x, at_candidate);
      radius = std::min(kMaxRadius, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * gain - 1.0, 3)));
      decrease_factor = 2.0;
      if (decrease <= options.function_tolerance * (at_x.cost + decrease)) break;
    } else {
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      if (radius < kMinRadius) break;  // no step lowers the cost: x is the minimum to round-off
    }
  }
  result.final_cost = at_x.cost;
  body_from_map->rotation = x.rotation;
  body_from_map->translation = x.translation;
  return result;
}

}  // namespace perennial::localization

#include "perennial/localization/pose_solver.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <opengv/absolute_pose/NoncentralAbsoluteAdapter.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/absolute_pose/AbsolutePoseSacProblem.hpp>
#include <random>
#include <sstream>

#include "perennial/common/error.h"
#include "perennial/localization/pose_refinement.h"

namespace perennial::localization {

using geometry::Skew;

namespace {

using Clock = std::chrono::steady_clock;
using opengv::sac_problems::absolute_pose::AbsolutePoseSacProblem;

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// GP3P uses three points for the solutions and a fourth to pick one of them.
constexpr int kGp3pSampleSize = 4;

std::string Format(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool Finite(const Eigen::Vector2d& v) { return v.allFinite(); }
bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// OpenGV's absolute-pose problem with two changes that leave RANSAC's result as OpenGV defines
// it: the generator is seeded with our seed (OpenGV seeds it from the clock or with a constant),
// and the score of a correspondence is computed from data laid out once per solve instead of
// through the adapter's virtual accessors (most of RANSAC's time). The score is OpenGV's:
// 1 - cos of the angle between the observed ray and the ray from the camera to the point,
//   1 - (R_body_from_camera f) . d / |d|,   d = R_map_from_body^T (p - t) - c_camera_in_body.
class FastAbsolutePoseProblem final : public AbsolutePoseSacProblem {
 public:
  FastAbsolutePoseProblem(adapter_t& adapter, uint32_t seed, const opengv::points_t& points,
                          std::vector<Eigen::Vector3d> bearings_in_body,
                          std::vector<Eigen::Vector3d> camera_centres_in_body)
      : AbsolutePoseSacProblem(adapter, AbsolutePoseSacProblem::GP3P, /*randomSeed=*/false),
        points_(points),
        bearings_in_body_(std::move(bearings_in_body)),
        camera_centres_in_body_(std::move(camera_centres_in_body)) {
    rng_gen_ = std::make_shared<std::function<int()>>(
        [engine = std::mt19937(seed), distribution = std::uniform_int_distribution<int>(
                                          0, std::numeric_limits<int>::max())]() mutable {
          return distribution(engine);
        });
  }

  void getSelectedDistancesToModel(const model_t& model, const std::vector<int>& indices,
                                   std::vector<double>& scores) const override {
    const Eigen::Matrix3d body_from_map = model.leftCols<3>().transpose();
    const Eigen::Vector3d map_from_body_translation = model.col(3);
    scores.reserve(scores.size() + indices.size());
    for (int i : indices) {
      const Eigen::Vector3d d =
          body_from_map * (points_[i] - map_from_body_translation) - camera_centres_in_body_[i];
      scores.push_back(1.0 - bearings_in_body_[i].dot(d) / d.norm());
    }
  }

 private:
  const opengv::points_t& points_;
  const std::vector<Eigen::Vector3d> bearings_in_body_;
  const std::vector<Eigen::Vector3d> camera_centres_in_body_;
};

opengv::transformation_t ToOpenGv(const geometry::Rigid3d& map_from_body) {
  opengv::transformation_t model;
  model.leftCols<3>() = map_from_body.RotationMatrix();
  model.col(3) = map_from_body.translation;
  return model;
}

// The OpenGV model is map_from_body as [R | t]; nullopt when it is not a finite rotation.
std::optional<geometry::Rigid3d> FromOpenGv(const opengv::transformation_t& model) {
  if (!model.allFinite()) return std::nullopt;
  const Eigen::Matrix3d rotation = model.leftCols<3>();
  if ((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      rotation.determinant() < 0.0) {
    return std::nullopt;
  }
  return geometry::Rigid3d(Eigen::Quaterniond(rotation).normalized(), model.col(3));
}

// What the pose solve works on: the correspondences with a bearing, and the rig's extrinsics.
struct Usable {
  std::vector<uint32_t> index;  // into the input correspondences
  opengv::bearingVectors_t bearings;
  std::vector<int> cameras;
  opengv::points_t points;
};

}  // namespace

bool PoseSolverOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  auto positive = [](double value) { return std::isfinite(value) && value > 0.0; };
  if (!positive(ransac_threshold_px)) return fail("ransac_threshold_px must be positive");
  if (!(ransac_confidence > 0.0 && ransac_confidence < 1.0)) {
    return fail("ransac_confidence must be in (0, 1)");
  }
  if (ransac_max_iterations < 1) return fail("ransac_max_iterations must be at least 1");
  if (!positive(inlier_threshold_px)) return fail("inlier_threshold_px must be positive");
  if (inlier_threshold_px > ransac_threshold_px) {
    return fail("inlier_threshold_px must not exceed ransac_threshold_px");
  }
  if (min_inliers < 1) return fail("min_inliers must be at least 1");
  if (!positive(loss_scale_px)) return fail("loss_scale_px must be positive");
  if (max_refinement_iterations < 1) return fail("max_refinement_iterations must be at least 1");
  if (max_refinement_rounds < 1) return fail("max_refinement_rounds must be at least 1");
  if (!positive(keypoint_sigma_px)) return fail("keypoint_sigma_px must be positive");
  if (!positive(max_position_sigma_m) && max_position_sigma_m != kInfinity) {
    return fail("max_position_sigma_m must be positive");
  }
  if (!positive(max_rotation_sigma_rad) && max_rotation_sigma_rad != kInfinity) {
    return fail("max_rotation_sigma_rad must be positive");
  }
  if (!(ambiguous_prior_share >= 0.0 && ambiguous_prior_share <= 1.0)) {
    return fail("ambiguous_prior_share must be in [0, 1] (0: off)");
  }
  return true;
}

std::string_view PoseStatusName(PoseStatus status) {
  switch (status) {
    case PoseStatus::kSuccess:
      return "success";
    case PoseStatus::kTooFewCorrespondences:
      return "too-few-correspondences";
    case PoseStatus::kRansacFailed:
      return "ransac-failed";
    case PoseStatus::kTooFewInliers:
      return "too-few-inliers";
    case PoseStatus::kRefinementFailed:
      return "refinement-failed";
    case PoseStatus::kDegenerate:
      return "degenerate";
  }
  return "unknown";
}

double MaxRadiansPerPixel(const geometry::CameraRig& rig) {
  if (rig.empty()) throw InputError("MaxRadiansPerPixel: the camera rig is empty");
  // The principal point (where a pinhole's pixels subtend the most) and a 33 x 33 grid: the angle
  // per pixel varies smoothly, so a finer grid changes the maximum by far less than the
  // threshold's own uncertainty.
  constexpr int kSamples = 33;
  double max_angle = 0.0;
  for (const geometry::RigCamera& rig_camera : rig) {
    const geometry::Camera& camera = rig_camera.camera;
    std::vector<Eigen::Vector2d> pixels = {
        Eigen::Vector2d(camera.parameters().cx, camera.parameters().cy)};
    for (int iy = 0; iy < kSamples; ++iy) {
      for (int ix = 0; ix < kSamples; ++ix) {
        pixels.emplace_back((camera.width() - 2.0) * ix / (kSamples - 1),
                            (camera.height() - 2.0) * iy / (kSamples - 1));
      }
    }
    for (const Eigen::Vector2d& pixel : pixels) {
      const auto ray = camera.Unproject(pixel);
      if (!ray) continue;
      for (const Eigen::Vector2d& step : {Eigen::Vector2d(1.0, 0.0), Eigen::Vector2d(0.0, 1.0)}) {
        const auto next = camera.Unproject(pixel + step);
        if (!next) continue;
        max_angle = std::max(max_angle, std::atan2(ray->cross(*next).norm(), ray->dot(*next)));
      }
    }
  }
  if (!(max_angle > 0.0))
    throw InputError("MaxRadiansPerPixel: no camera pixel can be unprojected");
  return max_angle;
}

double RansacAngularThreshold(double pixels, const geometry::CameraRig& rig) {
  if (!(std::isfinite(pixels) && pixels > 0.0)) {
    throw InputError("RansacAngularThreshold: the pixel threshold must be positive");
  }
  const double angle = std::min(pixels * MaxRadiansPerPixel(rig), std::numbers::pi);
  return 1.0 - std::cos(angle);
}

PoseSolver::PoseSolver(const geometry::CameraRig& rig, const PoseSolverOptions& options)
    : rig_(rig), options_(options) {
  if (rig_.empty()) throw InputError("PoseSolver: the camera rig is empty");
  std::string why;
  if (!options_.Check(&why)) throw InputError("PoseSolver: bad options: " + why);
  ransac_angular_threshold_ = RansacAngularThreshold(options_.ransac_threshold_px, rig_);
}

PoseSolverSummary PoseSolver::Solve(
    std::span<const PoseCorrespondence> correspondences,
    const std::optional<geometry::Rigid3d>& prior_map_from_body) const {
  const Clock::time_point start = Clock::now();
  const size_t n = correspondences.size();
  for (size_t i = 0; i < n; ++i) {
    const PoseCorrespondence& c = correspondences[i];
    if (c.camera_index >= rig_.size()) {
      throw InputError("PoseSolver: correspondence " + std::to_string(i) + " has camera index " +
                       std::to_string(c.camera_index) + " but the rig has " +
                       std::to_string(rig_.size()) + " cameras");
    }
    if (!Finite(c.pixel) || !Finite(c.point_in_map)) {
      throw InputError("PoseSolver: correspondence " + std::to_string(i) +
                       " has a non-finite pixel or map point");
    }
  }
  if (prior_map_from_body && (!prior_map_from_body->translation.allFinite() ||
                              !prior_map_from_body->rotation.coeffs().allFinite() ||
                              std::abs(prior_map_from_body->rotation.norm() - 1.0) > 1e-6)) {
    throw InputError("PoseSolver: the prior map_from_body is not a finite rigid transform");
  }

  PoseSolverSummary summary;
  summary.inlier_mask.assign(n, false);
  const int needed = std::max(options_.min_inliers, kGp3pSampleSize);
  auto fail = [&](PoseStatus status, const std::string& reason) {
    summary.status = status;
    summary.reason = reason;
    summary.inlier_mask.assign(n, false);
    summary.inliers.clear();
    return summary;
  };

  Usable usable;
  for (size_t i = 0; i < n; ++i) {
    const PoseCorrespondence& c = correspondences[i];
    const auto bearing = rig_.at(c.camera_index).camera.Unproject(c.pixel);
    if (!bearing) continue;
    usable.index.push_back(static_cast<uint32_t>(i));
    usable.bearings.push_back(*bearing);
    usable.cameras.push_back(static_cast<int>(c.camera_index));
    usable.points.push_back(c.point_in_map);
  }
  summary.num_usable = static_cast<int>(usable.index.size());
  if (summary.num_usable < needed) {
    summary.ransac_seconds = SecondsSince(start);
    return fail(PoseStatus::kTooFewCorrespondences,
                std::to_string(summary.num_usable) + " usable correspondences (of " +
                    std::to_string(n) + "), at least " + std::to_string(needed) + " needed");
  }

  // ---- initialization: GP3P in RANSAC, and the prior as one more hypothesis ----
  opengv::translations_t camera_offsets;
  opengv::rotations_t camera_rotations;
  std::vector<geometry::Rigid3d> camera_from_body;
  for (const geometry::RigCamera& rig_camera : rig_) {
    camera_offsets.push_back(rig_camera.body_from_camera.translation);
    camera_rotations.push_back(rig_camera.body_from_camera.RotationMatrix());
    camera_from_body.push_back(rig_camera.body_from_camera.Inverse());
  }
  opengv::absolute_pose::NoncentralAbsoluteAdapter adapter(
      usable.bearings, usable.cameras, usable.points, camera_offsets, camera_rotations);
  opengv::sac::Ransac<AbsolutePoseSacProblem> ransac(
      options_.ransac_max_iterations, ransac_angular_threshold_, options_.ransac_confidence);
  std::vector<Eigen::Vector3d> bearings_in_body, camera_centres_in_body;
  bearings_in_body.reserve(usable.index.size());
  camera_centres_in_body.reserve(usable.index.size());
  for (size_t u = 0; u < usable.index.size(); ++u) {
    bearings_in_body.push_back(camera_rotations[usable.cameras[u]] * usable.bearings[u]);
    camera_centres_in_body.push_back(camera_offsets[usable.cameras[u]]);
  }
  auto problem = std::make_shared<FastAbsolutePoseProblem>(
      adapter, options_.random_seed, usable.points, std::move(bearings_in_body),
      std::move(camera_centres_in_body));
  ransac.sac_model_ = problem;

  std::optional<geometry::Rigid3d> hypothesis;
  std::vector<int> hypothesis_inliers;  // into `usable`
  if (ransac.computeModel(0)) {
    hypothesis = FromOpenGv(ransac.model_coefficients_);
    if (hypothesis) hypothesis_inliers = ransac.inliers_;
  }
  summary.ransac_iterations = ransac.iterations_;
  if (prior_map_from_body) {
    std::vector<int> prior_inliers;
    problem->selectWithinDistance(ToOpenGv(*prior_map_from_body), ransac_angular_threshold_,
                                  prior_inliers);
    if (!hypothesis || prior_inliers.size() > hypothesis_inliers.size()) {
      hypothesis = *prior_map_from_body;
      hypothesis_inliers = std::move(prior_inliers);
      summary.initialized_from_prior = true;
    }
  }
  summary.ransac_inliers = static_cast<int>(hypothesis_inliers.size());
  summary.ransac_seconds = SecondsSince(start);
  if (hypothesis) summary.map_from_body = *hypothesis;
  if (summary.ransac_inliers < needed) {
    return fail(PoseStatus::kRansacFailed,
                "the best hypothesis has " + std::to_string(summary.ransac_inliers) +
                    " inliers within " + Format(options_.ransac_threshold_px) + " px (of " +
                    std::to_string(summary.num_usable) + " usable correspondences, " +
                    std::to_string(summary.ransac_iterations) + " RANSAC iterations), at least " +
                    std::to_string(needed) + " needed");
  }

  // ---- refinement and re-classification ----
  const Clock::time_point refine_start = Clock::now();
  geometry::Rigid3d body_from_map = hypothesis->Inverse();
  std::vector<ReprojectionTerm> terms(summary.num_usable);
  for (int u = 0; u < summary.num_usable; ++u) {
    const PoseCorrespondence& c = correspondences[usable.index[u]];
    ReprojectionTerm& term = terms[u];
    term.camera = &rig_.at(c.camera_index).camera;
    term.camera_from_body_rotation = camera_from_body[c.camera_index].RotationMatrix();
    term.camera_from_body_translation = camera_from_body[c.camera_index].translation;
    term.point_in_map = c.point_in_map;
    term.pixel = c.pixel;
  }
  Eigen::Matrix3d body_from_map_rotation = body_from_map.RotationMatrix();
  auto residual_of = [&](int u, Eigen::Vector2d* residual) {
    return TermResidual(terms[u], body_from_map_rotation, body_from_map.translation, residual);
  };
  auto classify = [&]() {
    std::vector<int> inliers;
    Eigen::Vector2d residual;
    for (int u = 0; u < summary.num_usable; ++u) {
      if (residual_of(u, &residual) && residual.norm() <= options_.inlier_threshold_px) {
        inliers.push_back(u);
      }
    }
    return inliers;
  };

  std::vector<int> inliers = hypothesis_inliers;
  if (options_.refine) {
    PoseRefinementOptions refinement;
    refinement.loss = options_.loss;
    refinement.loss_scale_px = options_.loss_scale_px;
    refinement.max_iterations = options_.max_refinement_iterations;
    // Noisy input stops on the relative cost change (1e-6) after 2-3 steps. Exact input keeps
    // shrinking the cost by orders of magnitude per step, so it stops on the step size instead:
    // 1e-8 relative to poses ~300 m from the map origin left 6e-8 m of error in the tests; 1e-12
    // lets it reach round-off at no measurable cost.
    refinement.parameter_tolerance = 1e-12;
    for (int round = 0; round < options_.max_refinement_rounds; ++round) {
      std::vector<int> active;
      active.reserve(inliers.size());
      Eigen::Vector2d residual;
      for (int u : inliers) {
        if (residual_of(u, &residual)) active.push_back(u);  // no residual at the start: none to refine
      }
      if (static_cast<int>(active.size()) < needed) {  // most inliers project outside the model: reported below
        inliers = classify();
        break;
      }
      const PoseRefinementResult refined = RefinePose(terms, active, refinement, &body_from_map);
      body_from_map_rotation = body_from_map.RotationMatrix();
      ++summary.refinement_rounds;
      summary.refinement_iterations += refined.iterations;
      summary.final_cost = refined.final_cost;
      if (!refined.ok || !body_from_map.rotation.coeffs().allFinite() || !body_from_map.translation.allFinite()) {
        summary.refinement_seconds = SecondsSince(refine_start);
        return fail(PoseStatus::kRefinementFailed, "the refinement failed: " + refined.message);
      }
      std::vector<int> reclassified = classify();
      const bool changed = reclassified != inliers;
      inliers = std::move(reclassified);
      if (!changed) break;
    }
  } else {
    inliers = classify();
  }
  summary.map_from_body = body_from_map.Inverse();

  // ---- inlier statistics and observability ----
  double squared_sum = 0.0;
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  for (int u : inliers) {
    const PoseCorrespondence& c = correspondences[usable.index[u]];
    Eigen::Vector2d residual;
    residual_of(u, &residual);
    squared_sum += residual.squaredNorm();
    // Perturbations: rotation on the body side (map_from_body * exp(w)), position in the map
    // frame; d point_in_body = [point_in_body]x w - R^T dc.
    const Eigen::Vector3d point_in_body = summary.map_from_body.Inverse() * c.point_in_map;
    const geometry::Rigid3d& camera_from_body_c = camera_from_body[c.camera_index];
    Eigen::Matrix<double, 2, 3> d_pixel_d_camera;
    rig_.at(c.camera_index).camera.Project(camera_from_body_c * point_in_body, &d_pixel_d_camera);
    const Eigen::Matrix<double, 2, 3> d_pixel_d_body =
        d_pixel_d_camera * camera_from_body_c.RotationMatrix();
    Eigen::Matrix<double, 2, 6> jacobian;
    jacobian.leftCols<3>() = d_pixel_d_body * Skew(point_in_body);
    jacobian.rightCols<3>() = -d_pixel_d_body * body_from_map_rotation;
    information += jacobian.transpose() * jacobian;
  }
  for (int u : inliers) {
    summary.inlier_mask[usable.index[u]] = true;
    summary.inliers.push_back(usable.index[u]);
  }
  const int num_inliers = static_cast<int>(inliers.size());
  summary.inlier_rms_px = num_inliers > 0 ? std::sqrt(squared_sum / num_inliers) : 0.0;
  summary.refinement_seconds = SecondsSince(refine_start);
  std::ostringstream digest;
  digest << num_inliers << " inliers of " << n << " correspondences, rms " << summary.inlier_rms_px
         << " px";
  if (num_inliers < needed) {
    const std::string reason = digest.str() + "; at least " + std::to_string(needed) + " needed";
    summary.status = PoseStatus::kTooFewInliers;
    summary.reason = reason;
    return summary;
  }

  // The noise the inliers show, per pixel coordinate, against the one assumed: 2n residuals,
  // 6 unknowns (num_inliers >= needed >= 4, so the degrees of freedom are positive).
  const double sigma_sq = options_.keypoint_sigma_px * options_.keypoint_sigma_px;
  summary.variance_factor = std::max(1.0, squared_sum / (2.0 * num_inliers - 6.0) / sigma_sq);
  information /= sigma_sq * summary.variance_factor;
  summary.position_sigma_m = kInfinity;
  summary.rotation_sigma_rad = kInfinity;
  summary.covariance.setConstant(kInfinity);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen(information);
  if (eigen.info() == Eigen::Success && eigen.eigenvalues()(0) > 1e-12 * eigen.eigenvalues()(5)) {
    summary.covariance = information.inverse();
    const Eigen::Matrix<double, 6, 6>& covariance = summary.covariance;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> rotation_eigen(
        covariance.topLeftCorner<3, 3>(), Eigen::EigenvaluesOnly);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> position_eigen(
        covariance.bottomRightCorner<3, 3>(), Eigen::EigenvaluesOnly);
    summary.rotation_sigma_rad = std::sqrt(std::max(0.0, rotation_eigen.eigenvalues()(2)));
    summary.position_sigma_m = std::sqrt(std::max(0.0, position_eigen.eigenvalues()(2)));
  }
  digest << ", sigma " << summary.position_sigma_m << " m / " << summary.rotation_sigma_rad
         << " rad (variance factor " << summary.variance_factor << ")";
  if (!(summary.position_sigma_m <= options_.max_position_sigma_m) ||
      !(summary.rotation_sigma_rad <= options_.max_rotation_sigma_rad)) {
    summary.status = PoseStatus::kDegenerate;
    summary.reason = "the inliers do not constrain the pose: " + digest.str() + " (bounds " +
                     Format(options_.max_position_sigma_m) + " m / " +
                     Format(options_.max_rotation_sigma_rad) + " rad)";
    return summary;
  }
  if (prior_map_from_body) {
    // The second hypothesis: how many correspondences the prior itself explains.
    const geometry::Rigid3d prior_body_from_map = prior_map_from_body->Inverse();
    const Eigen::Matrix3d prior_rotation = prior_body_from_map.RotationMatrix();
    summary.prior_support = 0;
    Eigen::Vector2d residual;
    for (int u = 0; u < summary.num_usable; ++u) {
      if (TermResidual(terms[u], prior_rotation, prior_body_from_map.translation, &residual) &&
          residual.norm() <= options_.inlier_threshold_px) {
        ++summary.prior_support;
      }
    }
    const double moved = (summary.map_from_body.translation - prior_map_from_body->translation).norm();
    if (options_.ambiguous_prior_share > 0.0 && moved > kFalseLocalizationM &&
        summary.prior_support >= options_.ambiguous_prior_share * num_inliers) {
      summary.status = PoseStatus::kDegenerate;
      summary.reason = "ambiguous: the prior, " + Format(moved) + " m away, keeps " +
                       std::to_string(summary.prior_support) + " correspondences within " +
                       Format(options_.inlier_threshold_px) + " px against the pose's " + digest.str();
      return summary;
    }
  }
  summary.status = PoseStatus::kSuccess;
  summary.reason = digest.str();
  return summary;
}

}  // namespace perennial::localization

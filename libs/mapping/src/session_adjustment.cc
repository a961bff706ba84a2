#include "session_adjustment.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>

#include "perennial/common/error.h"
#include "perennial/localization/pose_solver_residual.h"
#include "perennial/localization/prior.h"

namespace perennial::mapping {

namespace {

template <int kCols>
Eigen::Map<Eigen::Matrix<double, 2, kCols, Eigen::RowMajor>> RowMajor(double* data) {
  return Eigen::Map<Eigen::Matrix<double, 2, kCols, Eigen::RowMajor>>(data);
}

// body_from_map of one vertex as the pose solver parameterizes it (quaternion x, y, z, w).
struct PoseBlock {
  std::array<double, 4> rotation{};
  std::array<double, 3> translation{};
  bool in_problem = false;

  static PoseBlock From(const geometry::Rigid3d& map_from_body) {
    const geometry::Rigid3d body_from_map = map_from_body.Inverse().Normalized();
    PoseBlock b;
    const Eigen::Vector4d q = body_from_map.rotation.coeffs();
    std::copy(q.data(), q.data() + 4, b.rotation.begin());
    std::copy(body_from_map.translation.data(), body_from_map.translation.data() + 3, b.translation.begin());
    return b;
  }
  geometry::Rigid3d MapFromBody() const {
    const Eigen::Quaterniond q(rotation[3], rotation[0], rotation[1], rotation[2]);
    return geometry::Rigid3d(q.normalized(), Eigen::Vector3d(translation.data())).Inverse();
  }
};

// A keypoint of a vertex's camera seeing a fixed (existing) landmark: the pose is the parameter.
class FixedPointCost final : public ceres::SizedCostFunction<2, 4, 3> {
 public:
  FixedPointCost(const geometry::RigCamera& camera, const Eigen::Vector3d& point_in_map, const Eigen::Vector2d& pixel)
      : camera_(camera.camera), camera_from_body_(camera.body_from_camera.Inverse()), point_(point_in_map),
        pixel_(pixel) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    Eigen::Vector2d residual;
    Eigen::Matrix<double, 2, 4> jr;
    Eigen::Matrix<double, 2, 3> jt;
    const bool want_r = jacobians != nullptr && jacobians[0] != nullptr;
    const bool want_t = jacobians != nullptr && jacobians[1] != nullptr;
    if (!localization::PoseReprojectionResidual(camera_, camera_from_body_, point_, pixel_, parameters[0],
                                                parameters[1], &residual, want_r ? &jr : nullptr,
                                                want_t ? &jt : nullptr)) {
      return false;
    }
    residuals[0] = residual.x();
    residuals[1] = residual.y();
    if (want_r) RowMajor<4>(jacobians[0]) = jr;
    if (want_t) RowMajor<3>(jacobians[1]) = jt;
    return true;
  }

 private:
  const geometry::Camera& camera_;
  geometry::Rigid3d camera_from_body_;
  Eigen::Vector3d point_;
  Eigen::Vector2d pixel_;
};

// A keypoint seeing a new landmark: pose and point are parameters.
class FreePointCost final : public ceres::SizedCostFunction<2, 4, 3, 3> {
 public:
  FreePointCost(const geometry::RigCamera& camera, const Eigen::Vector2d& pixel)
      : camera_(camera.camera), camera_from_body_(camera.body_from_camera.Inverse()), pixel_(pixel) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> point(parameters[2]);
    Eigen::Vector2d residual;
    Eigen::Matrix<double, 2, 4> jr;
    Eigen::Matrix<double, 2, 3> jt;
    const bool want_r = jacobians != nullptr && jacobians[0] != nullptr;
    const bool want_t = jacobians != nullptr && jacobians[1] != nullptr;
    const bool want_p = jacobians != nullptr && jacobians[2] != nullptr;
    if (!localization::PoseReprojectionResidual(camera_, camera_from_body_, point, pixel_, parameters[0],
                                                parameters[1], &residual, want_r ? &jr : nullptr,
                                                want_t ? &jt : nullptr)) {
      return false;
    }
    residuals[0] = residual.x();
    residuals[1] = residual.y();
    if (want_r) RowMajor<4>(jacobians[0]) = jr;
    if (want_t) RowMajor<3>(jacobians[1]) = jt;
    if (want_p) {
      // d(pixel)/d(point_in_map) = d(pixel)/d(point_in_camera) * R_camera_from_body * R_body_from_map.
      const Eigen::Quaterniond q =
          Eigen::Quaterniond(parameters[0][3], parameters[0][0], parameters[0][1], parameters[0][2]).normalized();
      const Eigen::Vector3d in_body = q * Eigen::Vector3d(point) + Eigen::Vector3d(parameters[1]);
      Eigen::Matrix<double, 2, 3> d_pixel;
      const geometry::Projection p = camera_.Project(camera_from_body_ * in_body, &d_pixel);
      if (p.status != geometry::ProjectionStatus::kValid && p.status != geometry::ProjectionStatus::kOutsideImage) {
        return false;
      }
      RowMajor<3>(jacobians[2]) =
          d_pixel * camera_from_body_.RotationMatrix() * q.toRotationMatrix();
    }
    return true;
  }

 private:
  const geometry::Camera& camera_;
  geometry::Rigid3d camera_from_body_;
  Eigen::Vector2d pixel_;
};

// The wheel odometry's body(i)_from_body(j) between consecutive vertices, as a 6-vector of
// rotation (2 * vector part of the error quaternion, radians for small angles) and translation
// error, each divided by its sigma.
struct OdometryCost {
  OdometryCost(const geometry::Rigid3d& measured, double sigma_translation_m, double sigma_rotation_rad)
      : measured_inverse(measured.Inverse()), inv_sigma_t(1.0 / sigma_translation_m),
        inv_sigma_r(1.0 / sigma_rotation_rad) {}

  template <typename T>
  bool operator()(const T* qi, const T* ti, const T* qj, const T* tj, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_i(qi);
    const Eigen::Map<const Eigen::Quaternion<T>> q_j(qj);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_i(ti);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_j(tj);
    // body_i_from_body_j = body_i_from_map * map_from_body_j.
    const Eigen::Quaternion<T> q_rel = q_i * q_j.conjugate();
    const Eigen::Matrix<T, 3, 1> t_rel = t_i - q_rel * t_j;
    const Eigen::Quaternion<T> m_q = measured_inverse.rotation.cast<T>();
    Eigen::Quaternion<T> q_err = m_q * q_rel;
    const Eigen::Matrix<T, 3, 1> t_err = m_q * t_rel + measured_inverse.translation.cast<T>();
    if (q_err.w() < T(0)) q_err.coeffs() = -q_err.coeffs();
    for (int a = 0; a < 3; ++a) {
      residuals[a] = T(2.0 * inv_sigma_r) * q_err.vec()[a];
      residuals[3 + a] = T(inv_sigma_t) * t_err[a];
    }
    return true;
  }

  geometry::Rigid3d measured_inverse;
  double inv_sigma_t;
  double inv_sigma_r;
};

// Reprojection error (pixels) of a point for a vertex pose, and whether it lies within the depth
// bounds along the keypoint's ray; nullopt when the point does not project.
struct Reprojection {
  double error_px = 0.0;
  double depth_m = 0.0;
};
std::optional<Reprojection> Reproject(const geometry::RigCamera& camera, const geometry::Rigid3d& map_from_body,
                                      const Eigen::Vector3d& point_in_map, const Eigen::Vector2d& pixel) {
  const Eigen::Vector3d in_camera = (map_from_body * camera.body_from_camera).Inverse() * point_in_map;
  const geometry::Projection p = camera.camera.Project(in_camera);
  if (p.status != geometry::ProjectionStatus::kValid && p.status != geometry::ProjectionStatus::kOutsideImage) {
    return std::nullopt;
  }
  const std::optional<Eigen::Vector3d> bearing = camera.camera.Unproject(pixel);
  return Reprojection{(p.pixel - pixel).norm(), bearing ? in_camera.dot(*bearing) : in_camera.z()};
}

const Eigen::Vector3d& PointOf(const map::Map& map, const map::RichSessionInput& input,
                               const map::NewObservation& o) {
  if (o.landmark.is_new()) return input.landmarks.at(o.landmark.new_index()).position_in_map;
  const map::Landmark* l = map.FindLandmark(o.landmark.existing_id());
  if (l == nullptr) {
    throw InputError("session adjustment: landmark " + std::to_string(o.landmark.existing_id().value()) +
                     " is not in the map");
  }
  return l->position_in_map;
}

double ReprojectionRms(const geometry::CameraRig& rig, const map::Map& map, const map::RichSessionInput& input) {
  double sum = 0.0;
  size_t n = 0;
  for (const map::NewObservation& o : input.observations) {
    const auto r = Reproject(rig.at(static_cast<size_t>(o.camera.value())), input.vertices[o.vertex].map_from_body,
                             PointOf(map, input, o), Eigen::Vector2d(o.x, o.y));
    if (!r) continue;
    sum += r->error_px * r->error_px;
    ++n;
  }
  return n == 0 ? 0.0 : std::sqrt(sum / static_cast<double>(n));
}

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

bool AdjustmentOptions::Check(std::string* why) const {
  auto fail = [why](const char* text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (!(huber_px > 0.0) || !std::isfinite(huber_px)) return fail("adjustment huber_px must be finite and > 0");
  if (max_iterations < 0) return fail("adjustment max_iterations must be >= 0");
  if (!(odometry_translation_sigma_m > 0.0) || !std::isfinite(odometry_translation_sigma_m)) {
    return fail("adjustment odometry_translation_sigma_m must be finite and > 0");
  }
  if (!(odometry_translation_sigma_fraction >= 0.0) || !std::isfinite(odometry_translation_sigma_fraction)) {
    return fail("adjustment odometry_translation_sigma_fraction must be finite and >= 0");
  }
  if (!(odometry_rotation_sigma_deg > 0.0) || !std::isfinite(odometry_rotation_sigma_deg)) {
    return fail("adjustment odometry_rotation_sigma_deg must be finite and > 0");
  }
  return true;
}

AdjustmentSummary AdjustSession(const geometry::CameraRig& rig, const map::Map& map,
                                const std::vector<msg::WheelOdometry>& odometry, const AdjustmentOptions& options,
                                map::RichSessionInput* input) {
  const auto start = std::chrono::steady_clock::now();
  AdjustmentSummary summary;
  for (const map::NewObservation& o : input->observations) {
    if (o.camera.value() < 0 || static_cast<size_t>(o.camera.value()) >= rig.size()) {
      throw InputError("session adjustment: camera " + std::to_string(o.camera.value()) + " outside the rig of " +
                       std::to_string(rig.size()));
    }
    (void)PointOf(map, *input, o);
  }
  summary.initial_rms_px = summary.final_rms_px = ReprojectionRms(rig, map, *input);
  if (!options.enabled || options.max_iterations == 0 || input->observations.empty()) {
    summary.message = options.enabled ? "nothing to adjust" : "disabled";
    summary.seconds = Seconds(start);
    return summary;
  }

  std::vector<PoseBlock> poses;
  poses.reserve(input->vertices.size());
  for (const map::NewVertex& v : input->vertices) poses.push_back(PoseBlock::From(v.map_from_body));
  std::vector<Eigen::Vector3d> points;
  points.reserve(input->landmarks.size());
  for (const map::NewLandmark& l : input->landmarks) points.push_back(l.position_in_map);

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss huber(options.huber_px);
  ceres::EigenQuaternionManifold quaternion;
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  auto use_pose = [&](uint32_t v) {
    PoseBlock& p = poses[v];
    if (!p.in_problem) {
      problem.AddParameterBlock(p.rotation.data(), 4, &quaternion);
      problem.AddParameterBlock(p.translation.data(), 3);
      ordering->AddElementToGroup(p.rotation.data(), 1);
      ordering->AddElementToGroup(p.translation.data(), 1);
      p.in_problem = true;
    }
    return &p;
  };
  std::vector<bool> point_used(points.size(), false);
  for (const map::NewObservation& o : input->observations) {
    const geometry::RigCamera& camera = rig.at(static_cast<size_t>(o.camera.value()));
    const Eigen::Vector2d pixel(o.x, o.y);
    PoseBlock* pose = use_pose(o.vertex);
    if (o.landmark.is_new()) {
      double* point = points[o.landmark.new_index()].data();
      if (!point_used[o.landmark.new_index()]) {
        problem.AddParameterBlock(point, 3);
        ordering->AddElementToGroup(point, 0);
        point_used[o.landmark.new_index()] = true;
      }
      problem.AddResidualBlock(new FreePointCost(camera, pixel), &huber, pose->rotation.data(),
                               pose->translation.data(), point);
      ++summary.residuals_new;
    } else {
      problem.AddResidualBlock(new FixedPointCost(camera, PointOf(map, *input, o), pixel), &huber,
                               pose->rotation.data(), pose->translation.data());
      ++summary.residuals_existing;
    }
  }
  if (options.use_odometry && !odometry.empty()) {
    const localization::OdometryIntegrator integrator(odometry);
    const double sigma_r = options.odometry_rotation_sigma_deg * std::numbers::pi / 180.0;
    for (uint32_t v = 1; v < input->vertices.size(); ++v) {
      if (!poses[v - 1].in_problem && !poses[v].in_problem) continue;
      const auto motion = integrator.Motion(input->vertices[v - 1].stamp_ns, input->vertices[v].stamp_ns);
      if (!motion) continue;
      const double sigma_t =
          options.odometry_translation_sigma_m + options.odometry_translation_sigma_fraction * motion->translation.norm();
      PoseBlock* a = use_pose(v - 1);
      PoseBlock* b = use_pose(v);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<OdometryCost, 6, 4, 3, 4, 3>(
                                   new OdometryCost(*motion, sigma_t, sigma_r)),
                               nullptr, a->rotation.data(), a->translation.data(), b->rotation.data(),
                               b->translation.data());
      ++summary.residuals_odometry;
    }
  }
  if (summary.residuals_existing == 0) {
    // Without a fixed landmark nothing ties the session to the map frame: hold its first vertex.
    for (PoseBlock& p : poses) {
      if (!p.in_problem) continue;
      problem.SetParameterBlockConstant(p.rotation.data());
      problem.SetParameterBlockConstant(p.translation.data());
      break;
    }
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_SCHUR;
  solver_options.linear_solver_ordering = ordering;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.num_threads = 1;
  std::string invalid;
  if (!solver_options.IsValid(&invalid)) solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &problem, &ceres_summary);
  summary.ran = true;
  summary.message = ceres_summary.message;
  summary.iterations = static_cast<int>(ceres_summary.iterations.size());

  if (ceres_summary.IsSolutionUsable()) {
    for (size_t v = 0; v < poses.size(); ++v) {
      if (!poses[v].in_problem) continue;
      const geometry::Rigid3d adjusted = poses[v].MapFromBody();
      if (!adjusted.translation.allFinite() || !adjusted.rotation.coeffs().allFinite()) continue;
      summary.max_vertex_shift_m = std::max(
          summary.max_vertex_shift_m, (adjusted.translation - input->vertices[v].map_from_body.translation).norm());
      input->vertices[v].map_from_body = adjusted;
    }
    for (size_t i = 0; i < points.size(); ++i) {
      if (point_used[i] && points[i].allFinite()) input->landmarks[i].position_in_map = points[i];
    }
  } else {
    summary.message = "not applied: " + summary.message;
  }
  summary.final_rms_px = ReprojectionRms(rig, map, *input);
  summary.seconds = Seconds(start);
  return summary;
}

void RecheckSession(const geometry::CameraRig& rig, const map::Map& map, const TriangulationOptions& triangulation,
                    map::RichSessionInput* input, AdjustmentSummary* summary) {
  std::vector<map::NewObservation> kept;
  kept.reserve(input->observations.size());
  std::vector<uint32_t> count(input->landmarks.size(), 0);
  for (const map::NewObservation& o : input->observations) {
    const auto r = Reproject(rig.at(static_cast<size_t>(o.camera.value())), input->vertices[o.vertex].map_from_body,
                             PointOf(map, *input, o), Eigen::Vector2d(o.x, o.y));
    const bool ok = r && r->error_px <= triangulation.max_reprojection_px && r->depth_m >= triangulation.min_depth_m &&
                    r->depth_m <= triangulation.max_depth_m;
    if (!ok) {
      ++summary->dropped_observations;
      continue;
    }
    if (o.landmark.is_new()) ++count[o.landmark.new_index()];
    kept.push_back(o);
  }
  std::vector<int64_t> renumber(input->landmarks.size(), -1);
  std::vector<map::NewLandmark> landmarks;
  for (size_t i = 0; i < input->landmarks.size(); ++i) {
    if (count[i] < 2) {
      ++summary->dropped_landmarks;
      continue;
    }
    renumber[i] = static_cast<int64_t>(landmarks.size());
    landmarks.push_back(std::move(input->landmarks[i]));
  }
  input->observations.clear();
  for (map::NewObservation& o : kept) {
    if (o.landmark.is_new()) {
      const int64_t index = renumber[o.landmark.new_index()];
      if (index < 0) {
        ++summary->dropped_observations;
        continue;
      }
      o.landmark = map::LandmarkRef::New(static_cast<uint32_t>(index));
    }
    input->observations.push_back(o);
  }
  input->landmarks = std::move(landmarks);
}

}  // namespace perennial::mapping

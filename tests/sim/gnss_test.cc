// The GNSS receiver and the GNSS/INS reference trajectory of the simulator, asserted on the
// models themselves (sim/gnss.h) over a long stretch of time, where the sample statistics settle.
#include <gtest/gtest.h>

#include <cmath>

#include "perennial/sim/gnss.h"

namespace perennial::sim {
namespace {

// 20,000 s at 5 Hz: 100,000 fixes, about 290 outage cycles (60 s gap + 8 s outage on average).
constexpr double kDurationS = 20000.0;

TEST(Gnss, FixErrorsAndOutagesHaveTheDocumentedSizes) {
  const GnssOptions o;  // the defaults: scenario.h documents them
  Rng rng(HashWords({42, 1}));
  const GnssModel model(o, kDurationS, rng);
  double sum2_xy = 0.0, sum2_z = 0.0, sum2_step = 0.0;
  size_t fixes = 0, steps = 0, slots = 0;
  std::optional<Eigen::Vector3d> previous;
  const Eigen::Vector3d truth(100.0, -50.0, 2.0);
  for (double t = 0.0; t < kDurationS; t += 1.0 / o.rate_hz, ++slots) {
    const auto fix = model.Fix(t, truth, rng);
    if (fix) {
      const Eigen::Vector3d e = *fix - truth;
      sum2_xy += e.head<2>().squaredNorm();
      sum2_z += e.z() * e.z();
      ++fixes;
      if (previous) {
        sum2_step += (*fix - *previous).head<2>().squaredNorm();
        steps += 2;
      }
    }
    previous = fix;
  }
  // Per axis the slow error (bias_std_m) and the white noise (noise_std_m) add in quadrature: the
  // smooth noise has unit variance averaged over time, and 20,000 s hold at least 100 of its
  // longest wavelength (200 s), so the sample RMS is within a few per cent; 5 % is the bound.
  const double expected_xy = std::hypot(o.bias_std_m, o.noise_std_m);
  EXPECT_NEAR(std::sqrt(sum2_xy / (2.0 * static_cast<double>(fixes))), expected_xy, 0.05 * expected_xy);
  EXPECT_NEAR(std::sqrt(sum2_z / static_cast<double>(fixes)), o.vertical_std_m, 0.05 * o.vertical_std_m);
  // Between two fixes 0.2 s apart the slow error barely moves: at the fastest wavelength (20 s)
  // its RMS step is at most bias_std_m x 2 pi / 20 x 0.2 = 0.094 m, which adds under 2 % to the
  // sqrt(2) noise_std_m of two independent white draws. So the step is the white noise twice.
  EXPECT_NEAR(std::sqrt(sum2_step / static_cast<double>(steps)) / std::sqrt(2.0), o.noise_std_m, 0.05 * o.noise_std_m);
  // Outages: a share of time of outage_mean_s / (60 / outages_per_min + outage_mean_s) = 8 / 68 =
  // 0.118; over ~290 cycles its standard error is 0.0085 (delta method over the exponential gap and
  // length sums), and 0.025 is three of them.
  const double share = 1.0 - static_cast<double>(fixes) / static_cast<double>(slots);
  EXPECT_NEAR(share, o.outage_mean_s / (60.0 / o.outages_per_min + o.outage_mean_s), 0.025);
  EXPECT_GT(model.outages().size(), 200u);
  for (const auto& [start, end] : model.outages()) EXPECT_TRUE(model.InOutage(0.5 * (start + end)));
}

TEST(Gnss, WithoutOutagesEveryFixComesAndWithoutNoiseItIsTheTruth) {
  GnssOptions o;
  o.outages_per_min = 0.0;
  o.bias_std_m = o.noise_std_m = o.vertical_std_m = 0.0;
  Rng rng(7);
  const GnssModel model(o, 600.0, rng);
  EXPECT_TRUE(model.outages().empty());
  const Eigen::Vector3d truth(1.0, 2.0, 3.0);
  for (double t = 0.0; t < 600.0; t += 0.2) {
    const auto fix = model.Fix(t, truth, rng);
    ASSERT_TRUE(fix.has_value()) << t;
    EXPECT_EQ(*fix, truth);
  }
}

TEST(Reference, PoseErrorsHaveTheDocumentedSizes) {
  const ReferenceOptions o;
  Rng rng(HashWords({42, 2}));
  const ReferenceModel model(o, rng);
  const geometry::Rigid3d truth(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                                Eigen::Vector3d(10.0, 20.0, 0.0));
  double sum2_p = 0.0, sum2_yaw = 0.0, max_axis = 0.0;
  size_t n = 0;
  for (double t = 0.0; t < kDurationS; t += 0.5, ++n) {
    const geometry::Rigid3d pose = model.Pose(t, truth);
    const Eigen::Vector3d e = pose.translation - truth.translation;
    sum2_p += e.squaredNorm();
    max_axis = std::max(max_axis, e.cwiseAbs().maxCoeff());
    const Eigen::Quaterniond d = truth.rotation.inverse() * pose.rotation;
    const double yaw = std::atan2(2.0 * (d.w() * d.z() + d.x() * d.y()), 1.0 - 2.0 * (d.y() * d.y() + d.z() * d.z()));
    sum2_yaw += yaw * yaw;
  }
  // Smooth errors of unit variance over time (wavelengths up to 300 s: ~65 of them in 20,000 s).
  EXPECT_NEAR(std::sqrt(sum2_p / (3.0 * static_cast<double>(n))), o.position_std_m, 0.05 * o.position_std_m);
  EXPECT_NEAR(std::sqrt(sum2_yaw / static_cast<double>(n)) * 180.0 / M_PI, o.heading_std_deg, 0.05 * o.heading_std_deg);
  // A sum of three sinusoids scaled to unit variance never exceeds 3 sqrt(2/3) = 2.45 sigma.
  EXPECT_LE(max_axis, 3.0 * std::sqrt(2.0 / 3.0) * o.position_std_m + 1e-12);
}

}  // namespace
}  // namespace perennial::sim

// IMU preintegration (slam/imu_preintegration.h) against closed forms, a
// fine numerical integration and re-integration with a perturbed bias, its
// covariance by hand, the prediction against a known trajectory, the
// interpolated interval ends and errors; and the ImuStream repairs.

#include "slam/imu_preintegration.h"

#include <catch2/catch.hpp>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.h"
#include "slam/imu_stream.h"
#include "slam/so3_jacobians.h"
#include "tests/imu_fixtures.h"

namespace firebot::slam {
namespace {

using testing::euroc_noise;
using testing::kGravity;
using testing::seconds_to_ns;
using testing::SyntheticMotion;

double rotation_error(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) { return log_so3(a.transpose() * b).norm(); }

ImuSample sample_at(TimestampNs t_ns, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
  ImuSample s;
  s.t_ns = t_ns;
  s.gyro = cv::Vec3d(gyro.x(), gyro.y(), gyro.z());
  s.accel = cv::Vec3d(accel.x(), accel.y(), accel.z());
  return s;
}

// Integrates readings given as functions of time, in `steps` equal steps.
template <class Gyro, class Accel>
Preintegration integrate_readings(Gyro gyro, Accel accel, double duration, int steps, const ImuBias& bias = {},
                                  const ImuNoise& noise = {}) {
  Preintegration pim(bias, noise);
  const double dt = duration / steps;
  for (int k = 0; k < steps; ++k) {
    const double t0 = k * dt, t1 = (k + 1) * dt;
    pim.integrate(gyro(t0), accel(t0), gyro(t1), accel(t1), dt);
  }
  return pim;
}

// ---- closed forms -----------------------------------------------------------------

TEST_CASE("preintegration: constant rotation rate with gravity only matches the closed forms", "[slam][imu]") {
  // A body spinning in place: the accelerometer reads the reaction to
  // gravity, R(t)^T (-g), so R_i dR(t) a(t) = -g stays constant in the world
  // and dV = -R_i^T g T, dP = -R_i^T g T^2 / 2 for any rate.
  const Eigen::Matrix3d R_i = exp_so3(Eigen::Vector3d(0.4, 0.1, -0.7));
  const Eigen::Vector3d w(0.3, -0.2, 0.5);
  const double T = 1.0;
  const auto gyro = [&](double) { return w; };
  const auto accel = [&](double t) { return Eigen::Vector3d((R_i * exp_so3(w * t)).transpose() * -kGravity); };
  const Preintegration pim = integrate_readings(gyro, accel, T, 200);
  CHECK(pim.dt() == Approx(T));
  CHECK(rotation_error(pim.delta_R(), exp_so3(w * T)) < 1e-12);
  CHECK((pim.delta_V() - R_i.transpose() * -kGravity * T).norm() < 1e-10);
  CHECK((pim.delta_P() - 0.5 * R_i.transpose() * -kGravity * T * T).norm() < 1e-10);
}

TEST_CASE("preintegration: constant acceleration without rotation is exact", "[slam][imu]") {
  const Eigen::Vector3d a(0.7, -1.2, 2.5);
  const double T = 0.8;
  const Preintegration pim = integrate_readings([](double) { return Eigen::Vector3d::Zero().eval(); },
                                                [&](double) { return a; }, T, 37);
  CHECK(rotation_error(pim.delta_R(), Eigen::Matrix3d::Identity()) < 1e-15);
  CHECK((pim.delta_V() - a * T).norm() < 1e-13);
  CHECK((pim.delta_P() - 0.5 * a * T * T).norm() < 1e-13);
}

// ---- against a fine numerical integration --------------------------------------------

TEST_CASE("preintegration: rotating body with constant body acceleration agrees with a fine integration",
          "[slam][imu]") {
  const Eigen::Vector3d w(0.9, -0.6, 1.4), a_b(1.0, 0.5, -2.0);
  const double T = 1.0;
  // Ground truth: v' = Exp(w t) a_b, p' = v by RK4 over 10000 sub-steps,
  // with the exact rotation at each stage.
  const int fine = 10000;
  const double h = T / fine;
  Eigen::Vector3d v = Eigen::Vector3d::Zero(), p = Eigen::Vector3d::Zero();
  const auto acc = [&](double t) { return Eigen::Vector3d(exp_so3(w * t) * a_b); };
  for (int k = 0; k < fine; ++k) {
    const double t = k * h;
    const Eigen::Vector3d k1v = acc(t), k2v = acc(t + h / 2), k4v = acc(t + h);
    const Eigen::Vector3d k1p = v, k2p = v + h / 2 * k1v, k3p = v + h / 2 * k2v, k4p = v + h * k2v;
    p += h / 6 * (k1p + 2 * k2p + 2 * k3p + k4p);
    v += h / 6 * (k1v + 4 * k2v + k4v);
  }
  // The closed form of the velocity, dV = T Jl(wT) a_b = T Jr(-wT) a_b, checks the ground truth itself.
  REQUIRE((v - T * right_jacobian_so3(-w * T) * a_b).norm() < 1e-12);

  const Preintegration pim = integrate_readings([&](double) { return w; }, [&](double) { return a_b; }, T, 200);
  CHECK(rotation_error(pim.delta_R(), exp_so3(w * T)) < 1e-12);
  // Midpoint at 200 Hz: O(dt^2) = 2.5e-5 relative to the derivatives.
  CHECK((pim.delta_V() - v).norm() < 5e-5);
  CHECK((pim.delta_P() - p).norm() < 5e-5);
  // ... and the error is second order: 4x the steps, 16x smaller.
  const Preintegration finer = integrate_readings([&](double) { return w; }, [&](double) { return a_b; }, T, 800);
  CHECK((finer.delta_V() - v).norm() < (pim.delta_V() - v).norm() / 10);
}

// ---- bias Jacobians ---------------------------------------------------------------------

struct CorrectionError {
  double rotation = 0, velocity = 0, position = 0;
};

CorrectionError correction_error(const std::vector<ImuSample>& samples, const ImuBias& b0, const ImuBias& b) {
  const ImuNoise noise = euroc_noise();
  const Preintegration pim = preintegrate(samples, 0, seconds_to_ns(1.0), b0, noise);
  const Preintegration reintegrated = preintegrate(samples, 0, seconds_to_ns(1.0), b, noise);
  return {rotation_error(pim.corrected_delta_R(b), reintegrated.delta_R()),
          (pim.corrected_delta_V(b) - reintegrated.delta_V()).norm(),
          (pim.corrected_delta_P(b) - reintegrated.delta_P()).norm()};
}

TEST_CASE("preintegration: bias correction agrees with re-integration to second order", "[slam][imu]") {
  SyntheticMotion motion;
  motion.bias.gyro = Eigen::Vector3d(0.01, -0.02, 0.015);
  motion.bias.accel = Eigen::Vector3d(0.1, 0.05, -0.2);
  const std::vector<ImuSample> samples = motion.samples(1.0, 200);
  const ImuBias b0;  // linearised at zero, away from the true bias
  ImuBias step;
  step.gyro = Eigen::Vector3d(2e-3, -1e-3, 3e-3);
  step.accel = Eigen::Vector3d(2e-2, -3e-2, 1e-2);
  const auto at = [&](double s) {
    ImuBias b;
    b.gyro = b0.gyro + s * step.gyro;
    b.accel = b0.accel + s * step.accel;
    return b;
  };
  const CorrectionError e1 = correction_error(samples, b0, at(1.0));
  const CorrectionError e2 = correction_error(samples, b0, at(0.5));
  CHECK(e1.rotation < 1e-5);
  CHECK(e1.velocity < 1e-4);
  CHECK(e1.position < 1e-4);
  // Halving the bias step quarters the error (first-order correction).
  CHECK(e2.rotation / e1.rotation == Approx(0.25).margin(0.03));
  CHECK(e2.velocity / e1.velocity == Approx(0.25).margin(0.03));
  CHECK(e2.position / e1.position == Approx(0.25).margin(0.03));
  // Without the correction the error is first order and far larger.
  const Preintegration pim = preintegrate(samples, 0, seconds_to_ns(1.0), b0, euroc_noise());
  const Preintegration reintegrated = preintegrate(samples, 0, seconds_to_ns(1.0), at(1.0), euroc_noise());
  CHECK((pim.delta_V() - reintegrated.delta_V()).norm() > 100 * e1.velocity);
  CHECK(pim.linearisation_bias().gyro == b0.gyro);
}

// ---- covariance ---------------------------------------------------------------------

TEST_CASE("preintegration: covariance of a stationary IMU by hand", "[slam][imu]") {
  // At rest and level: E = I, Jr = I, the accelerometer reads -g. Rotation
  // variance grows by (sigma_g^2 / dt) dt^2 per step: sigma_g^2 T. Along z
  // (the gravity axis) the rotation error does not leak into velocity, so
  // var(v_z) = sigma_a^2 T and var(p_z) = sigma_a^2 T^3 / 3 (1 - 1/(4 N^2)).
  const ImuNoise noise = euroc_noise();
  const double T = 2.0;
  const int N = 400;
  const Preintegration pim = integrate_readings([](double) { return Eigen::Vector3d::Zero().eval(); },
                                                [](double) { return Eigen::Vector3d(-kGravity); }, T, N, {}, noise);
  const Matrix9d& P = pim.covariance();
  const double sg2 = noise.gyro_noise_density * noise.gyro_noise_density;
  const double sa2 = noise.accel_noise_density * noise.accel_noise_density;
  for (int i = 0; i < 3; ++i) CHECK(P(i, i) == Approx(sg2 * T).epsilon(1e-9));
  CHECK(P(5, 5) == Approx(sa2 * T).epsilon(1e-9));
  CHECK(P(8, 8) == Approx(sa2 * T * T * T / 3 * (1 - 0.25 / (N * N))).epsilon(1e-9));
  // Tilt errors tip gravity into horizontal velocity: var(v_x) > sigma_a^2 T.
  CHECK(P(3, 3) > sa2 * T);
  CHECK((P - P.transpose()).norm() == 0.0);
}

TEST_CASE("preintegration: covariance is positive definite and grows with time", "[slam][imu]") {
  const SyntheticMotion motion;
  const std::vector<ImuSample> samples = motion.samples(2.0, 200);
  const Preintegration half = preintegrate(samples, 0, seconds_to_ns(1.0), {}, euroc_noise());
  const Preintegration full = preintegrate(samples, 0, seconds_to_ns(2.0), {}, euroc_noise());
  for (const Preintegration* pim : {&half, &full}) {
    const Eigen::SelfAdjointEigenSolver<Matrix9d> eig(pim->covariance());
    CHECK(eig.eigenvalues().minCoeff() > 0);
  }
  // Per block, the trace (invariant to the rotation that carries the errors along) grows.
  for (int b = 0; b < 3; ++b)
    CHECK(full.covariance().block<3, 3>(3 * b, 3 * b).trace() > half.covariance().block<3, 3>(3 * b, 3 * b).trace());
  const Matrix6d walk = full.bias_walk_covariance();
  CHECK(walk(0, 0) == Approx(euroc_noise().gyro_random_walk * euroc_noise().gyro_random_walk * 2.0));
  CHECK(walk(5, 5) == Approx(euroc_noise().accel_random_walk * euroc_noise().accel_random_walk * 2.0));
  CHECK(walk(0, 1) == 0.0);
}

// ---- prediction -----------------------------------------------------------------------

TEST_CASE("preintegration: predict follows a known trajectory", "[slam][imu]") {
  SyntheticMotion motion;
  motion.bias.gyro = Eigen::Vector3d(0.003, -0.002, 0.001);
  motion.bias.accel = Eigen::Vector3d(0.05, -0.04, 0.03);
  const std::vector<ImuSample> samples = motion.samples(3.0, 200);
  const double t0 = 0.5, t1 = 2.25;
  const Preintegration pim = preintegrate(samples, seconds_to_ns(t0), seconds_to_ns(t1), motion.bias, euroc_noise());
  const NavState predicted = predict(motion.state(t0), pim, kGravity, motion.bias);
  const NavState truth = motion.state(t1);
  CHECK(rotation_error(predicted.R_wb, truth.R_wb) < 1e-9);
  CHECK((predicted.v_wb - truth.v_wb).norm() < 1e-4);
  CHECK((predicted.p_wb - truth.p_wb).norm() < 1e-4);
  // The same interval linearised at zero bias, corrected to the true bias.
  const Preintegration at_zero = preintegrate(samples, seconds_to_ns(t0), seconds_to_ns(t1), {}, euroc_noise());
  const NavState corrected = predict(motion.state(t0), at_zero, kGravity, motion.bias);
  CHECK(rotation_error(corrected.R_wb, truth.R_wb) < 1e-5);
  CHECK((corrected.p_wb - truth.p_wb).norm() < 1e-3);
}

// ---- preintegrate() over samples ---------------------------------------------------------

// Samples every 10 ms from 0 to 50 ms; no rotation, an acceleration linear in time.
std::vector<ImuSample> ramp_samples(const Eigen::Vector3d& a0, const Eigen::Vector3d& slope) {
  std::vector<ImuSample> out;
  for (int k = 0; k <= 5; ++k) {
    const double t = 0.01 * k;
    out.push_back(sample_at(seconds_to_ns(t), Eigen::Vector3d::Zero(), a0 + slope * t));
  }
  return out;
}

TEST_CASE("preintegration: the interval ends are interpolated between samples", "[slam][imu]") {
  const Eigen::Vector3d a0(1, -2, 3), slope(10, 20, -30);
  const std::vector<ImuSample> samples = ramp_samples(a0, slope);
  const double t0 = 0.003, t1 = 0.027;
  const Preintegration pim = preintegrate(samples, seconds_to_ns(t0), seconds_to_ns(t1), {}, {});
  CHECK(pim.dt() == Approx(t1 - t0).epsilon(1e-12));
  CHECK(pim.steps() == 3);  // 3-10, 10-20, 20-27 ms
  // A linear acceleration: the trapezoids are exact, dV = a0 T + slope (t1^2 - t0^2) / 2.
  const Eigen::Vector3d dV = a0 * (t1 - t0) + slope * 0.5 * (t1 * t1 - t0 * t0);
  CHECK((pim.delta_V() - dV).norm() < 1e-12);

  // Ends on sample stamps: no zero-length step.
  const Preintegration exact = preintegrate(samples, seconds_to_ns(0.01), seconds_to_ns(0.03), {}, {});
  CHECK(exact.steps() == 2);
  CHECK(exact.dt() == Approx(0.02).epsilon(1e-12));
}

TEST_CASE("preintegration: an interval the samples do not cover or with a gap is an error", "[slam][imu]") {
  const std::vector<ImuSample> samples = ramp_samples(Eigen::Vector3d(0, 0, 9.81), Eigen::Vector3d::Zero());
  const ImuBias b;
  const ImuNoise n;
  using Catch::Contains;
  CHECK_THROWS_AS(preintegrate(samples, -seconds_to_ns(0.001), seconds_to_ns(0.02), b, n), Error);
  CHECK_THROWS_WITH(preintegrate(samples, -1000000, seconds_to_ns(0.02), b, n),
                    Contains("[-1000000, 20000000]") && Contains("before the start"));
  CHECK_THROWS_WITH(preintegrate(samples, seconds_to_ns(0.01), seconds_to_ns(0.06), b, n),
                    Contains("[10000000, 60000000]") && Contains("after the end"));
  CHECK_THROWS_WITH(preintegrate({}, 0, 10, b, n), Contains("no IMU samples"));
  CHECK_THROWS_WITH(preintegrate(samples, 20, 10, b, n), Contains("empty or reversed"));
  // A gap of 30 ms inside the interval, with a limit of 15 ms.
  std::vector<ImuSample> gappy = samples;
  gappy.erase(gappy.begin() + 2, gappy.begin() + 4);  // 20 and 30 ms missing
  CHECK_THROWS_WITH(preintegrate(gappy, seconds_to_ns(0.005), seconds_to_ns(0.045), b, n, 0.015),
                    Contains("gap of 0.03") && Contains("[5000000, 45000000]"));
  CHECK_NOTHROW(preintegrate(gappy, seconds_to_ns(0.005), seconds_to_ns(0.045), b, n, 0.05));
  // A gap outside the interval does not matter.
  CHECK_NOTHROW(preintegrate(gappy, seconds_to_ns(0.04), seconds_to_ns(0.05), b, n, 0.015));
}

TEST_CASE("preintegration: a step that is not positive is an error", "[slam][imu]") {
  Preintegration pim({}, {});
  const Eigen::Vector3d z = Eigen::Vector3d::Zero();
  CHECK_THROWS_AS(pim.integrate(z, z, z, z, 0.0), Error);
  CHECK_THROWS_AS(pim.integrate(z, z, z, z, std::nan("")), Error);
  CHECK(pim.dt() == 0.0);
}

// ---- ImuStream ---------------------------------------------------------------------

ImuSample level(TimestampNs t_ns) { return sample_at(t_ns, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.81)); }

TEST_CASE("imu stream: unsorted samples are sorted with one warning", "[slam][imu]") {
  const ImuStream stream({level(0), level(20), level(10), level(40), level(30)}, "imu0/data.csv");
  REQUIRE(stream.samples().size() == 5);
  for (std::size_t i = 0; i < 5; ++i) CHECK(stream.samples()[i].t_ns == static_cast<TimestampNs>(10 * i));
  REQUIRE(stream.warnings().size() == 1);
  CHECK_THAT(stream.warnings()[0], Catch::Contains("imu0/data.csv") && Catch::Contains("2 samples") &&
                                       Catch::Contains("sample 3, t = 10 ns") && Catch::Contains("sorted"));
}

TEST_CASE("imu stream: samples with a repeated stamp are dropped with one warning", "[slam][imu]") {
  ImuSample other = level(10);
  other.gyro = cv::Vec3d(1, 2, 3);
  const ImuStream stream({level(0), level(10), other, level(20), level(20), level(30)}, "imu.csv");
  REQUIRE(stream.samples().size() == 4);
  CHECK(stream.samples()[1].gyro == cv::Vec3d(0, 0, 0));  // the first of the stamp is kept
  REQUIRE(stream.warnings().size() == 1);
  CHECK_THAT(stream.warnings()[0], Catch::Contains("2 samples") && Catch::Contains("sample 3, t = 10 ns"));
}

TEST_CASE("imu stream: samples with NaN or infinity are dropped with one warning", "[slam][imu]") {
  ImuSample nan_gyro = level(10), inf_accel = level(30);
  nan_gyro.gyro[1] = std::nan("");
  inf_accel.accel[2] = INFINITY;
  const ImuStream stream({level(0), nan_gyro, level(20), inf_accel, level(40)}, "imu.csv");
  REQUIRE(stream.samples().size() == 3);
  REQUIRE(stream.warnings().size() == 1);
  CHECK_THAT(stream.warnings()[0], Catch::Contains("2 samples") && Catch::Contains("NaN") &&
                                       Catch::Contains("sample 2, t = 10 ns"));
  // All three problems at once: three warnings.
  const ImuStream mixed({level(20), level(0), level(0), nan_gyro}, "imu.csv");
  CHECK(mixed.samples().size() == 2);
  CHECK(mixed.warnings().size() == 3);
}

TEST_CASE("imu stream: clean input has no warning", "[slam][imu]") {
  const ImuStream stream({level(0), level(10)}, "imu.csv");
  CHECK(stream.warnings().empty());
}

TEST_CASE("imu stream: an empty stream is an error to preintegrate, not a crash", "[slam][imu]") {
  const ImuStream stream({}, "imu0/data.csv");
  CHECK(stream.empty());
  CHECK(stream.warnings().empty());
  CHECK_FALSE(stream.covers(0, 10));
  CHECK(stream.gaps(0.0).empty());
  CHECK(stream.shift(5).empty());
  CHECK_THROWS_AS(stream.preintegrate(0, 10, {}, {}), DataError);
  CHECK_THROWS_WITH(stream.preintegrate(0, 10, {}, {}),
                    Catch::Contains("imu0/data.csv") && Catch::Contains("no usable IMU samples"));
  const ImuStream only_nan({[] {
                             ImuSample s = level(0);
                             s.accel[0] = std::nan("");
                             return s;
                           }()},
                           "imu.csv");
  CHECK(only_nan.empty());
  CHECK_THROWS_AS(only_nan.preintegrate(0, 10, {}, {}), DataError);
}

TEST_CASE("imu stream: shift, gaps and coverage", "[slam][imu]") {
  const std::vector<ImuSample> in = {level(1000), level(2000), level(3000), level(9000), level(10000)};
  const ImuStream stream(in, "imu.csv");
  const ImuStream shifted = stream.shift(500);
  REQUIRE(shifted.samples().size() == in.size());
  CHECK(shifted.samples().front().t_ns == 500);
  CHECK(shifted.samples().back().t_ns == 9500);
  CHECK(stream.samples().front().t_ns == 1000);  // the original is untouched
  CHECK_THROWS_AS(stream.shift(std::numeric_limits<TimestampNs>::min()), Error);

  const std::vector<ImuGap> gaps = stream.gaps(2e-6);  // 2 us
  REQUIRE(gaps.size() == 1);
  CHECK(gaps[0].start_ns == 3000);
  CHECK(gaps[0].end_ns == 9000);
  CHECK(gaps[0].seconds() == Approx(6e-6));
  CHECK(stream.gaps(1e-3).empty());

  CHECK(stream.covers(1000, 10000));
  CHECK(stream.covers(1500, 2500));
  CHECK_FALSE(stream.covers(999, 2000));
  CHECK_FALSE(stream.covers(2000, 10001));
  // Interval not covered: a DataError naming the source and the interval.
  CHECK_THROWS_WITH(stream.preintegrate(0, 2000, {}, {}),
                    Catch::Contains("imu.csv") && Catch::Contains("[0, 2000]"));
}

}  // namespace
}  // namespace firebot::slam

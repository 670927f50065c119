#pragma once
// Overlapping Allan deviation of a static IMU log and the noise parameters
// read off it (thesis sec. 4.1.4, figs. 4.5-4.6, table 2; IEEE Std 952):
//
//   σ²(τ) = 1 / (2 τ² (N - 2m + 1)) Σ_k (θ_{k+2m} - 2 θ_{k+m} + θ_k)²,  τ = m τ0,
//
// with θ the running integral of the samples (cumulative sums), so each
// cluster size costs one pass over the data. Cluster sizes are spaced
// logarithmically up to a fraction of the log (longer clusters have too
// few independent differences to mean anything).
//
// White noise gives σ = N / √τ (slope -½), a bias random walk σ = K √(τ/3)
// (slope +½). N is read on the fitted -½ line at τ = 1 s, K on the fitted
// +½ line at τ = 3 s. The -½ range is the longest run of cluster sizes whose
// local log-log slope is within a tolerance of -½. Past the minimum the long
// clusters are too noisy for local slopes: the +½ range runs from where the
// white noise is at most a tenth of σ² (local slope ≥ 0.41) to the end, if
// its own fitted slope is within twice the tolerance of +½.
// A log too short to reach the +½ slope gives no K, only an upper bound
// (σ² ≥ K² τ / 3 at every τ, so K ≤ min σ(τ) √(3/τ), each σ raised by three
// times its statistical scatter: a statistical bound, not a certain one).

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace firebot::calib {

struct AllanOptions {
  int points_per_decade = 10;
  double max_tau_fraction = 0.25;  // largest τ as a fraction of the log's length
};

struct AllanCurve {
  std::vector<double> tau;   // [s]
  std::vector<double> adev;  // [unit]
  std::vector<std::size_t> cluster;  // m of each point
  std::size_t samples = 0;
};

// The overlapping Allan deviation of evenly spaced samples `y` at `rate_hz`.
// Needs at least 4 samples (else empty).
AllanCurve allan_deviation(const std::vector<double>& y, double rate_hz, const AllanOptions& options = {});

// The local log-log slope at each point, from its neighbours `half_width`
// points to either side (fewer at the ends).
std::vector<double> local_slopes(const AllanCurve& curve, int half_width = 2);

struct FitOptions {
  double slope_tolerance = 0.1;  // |local slope - (±½)| within this
  int min_points = 3;
  int half_width = 2;
};

// A fitted line of fixed slope over a range of the curve.
struct SlopeFit {
  bool found = false;
  double tau_from = 0.0, tau_to = 0.0;  // the range used [s]
  int points = 0;
  double value = 0.0;  // N (line at τ = 1 s) or K (line at τ = 3 s)
  double line_at(double tau, double slope) const;  // σ on the line
};

struct NoiseFit {
  SlopeFit white;        // N: -½ slope, [unit/√Hz]
  SlopeFit random_walk;  // K: +½ slope, [unit/s/√Hz]
  // Without a +½ slope: K ≤ this (the bound's τ in bound_tau).
  double random_walk_bound = 0.0, bound_tau = 0.0;
  std::string note;      // why K (or N) is missing, in words
  double minimum_adev = 0.0, minimum_tau = 0.0;  // the curve's lowest point (bias instability region)
};

NoiseFit fit_noise(const AllanCurve& curve, const FitOptions& options = {});

// Six channels (gyro x y z, accel x y z, as calib/imu_log.h).
struct ChannelNoise {
  std::string name;
  AllanCurve curve;
  NoiseFit fit;
};

// A noise density (and random walk) of the datasheet, per sensor.
struct SensorSpec {
  double noise_density = 0.0, random_walk = 0.0;  // 0 = not given
};

struct DefectFinding {
  std::size_t channel = 0;
  std::string reason;
};

// Flags a channel whose N (or K, where every axis of the sensor has one) is
// more than `factor` times the median of the sensor's other axes, or than
// the datasheet's value when given (specs[0] gyro, specs[1] accel).
std::vector<DefectFinding> find_defects(const std::array<ChannelNoise, 6>& channels,
                                        const std::optional<std::array<SensorSpec, 2>>& specs, double factor = 3.0);

}  // namespace firebot::calib

#pragma once
// Synthetic pieces shared by the SLAM tests: a camera like the simulator's
// after rectification, and a portable uniform draw (std::uniform_real_
// distribution's output differs between standard libraries).

#include <algorithm>
#include <cmath>
#include <random>

#include "slam/stereo_camera.h"

namespace firebot::slam::testing {

inline StereoCamera test_camera() {
  StereoCamera c;
  c.fx = 408;
  c.fy = 410;
  c.cx = 320;
  c.cy = 256;
  c.baseline = 0.08;
  c.size = cv::Size(640, 512);
  return c;
}

inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) / 9007199254740992.0);  // 53 bits
}

// A normal sample by Box-Muller on our own uniforms: the same numbers with
// every standard library.
inline double gaussian(std::mt19937_64& rng, double sigma) {
  const double u1 = std::max(uniform(rng, 0, 1), 1e-300), u2 = uniform(rng, 0, 1);
  return sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace firebot::slam::testing

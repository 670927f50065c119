#include "features/plugins/common/sift_octave.h"

#include <algorithm>
#include <cmath>

namespace firebot::sift {

int level_from_packed(int packed_octave, int octave_layers) {
  const int octave = static_cast<signed char>(packed_octave & 255);
  const int layer = (packed_octave >> 8) & 255;
  return std::max(0, octave_layers * (octave + 1) + layer - 1);
}

int packed_from_size(float size, double sigma, int octave_layers, cv::Size image_size) {
  const int n = octave_layers;
  const double u = std::log2(std::max(static_cast<double>(size), 1e-3) / (2.0 * sigma));
  const long m = std::lround(n * u);  // n o + l
  int octave = static_cast<int>(std::floor(static_cast<double>(m - 1) / n));
  int layer = static_cast<int>(m - static_cast<long>(n) * octave);
  // An image of side s has octaves while s / 2^o stays a few pixels wide.
  const int min_side = std::max(1, std::min(image_size.width, image_size.height));
  const int max_octave = std::max(0, static_cast<int>(std::floor(std::log2(min_side))) - 3);
  if (octave < -1) {
    octave = -1;
    layer = 1;
  } else if (octave > max_octave) {
    octave = max_octave;
    layer = n;
  }
  layer = std::clamp(layer, 1, n);
  return (octave & 255) | (layer << 8);
}

}  // namespace firebot::sift

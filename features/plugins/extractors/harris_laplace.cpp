// Harris-Laplace (Mikolajczyk & Schmid, "Scale & affine invariant interest
// point detectors", IJCV 2004), written from the paper, on the 8-bit image.
//
//   scales        sigma_n = sigma_0 * xi^n, sigma_0 = 1 px, n = 0 .. numOctaves * num_layers
//   second moment mu(x, sigma_I, sigma_D) = sigma_D^2 g(sigma_I) * [Lx^2 LxLy; LxLy Ly^2](x, sigma_D),
//                 sigma_I = sigma_n, sigma_D = 0.7 sigma_I
//   cornerness    R = det(mu) - 0.04 trace(mu)^2, a corner at scale n where
//                 R > corn_thresh * max R(scale n) and R is an 8-neighbourhood maximum
//   scale         kept only where |LoG_n| = sigma_n^2 |Lxx + Lyy| exceeds |LoG_n-1| and
//                 |LoG_n+1| and (xi - 1) |LoG_n| >= DOG_thresh
//
// Parameter names and defaults are OpenCV-contrib's HarrisLaplaceFeatureDetector
// (numOctaves 6, corn_thresh 0.01, DOG_thresh 0.01, maxCorners 5000,
// num_layers 4), and so is their meaning, which the paper leaves open:
// - num_layers is the number of scales per octave, xi = 2^(1/num_layers)
//   (1.19 by default; the paper's xi = 1.4 is num_layers = 2, i.e. 2^(1/2) = 1.41);
// - corn_thresh is relative to the strongest corner of each scale (an absolute
//   0.01 on intensities in [0, 1] would reject every corner);
// - DOG_thresh bounds a difference of Gaussians, DoG_n ~ (xi - 1) sigma^2 LoG_n,
//   hence the factor (xi - 1) above; intensities are scaled to [0, 1].
// Keypoint size = 6 sigma_n (the 3 sigma radius, as OpenCV), response = R,
// octave = pyramid level; keypoints whose disc leaves the image are dropped
// (as OpenCV), the strongest maxCorners are kept (0 = all).
//
// Scale space: an octave pyramid (level o = the image blurred and subsampled
// by 2^o, every level with an assumed inherent blur of 0.5 px); scale n is
// computed on level floor(n / num_layers), where sigma_n / 2^o is in [1, 2),
// and its neighbours n-1, n+1 for the Laplacian test on the same level, so the
// three LoG values compare the same pixel.

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "features/features.h"
#include "core/registry.h"

namespace firebot {
namespace {

constexpr double kInherentBlur = 0.5;   // px, of the input and of every pyramid level
constexpr double kDifferentiationRatio = 0.7;  // sigma_D / sigma_I (paper: s = 0.7)
constexpr double kHarrisAlpha = 0.04;
constexpr int kMinLevelSide = 8;        // coarser levels carry no usable corners

// `level` (inherent blur 0.5 px) blurred to a total of `sigma` level pixels.
cv::Mat blurred_to(const cv::Mat& level, double sigma) {
  const double extra = std::sqrt(std::max(sigma * sigma - kInherentBlur * kInherentBlur, 0.0));
  if (extra < 1e-3) return level.clone();
  cv::Mat out;
  cv::GaussianBlur(level, out, cv::Size(0, 0), extra, extra, cv::BORDER_REPLICATE);
  return out;
}

// Level o+1 from level o: blur to 1.0 px (0.5 px after halving), keep every 2nd pixel.
cv::Mat next_level(const cv::Mat& level) {
  const cv::Mat smooth = blurred_to(level, 2.0 * kInherentBlur);
  cv::Mat half((smooth.rows + 1) / 2, (smooth.cols + 1) / 2, CV_32FC1);
  for (int r = 0; r < half.rows; ++r)
    for (int c = 0; c < half.cols; ++c) half.at<float>(r, c) = smooth.at<float>(2 * r, 2 * c);
  return half;
}

// sigma^2 |Lxx + Lyy| at scale `sigma` (level pixels).
cv::Mat normalised_abs_laplacian(const cv::Mat& level, double sigma) {
  cv::Mat laplacian;
  cv::Laplacian(blurred_to(level, sigma), laplacian, CV_32F, 1, sigma * sigma, 0.0, cv::BORDER_REPLICATE);
  return cv::abs(laplacian);
}

// det - alpha trace^2 of the scale-normalised second-moment matrix.
cv::Mat harris_cornerness(const cv::Mat& level, double sigma_i) {
  const double sigma_d = kDifferentiationRatio * sigma_i;
  const cv::Mat smooth = blurred_to(level, sigma_d);
  cv::Mat lx, ly;  // central differences times sigma_D (scale normalisation)
  cv::Sobel(smooth, lx, CV_32F, 1, 0, 1, 0.5 * sigma_d, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(smooth, ly, CV_32F, 0, 1, 1, 0.5 * sigma_d, 0.0, cv::BORDER_REPLICATE);
  cv::Mat xx, yy, xy;
  cv::GaussianBlur(lx.mul(lx), xx, cv::Size(0, 0), sigma_i, sigma_i, cv::BORDER_REPLICATE);
  cv::GaussianBlur(ly.mul(ly), yy, cv::Size(0, 0), sigma_i, sigma_i, cv::BORDER_REPLICATE);
  cv::GaussianBlur(lx.mul(ly), xy, cv::Size(0, 0), sigma_i, sigma_i, cv::BORDER_REPLICATE);
  const cv::Mat trace = xx + yy;
  return xx.mul(yy) - xy.mul(xy) - kHarrisAlpha * trace.mul(trace);
}

// Strict maximum over the neighbours before it in raster order, >= over those after:
// a plateau yields exactly one point.
bool is_local_maximum(const cv::Mat& m, int r, int c) {
  const float v = m.at<float>(r, c);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      if (dy == 0 && dx == 0) continue;
      const float n = m.at<float>(r + dy, c + dx);
      const bool before = dy < 0 || (dy == 0 && dx < 0);
      if (before ? !(v > n) : !(v >= n)) return false;
    }
  return true;
}

class HarrisLaplaceExtractor final : public Extractor {
 public:
  explicit HarrisLaplaceExtractor(const Json& p)
      : num_octaves_(p["numOctaves"].get<int>()),
        corn_thresh_(p["corn_thresh"].get<double>()),
        dog_thresh_(p["DOG_thresh"].get<double>()),
        max_corners_(p["maxCorners"].get<int>()),
        num_layers_(p["num_layers"].get<int>()) {}

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    const cv::Mat mask = detection_mask(frame);
    const double xi = std::pow(2.0, 1.0 / num_layers_);

    cv::Mat level;
    image.convertTo(level, CV_32F, 1.0 / 255.0);
    std::vector<cv::KeyPoint> keypoints;
    for (int octave = 0; octave <= num_octaves_; ++octave) {
      if (octave > 0) level = next_level(level);
      if (std::min(level.rows, level.cols) < kMinLevelSide) break;
      // The last octave holds only its first scale: n runs to numOctaves * num_layers.
      const int layers = octave == num_octaves_ ? 1 : num_layers_;
      detect_in_level(level, octave, layers, xi, image.size(), mask, keypoints);
    }
    std::stable_sort(keypoints.begin(), keypoints.end(),
                     [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
    if (max_corners_ > 0 && keypoints.size() > static_cast<std::size_t>(max_corners_))
      keypoints.resize(static_cast<std::size_t>(max_corners_));
    return keypoints;
  }
  double scale_factor() const override { return 2.0; }  // octave = pyramid level, each half the size
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  void detect_in_level(const cv::Mat& level, int octave, int layers, double xi, cv::Size image_size,
                       const cv::Mat& mask, std::vector<cv::KeyPoint>& out) const {
    const double to_image = std::ldexp(1.0, octave);  // level px -> image px
    // |LoG| at the level's scales and one neighbour either side: laplacians[k] is layer k - 1.
    std::vector<cv::Mat> laplacians;
    for (int k = -1; k <= layers; ++k) laplacians.push_back(normalised_abs_laplacian(level, std::pow(xi, k)));

    for (int layer = 0; layer < layers; ++layer) {
      const double sigma_level = std::pow(xi, layer);  // in [1, 2)
      const double sigma_image = sigma_level * to_image;
      const float size = static_cast<float>(6.0 * sigma_image);
      const cv::Mat cornerness = harris_cornerness(level, sigma_level);
      double max_r = 0.0;
      cv::minMaxLoc(cornerness, nullptr, &max_r);
      if (!(max_r > 0.0)) continue;
      const double threshold = corn_thresh_ * max_r;
      const cv::Mat& log_prev = laplacians[static_cast<std::size_t>(layer)];
      const cv::Mat& log_here = laplacians[static_cast<std::size_t>(layer + 1)];
      const cv::Mat& log_next = laplacians[static_cast<std::size_t>(layer + 2)];

      for (int r = 1; r + 1 < cornerness.rows; ++r) {
        for (int c = 1; c + 1 < cornerness.cols; ++c) {
          const float value = cornerness.at<float>(r, c);
          if (!(value > threshold) || !is_local_maximum(cornerness, r, c)) continue;
          const float log_value = log_here.at<float>(r, c);
          if (!(log_value > log_prev.at<float>(r, c) && log_value > log_next.at<float>(r, c))) continue;
          if ((xi - 1.0) * log_value < dog_thresh_) continue;
          const cv::Point2f pt(static_cast<float>(c * to_image), static_cast<float>(r * to_image));
          if (pt.x - size / 2 <= 0 || pt.y - size / 2 <= 0 || pt.x + size / 2 >= image_size.width ||
              pt.y + size / 2 >= image_size.height)
            continue;
          if (!mask.empty() && mask.at<std::uint8_t>(cvRound(pt.y), cvRound(pt.x)) == 0) continue;
          out.emplace_back(pt, size, -1.0f, value, octave);
        }
      }
    }
  }

  int num_octaves_;
  double corn_thresh_;
  double dog_thresh_;
  int max_corners_;
  int num_layers_;
};

const Registrar<Extractor> kRegisterHarrisLaplace({
    "harris_laplace",
    "Harris-Laplace multi-scale corners (Mikolajczyk & Schmid 2004) on the 8-bit image",
    {
        {"numOctaves", 6, "octaves of the scale space", 1.0, 12.0},
        {"corn_thresh", 0.01, "cornerness threshold relative to the strongest corner of each scale", 0.0, 1.0},
        {"DOG_thresh", 0.01, "minimum (xi - 1) * normalised |LoG| (a difference of Gaussians), intensities in [0, 1]",
         0.0, 10.0},
        {"maxCorners", 5000, "keep the strongest this many (0 = all)", 0.0, 1e7},
        {"num_layers", 4, "scales per octave: xi = 2^(1/num_layers)", 1.0, 8.0},
    },
    [](const Json& p) { return std::make_unique<HarrisLaplaceExtractor>(p); },
});

}  // namespace
}  // namespace firebot

#pragma once
// SURF building blocks (Bay, Ess, Tuytelaars, Van Gool, "SURF: Speeded Up
// Robust Features", CVIU 110(3), 2008), shared by the "surf" extractor and the
// "surf" descriptor: integral image, box-filter Hessian, Fast-Hessian
// detector, Haar wavelets, dominant orientation and the 64/128-d descriptor.
//
// Conventions (chosen to agree with OpenCV-contrib's SURF so its reference
// output and its hessianThreshold scale apply):
// - pixel centres at integer coordinates, y pointing down;
// - KeyPoint::size is the box-filter side L (9, 15, 21, ...), the scale is
//   s = 1.2 L / 9 (the 9x9 filter approximates a Gaussian of sigma 1.2);
// - every box of a filter is weighted by +-w / (its own area), so Dxx is
//   mean(left) - 2 mean(centre) + mean(right): scale-normalised and in image
//   units; 8-bit images are in 0..255 units, 16-bit images are converted to the
//   same units (value * 255 / 65535), so one hessianThreshold means the same
//   contrast on a full-range 16-bit image as on an 8-bit one;
// - KeyPoint::angle is the direction of the dominant gradient in degrees
//   [0, 360), measured in image coordinates; class_id is the sign of the
//   Laplacian (Dxx + Dyy): -1 for bright blobs on a dark background, +1 for
//   dark blobs.

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

namespace firebot::surf {

// Summed-area table of an 8-bit or 16-bit image, (rows+1) x (cols+1).
// - 8-bit images: 32-bit unsigned integers (wrapping). The difference of four
//   corners is exact as long as the box's true sum fits in 31 bits, which
//   holds for every box of an image under 2900 x 2900 pixels, and integer and
//   float arithmetic is twice as wide in SIMD as double.
// - 16-bit images (and 8-bit ones of 2900 px or more in either direction, for
//   the boxes that exceed 31 bits): doubles, which hold every integer sum
//   exactly (< 2^53); sums of 16-bit images over a frame exceed 32 bits.
class IntegralImage {
 public:
  // CV_8UC1 or CV_16UC1; anything else (or empty) is a ConfigError.
  explicit IntegralImage(const cv::Mat& image);

  int width() const { return width_; }
  int height() const { return height_; }
  // Factor from raw pixel values to 0..255 units (1 or 255/65535).
  double unit() const { return unit_; }
  // The double table; nullptr for 8-bit images under 2900 x 2900.
  const double* data() const { return sum_.empty() ? nullptr : sum_.ptr<double>(); }
  // The 32-bit table of an 8-bit image (see above); nullptr for 16-bit images.
  const std::uint32_t* data32() const { return data32_; }
  // Elements per row of the table (width + 1).
  int stride() const { return width_ + 1; }

  // Sum of the pixels x0 <= x < x1, y0 <= y < y1 in raw units; the box must
  // lie inside the image (no check, this is the inner loop). Exact.
  double box_sum(int x0, int y0, int x1, int y1) const {
    const int w = stride();
    if (const double* s = data())
      return s[y1 * w + x1] - s[y0 * w + x1] - s[y1 * w + x0] + s[y0 * w + x0];
    const std::uint32_t* s = data32_;
    return static_cast<std::int32_t>(s[y1 * w + x1] - s[y0 * w + x1] - s[y1 * w + x0] + s[y0 * w + x0]);
  }
  // The same for a box that may stick out of the image: the part inside is
  // summed and its area returned in `area` (0 when nothing is inside).
  double clipped_box_sum(int x0, int y0, int x1, int y1, int& area) const;

 private:
  cv::Mat sum_;
  cv::Mat sum32_;
  const std::uint32_t* data32_ = nullptr;  // sum32_'s data (shared by copies of the Mat), kept for the inner loops
  int width_ = 0, height_ = 0;
  double unit_ = 1.0;
};

// What the "surf" extractor leaves for the "surf" descriptor
// (features/features.h, DetectionScratch): its table and the image it was
// built from. The descriptor reuses the table only for that same image
// (same buffer, size and type), e.g. not when it reads raw16 and the
// extractor read img8.
struct IntegralScratch {
  const void* data = nullptr;
  cv::Size size;
  int type = -1;
  std::shared_ptr<const IntegralImage> table;
  bool built_from(const cv::Mat& image) const {
    return table && image.data == data && image.size() == size && image.type() == type;
  }
};

// Box-filter approximations of the second derivatives for a filter of side
// `size` (9, 15, 21, ... or 18, 30, ...) whose top-left pixel is (left, top),
// in 0..255 units. The filter must lie inside the image.
struct BoxHessian {
  double dxx = 0, dyy = 0, dxy = 0;
};
BoxHessian box_hessian(const IntegralImage& integral, int left, int top, int size);
// det(H) with the relative weight 0.9 of Dxy (paper eq. 4 / Bay et al. 3.2).
inline double hessian_determinant(const BoxHessian& h) { return h.dxx * h.dyy - 0.81 * h.dxy * h.dxy; }

// The scale s of a keypoint of size L.
inline double scale_of_size(double size) { return 1.2 * size / 9.0; }

struct DetectorParams {
  double hessian_threshold = 5.0;
  int octaves = 4;
  int octave_layers = 3;  // detection layers per octave; the octave has octave_layers + 2 filters
};

// Fast-Hessian keypoints (angle -1, no orientation yet), strongest first. A
// non-empty mask (CV_8UC1, image size) removes keypoints where it is 0.
// Octave o (0-based) evaluates the filter sizes (9 + 6 l) 2^o, l = 0 ..
// octave_layers + 1, on a grid of step 2^o: 9, 15, 21, 27, 33 at step 1,
// then 18, 30, ... at step 2. This is OpenCV's layout, whose parameter names
// we use; the paper's octaves overlap instead (9-27, 15-51, 27-99, ...) and
// have two detection layers each. Maxima are strict over the 3x3x3
// neighbourhood and above hessian_threshold; a 3D quadratic fit gives the
// sub-sample position and size and is rejected if its extremum lies more
// than 0.5 sample away in x, y or scale (the paper; OpenCV allows 1.0).
// response = interpolated det(H), octave = o, class_id = Laplacian sign.
std::vector<cv::KeyPoint> detect_fast_hessian(const IntegralImage& integral, const DetectorParams& params,
                                              const cv::Mat& mask = cv::Mat());

// Haar wavelet responses (mean of one half minus the other) of side `size`
// (even) whose top-left pixel is (left, top): dx = right - left half,
// dy = bottom - top half. Boxes sticking out of the image are clipped.
struct HaarResponse {
  double dx = 0, dy = 0;
};
HaarResponse haar_clipped(const IntegralImage& integral, int left, int top, int size);

// Dominant orientation in degrees [0, 360) of the keypoint: Haar responses of
// side 4s on the grid of spacing s inside a circle of radius 6s, weighted by a
// Gaussian of sigma 2s (OpenCV uses 2.5s), summed in a sliding window of
// pi/3 moved in 5-degree steps (as OpenCV); the direction of the longest
// sum. Samples whose wavelet leaves the image are skipped; with none left
// the angle is 0.
float dominant_orientation(const IntegralImage& integral, const cv::KeyPoint& keypoint);

// Indices of the keypoints sorted by y (then x): orientation and description
// visit them in this order so that neighbouring keypoints reuse the rows of
// the integral image already in cache (the keypoints themselves, strongest
// first, keep their order). Much faster than response order on large images.
std::vector<std::size_t> top_to_bottom_order(const std::vector<cv::KeyPoint>& keypoints);

// Descriptor length for the two variants.
inline int descriptor_length(bool extended) { return extended ? 128 : 64; }

// Writes the unit-length descriptor of the keypoint (its angle in degrees is
// used as the orientation unless `upright`) to out[0 .. descriptor_length).
// 20s window, 4x4 subregions of 5x5 samples, Haar responses of side 2s
// weighted by a Gaussian of sigma 3.3s, rotated into the keypoint's frame.
// 64-d: per subregion sum dx, sum dy, sum |dx|, sum |dy|. 128-d: sum dx and
// sum |dx| split by the sign of dy, sum dy and sum |dy| split by the sign of dx.
void describe(const IntegralImage& integral, const cv::KeyPoint& keypoint, bool extended, bool upright, float* out);

}  // namespace firebot::surf

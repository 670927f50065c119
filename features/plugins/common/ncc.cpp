#include "features/plugins/common/ncc.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "features/plugins/common/gradient_common.h"

namespace firebot {
namespace {

constexpr double kOutside = -2.0;  // score of a candidate whose template leaves the image

// Mean and centred norm of a patch, computed once per template.
struct PatchStats {
  double mean = 0.0;
  double centred_norm = 0.0;  // sqrt(sum (a - mean)^2)
};

PatchStats stats_of(const cv::Mat& patch) {
  double sum = 0.0, sum_sq = 0.0;
  for (int r = 0; r < patch.rows; ++r) {
    const float* row = patch.ptr<float>(r);
    for (int c = 0; c < patch.cols; ++c) {
      sum += row[c];
      sum_sq += static_cast<double>(row[c]) * row[c];
    }
  }
  const double n = static_cast<double>(patch.total());
  PatchStats s;
  s.mean = sum / n;
  const double centred_sq = sum_sq - sum * s.mean;
  // Relative flatness test: float rounding leaves tiny residues on flat patches.
  s.centred_norm = centred_sq > 1e-12 * (sum_sq + 1e-30) ? std::sqrt(centred_sq) : 0.0;
  return s;
}

// NCC of template `a` (stats known) with `b`, one pass over b.
double ncc_with(const cv::Mat& a, const PatchStats& sa, const cv::Mat& b) {
  double sum_b = 0.0, sum_bb = 0.0, sum_ab = 0.0;
  for (int r = 0; r < a.rows; ++r) {
    const float* ra = a.ptr<float>(r);
    const float* rb = b.ptr<float>(r);
    for (int c = 0; c < a.cols; ++c) {
      sum_b += rb[c];
      sum_bb += static_cast<double>(rb[c]) * rb[c];
      sum_ab += static_cast<double>(ra[c]) * rb[c];
    }
  }
  const double n = static_cast<double>(a.total());
  const double centred_b = std::max(0.0, sum_bb - sum_b * sum_b / n);
  // Relative flatness test: float rounding leaves tiny residues on flat patches.
  const double scale_b = sum_bb + 1e-30;
  if (sa.centred_norm <= 0.0 || centred_b <= 1e-12 * scale_b) return 0.0;
  const double cross = sum_ab - sa.mean * sum_b;  // sum (a - mean a)(b - mean b)
  return cross / (sa.centred_norm * std::sqrt(centred_b));
}

cv::Mat tracking_image(const Frame& frame, const NccParams& params) {
  const cv::Mat& image = input_image(frame, params.depth);
  if (params.image == NccImage::Gradient) return gradient_magnitude(image);
  cv::Mat as_float;
  image.convertTo(as_float, CV_32F);
  return as_float;
}

void check_params(const NccParams& p) {
  if (p.template_size < 3 || p.template_size % 2 == 0) throw ConfigError("ncc: templateSize must be odd and >= 3");
  if (p.search_size < 1 || p.search_size % 2 == 0) throw ConfigError("ncc: searchSize must be odd and >= 1");
  if (p.max_disparity < 0) throw ConfigError("ncc: maxDisparity must not be negative");
}

// Parabola vertex through (-1, before), (0, peak), (1, after), in [-0.5, 0.5].
double parabola_offset(double before, double peak, double after) {
  const double curvature = before - 2.0 * peak + after;
  if (!(curvature < 0.0)) return 0.0;  // not a maximum: keep the integer peak
  return std::clamp((before - after) / (2.0 * curvature), -0.5, 0.5);
}


// Sub-pixel peak of the score grid around the integer maximum `at`. With the
// full 3x3 neighbourhood inside the window: the vertex of the 2-D quadratic
// through it (second-order Taylor expansion, -H^-1 grad), which, unlike two
// separate 1-D parabolas, stays unbiased on a ridge that is tilted (an oblique
// edge at a half-pixel disparity). Otherwise, or where H is not negative
// definite, the 1-D parabola along each axis that has both neighbours.
cv::Point2d subpixel_offset(const cv::Mat& s, cv::Point at) {
  auto score = [&](int dx, int dy) { return s.at<double>(at.y + dy, at.x + dx); };
  auto inside = [&](int dx, int dy) {
    const int x = at.x + dx, y = at.y + dy;
    return x >= 0 && y >= 0 && x < s.cols && y < s.rows && s.at<double>(y, x) > kOutside;
  };
  const double peak = score(0, 0);
  bool all_inside = true;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) all_inside = all_inside && inside(dx, dy);
  if (all_inside) {
    const double gx = 0.5 * (score(1, 0) - score(-1, 0)), gy = 0.5 * (score(0, 1) - score(0, -1));
    const double hxx = score(1, 0) - 2.0 * peak + score(-1, 0), hyy = score(0, 1) - 2.0 * peak + score(0, -1);
    const double hxy = 0.25 * (score(1, 1) - score(1, -1) - score(-1, 1) + score(-1, -1));
    const double det = hxx * hyy - hxy * hxy;
    if (hxx < 0.0 && det > 0.0) {
      const double ox = -(hyy * gx - hxy * gy) / det, oy = -(hxx * gy - hxy * gx) / det;
      return {std::clamp(ox, -0.5, 0.5), std::clamp(oy, -0.5, 0.5)};
    }
  }
  cv::Point2d offset(0.0, 0.0);
  if (inside(-1, 0) && inside(1, 0)) offset.x = parabola_offset(score(-1, 0), peak, score(1, 0));
  if (inside(0, -1) && inside(0, 1)) offset.y = parabola_offset(score(0, -1), peak, score(0, 1));
  return offset;
}

}  // namespace

double ncc(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != CV_32FC1 || b.type() != CV_32FC1 || a.empty())
    throw ConfigError("ncc: patches must be non-empty CV_32FC1 of the same size");
  return ncc_with(a, stats_of(a), b);
}

std::vector<TrackedPoint> track_ncc(const Frame& left, const std::vector<cv::KeyPoint>& keypoints, const Frame& right,
                                    const NccParams& params, const std::vector<cv::Point2f>& starts) {
  check_params(params);
  if (!starts.empty() && starts.size() != keypoints.size())
    throw ConfigError("ncc: one start position per keypoint is needed (" + std::to_string(keypoints.size()) +
                      "), got " + std::to_string(starts.size()));
  const cv::Mat left_image = tracking_image(left, params);
  const cv::Mat right_image = tracking_image(right, params);
  const int t = params.template_size, h = t / 2, r = params.search_size / 2;
  const double n = static_cast<double>(t * t);
  const cv::Rect left_valid(h, h, left_image.cols - 2 * h, left_image.rows - 2 * h);
  const cv::Rect right_valid(h, h, right_image.cols - 2 * h, right_image.rows - 2 * h);
  const int window_cols = params.max_disparity + 2 * r + 1;
  const int window_rows = 2 * r + 1;
  // Window sums of the right image from integral images: every candidate's
  // mean and norm in O(1); only the cross term is summed per candidate.
  cv::Mat sum, sum_sq;
  cv::integral(right_image, sum, sum_sq, CV_64F, CV_64F);
  auto box = [t](const cv::Mat& integral, int x0, int y0) {
    return integral.at<double>(y0 + t, x0 + t) - integral.at<double>(y0, x0 + t) - integral.at<double>(y0 + t, x0) +
           integral.at<double>(y0, x0);
  };
  cv::Mat scores(window_rows, window_cols, CV_64FC1);
  cv::Mat centred(t, t, CV_32FC1);
  std::vector<float> cross(static_cast<std::size_t>(window_cols));

  std::vector<TrackedPoint> tracked;
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    const cv::Point2f& pt = keypoints[i].pt;
    const cv::Point centre(cvRound(pt.x), cvRound(pt.y));
    if (!left_valid.contains(centre)) continue;
    const cv::Mat tmpl = left_image(cv::Rect(centre.x - h, centre.y - h, t, t));
    const PatchStats tmpl_stats = stats_of(tmpl);
    if (tmpl_stats.centred_norm <= 0.0) continue;
    // Zero-mean template: sum (a - mean a)(b - mean b) = sum (a - mean a) b.
    tmpl.convertTo(centred, CV_32F, 1.0, -tmpl_stats.mean);

    // Where the window sits: around the keypoint, or around its start. A
    // start beyond any image would overflow the integer window bounds.
    cv::Point search = centre;
    if (!starts.empty()) {
      const cv::Point2f& s = starts[i];
      // 2^24 px is beyond any image; the test is false for NaN too.
      constexpr float kFar = 16777216.0f;
      if (!(std::abs(s.x) < kFar && std::abs(s.y) < kFar)) continue;
      search = cv::Point(cvRound(s.x), cvRound(s.y));
    }
    // Candidate (u, v) is scores(v - v0, u - u0); those whose template leaves
    // the right image keep kOutside.
    const int u0 = search.x - params.max_disparity - r;
    const int v0 = search.y - r;
    scores.setTo(kOutside);
    const int wx_begin = std::max(0, right_valid.x - u0);
    const int wx_end = std::min(window_cols, right_valid.x + right_valid.width - u0);
    const int wy_begin = std::max(0, right_valid.y - v0);
    const int wy_end = std::min(window_rows, right_valid.y + right_valid.height - v0);
    if (wx_begin >= wx_end || wy_begin >= wy_end) continue;  // the whole window leaves the right image
    double best = kOutside;
    cv::Point best_at(-1, -1);
    for (int wy = wy_begin; wy < wy_end; ++wy) {
      // Cross terms of one row of candidates: row by row of the template, each
      // template pixel times a contiguous run of the image (vectorisable).
      std::fill(cross.begin(), cross.end(), 0.0f);
      float* __restrict acc = cross.data() + wx_begin;  // no aliasing with the images: lets the loop vectorise
      const int run = wx_end - wx_begin;
      for (int ty = 0; ty < t; ++ty) {
        const float* a = centred.ptr<float>(ty);
        const float* __restrict b = right_image.ptr<float>(v0 + wy - h + ty) + (u0 - h + wx_begin);
        for (int tx = 0; tx < t; ++tx) {
          const float w = a[tx];
          for (int k = 0; k < run; ++k) acc[k] += w * b[k + tx];
        }
      }
      for (int wx = wx_begin; wx < wx_end; ++wx) {
        const int x0 = u0 + wx - h, y0 = v0 + wy - h;
        const double sum_b = box(sum, x0, y0), sum_bb = box(sum_sq, x0, y0);
        const double centred_b = sum_bb - sum_b * sum_b / n;
        double score = 0.0;  // a flat candidate cannot match
        if (centred_b > 1e-12 * (sum_bb + 1e-30))
          score = cross[static_cast<std::size_t>(wx)] / (tmpl_stats.centred_norm * std::sqrt(centred_b));
        scores.at<double>(wy, wx) = score;
        if (score > best) {
          best = score;
          best_at = cv::Point(wx, wy);
        }
      }
    }
    if (best_at.x < 0 || best < params.min_ncc) continue;

    const cv::Point2d offset = subpixel_offset(scores, best_at);
    TrackedPoint tp;
    tp.index = static_cast<int>(i);
    tp.peak = cv::Point(u0 + best_at.x, v0 + best_at.y);
    tp.position = cv::Point2f(static_cast<float>(tp.peak.x + offset.x + (pt.x - centre.x)),
                              static_cast<float>(tp.peak.y + offset.y + (pt.y - centre.y)));
    tp.score = best;
    tracked.push_back(tp);
  }
  return tracked;
}

}  // namespace firebot

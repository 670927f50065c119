#include "bench/image_stats_survey.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/progress.h"
#include "features/frame_preparation.h"

namespace firebot {
namespace {

namespace fs = std::filesystem;

// Welford's running mean and variance over the finite values added.
class Accumulator {
 public:
  void add(double x) {
    if (!std::isfinite(x)) return;
    ++n_;
    const double delta = x - mean_;
    mean_ += delta / static_cast<double>(n_);
    m2_ += delta * (x - mean_);
  }
  Spread spread() const {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    if (n_ == 0) return {0, nan, nan};
    return {n_, mean_, n_ > 1 ? std::sqrt(m2_ / static_cast<double>(n_ - 1)) : 0.0};
  }

 private:
  std::size_t n_ = 0;
  double mean_ = 0.0;
  double m2_ = 0.0;
};

struct CameraAccumulators {
  Accumulator slope, peak, peak_f, g50, g90, g99, noise, noise_raw, column, row, saturated, zero, mean, stddev, masked;
  std::size_t frames = 0;
  std::size_t frozen_skipped = 0;
  int bit_depth = 0;
};

cv::Mat both_usable(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  cv::Mat out;
  cv::bitwise_and(a, b, out);
  return out;
}

// The usable pixels that the AGC did not clip to 0 or 255: a clipped pixel
// shows neither noise nor stripes (the brightness gain alone saturates a
// tenth of a hot garage frame beyond the hot mask).
cv::Mat unclipped(const Frame& frame) {
  cv::Mat inside;
  cv::inRange(frame.img8, cv::Scalar(1), cv::Scalar(254), inside);
  return both_usable(frame.mask, inside);
}

void add_spatial(CameraAccumulators& acc, const Frame& frame, const ImageStatsOptions& options) {
  const SpectrumFit fit = power_spectrum_slope(frame.img8, frame.mask, options.band);
  acc.slope.add(fit.slope);
  acc.peak.add(fit.peak_ratio);
  acc.peak_f.add(fit.peak_cycles_per_px);
  const GradientPercentiles g = gradient_percentiles(frame.img8, frame.mask);
  acc.g50.add(g.p50);
  acc.g90.add(g.p90);
  acc.g99.add(g.p99);
  const cv::Mat unclipped_pixels = unclipped(frame);
  acc.column.add(column_noise(frame.img8, unclipped_pixels));
  acc.row.add(row_noise(frame.img8, unclipped_pixels));
  const IntensityStats s = intensity_stats(frame.img8);
  acc.saturated.add(s.saturated_fraction);
  acc.zero.add(s.zero_fraction);
  acc.mean.add(s.mean);
  acc.stddev.add(s.stddev);
  acc.masked.add(frame.mask.empty() ? 0.0
                                    : 1.0 - cv::countNonZero(frame.mask) / static_cast<double>(frame.mask.total()));
  acc.bit_depth = frame.source_bit_depth;
  ++acc.frames;
}

// `a` and `b` are consecutive frames of one camera, neither frozen.
void add_temporal(CameraAccumulators& acc, const Frame& a, const Frame& b, const ImageStatsOptions& options) {
  const cv::Mat pixels =
      low_gradient_pixels(a.img8, b.img8, both_usable(unclipped(a), unclipped(b)), options.low_gradient_percentile);
  acc.noise.add(temporal_noise(a.img8, b.img8, pixels));
  if (a.source_bit_depth == 16) acc.noise_raw.add(temporal_noise(a.raw16, b.raw16, pixels));
}

std::string folder_name(const fs::path& root) {
  const fs::path clean = root.lexically_normal();
  const std::string name = (clean.has_filename() ? clean : clean.parent_path()).filename().string();
  return name.empty() ? root.string() : name;
}

// The selected pairs and, after each, the next pair of the sequence (its
// temporal partner), ascending and without repeats.
std::vector<std::size_t> pairs_to_load(const std::vector<std::size_t>& selected, std::size_t available) {
  std::vector<std::size_t> load;
  for (std::size_t i : selected) {
    if (load.empty() || load.back() < i) load.push_back(i);
    if (i + 1 < available) load.push_back(i + 1);
  }
  return load;
}

ImageStatsRow to_row(const CameraAccumulators& acc, const fs::path& root, const char* camera) {
  ImageStatsRow row;
  row.dataset = folder_name(root);
  row.path = root.string();
  row.camera = camera;
  row.source_bit_depth = acc.bit_depth;
  row.frames = acc.frames;
  row.frozen_skipped = acc.frozen_skipped;
  row.spectrum_slope = acc.slope.spread();
  row.peak_ratio = acc.peak.spread();
  row.peak_cycles_per_px = acc.peak_f.spread();
  row.gradient_p50 = acc.g50.spread();
  row.gradient_p90 = acc.g90.spread();
  row.gradient_p99 = acc.g99.spread();
  row.temporal_noise = acc.noise.spread();
  row.temporal_noise_raw = acc.noise_raw.spread();
  row.column_noise = acc.column.spread();
  row.row_noise = acc.row.spread();
  row.saturated_fraction = acc.saturated.spread();
  row.zero_fraction = acc.zero.spread();
  row.mean = acc.mean.spread();
  row.stddev = acc.stddev.spread();
  row.masked_fraction = acc.masked.spread();
  return row;
}

std::vector<ImageStatsRow> survey_one(const fs::path& root, const ImageStatsOptions& options) {
  const AslDataset dataset(root);
  std::vector<std::size_t> selected;
  try {
    selected = dataset.select(options.selection);
  } catch (const ConfigError& e) {
    throw DataError(root, e.what());  // name the sequence the selection does not fit
  }
  if (selected.empty()) throw DataError(root, "no stereo pairs to measure (none paired, or the selection is empty)");

  const std::vector<std::size_t> load = pairs_to_load(selected, dataset.pairs().size());
  FramePreparation preparation(options.thermal);  // AGC, hot mask, frozen flag; no rectification
  PrefetchingReader reader(dataset, load);
  Progress progress("image-stats " + folder_name(root), load.size(), options.progress);
  CameraAccumulators left, right;
  std::optional<StereoFrame> previous;
  bool previous_selected = false;
  std::size_t next_selected = 0;
  while (auto pair = reader.next()) {
    progress.advance();
    const bool is_selected = next_selected < selected.size() && selected[next_selected] == pair->index;
    if (is_selected) ++next_selected;
    const bool consecutive = previous && previous_selected && previous->index + 1 == pair->index;
    for (int side = 0; side < (options.right ? 2 : 1); ++side) {
      Frame& frame = side == 0 ? pair->left : pair->right;
      CameraAccumulators& acc = side == 0 ? left : right;
      preparation.prepare(frame, side == 0 ? Side::Left : Side::Right);
      if (is_selected) {
        if (frame.frozen && options.skip_frozen)
          ++acc.frozen_skipped;
        else
          add_spatial(acc, frame, options);
      }
      const Frame* before = consecutive ? (side == 0 ? &previous->left : &previous->right) : nullptr;
      if (before && !before->frozen && !frame.frozen) add_temporal(acc, *before, frame, options);
    }
    previous = std::move(pair);
    previous_selected = is_selected;
  }
  std::vector<ImageStatsRow> rows{to_row(left, root, "left")};
  if (options.right) rows.push_back(to_row(right, root, "right"));
  return rows;
}

Json to_json(const Spread& s) {
  if (s.n == 0) return {{"n", 0}, {"mean", nullptr}, {"std", nullptr}};
  return {{"n", s.n}, {"mean", s.mean}, {"std", s.stddev}};
}

Json method_json(const ImageStatsOptions& options) {
  return {
      {"image", "8-bit AGC output and hot mask of the frame preparation (features/frame_preparation.h), not rectified"},
      {"spectrum",
       {{"what",
         "2-D DFT of the mean-removed (masked pixels set to the mean), Hann-windowed image; |F|^2 averaged in "
         "log-spaced radial bins; least-squares line of log P on log f, every bin weighted the same"},
        {"band_low_cycles_per_image", options.band.low_cycles_per_image},
        {"band_low_of", "the shorter image side"},
        {"band_high_cycles_per_px", options.band.high_cycles_per_px},
        {"bins", options.band.bins},
        {"peak_ratio", "largest ratio of one spectral sample in the band to the fitted power law at its frequency"}}},
      {"gradient",
       "Sobel 3x3 / 8 (a ramp of slope s gives s), magnitude, on usable pixels off the 1-px border; "
       "grey levels per pixel"},
      {"temporal_noise",
       {{"what",
         "frame i against pair i + 1 of the sequence: 1.4826 x median|d - median d| / sqrt(2), d = difference, "
         "over usable pixels where both frames' Sobel magnitude is at or below the given percentile; grouped "
         "median for integer images"},
        {"low_gradient_percentile", options.low_gradient_percentile},
        {"pixels", "usable (hot mask) and not clipped to 0 or 255 by the AGC in either frame"},
        {"raw", "the same pixels on the raw 16-bit counts (16-bit sources only)"}}},
      {"column_noise",
       "std over columns of the per-column interquartile mean over usable, unclipped rows of (image - "
       "9-px horizontal quadratic Savitzky-Golay fit), / sqrt(1 - 59/231); grey levels"},
      {"row_noise", "the same with rows and columns swapped"},
      {"intensity", "saturated (255) and zero fractions, mean and std of the AGC output over the whole image"},
      {"spread", "mean and sample std over the measured frames (temporal noise: over the consecutive pairs)"}};
}

}  // namespace

std::vector<ImageStatsRow> survey_image_stats(const ImageStatsOptions& options) {
  if (options.datasets.empty()) throw ConfigError("image statistics: no dataset given");
  if (!(options.low_gradient_percentile > 0.0 && options.low_gradient_percentile <= 100.0))
    throw ConfigError("image statistics: low_gradient_percentile must be in (0, 100]");
  std::vector<ImageStatsRow> rows;
  for (const auto& root : options.datasets) {
    auto more = survey_one(root, options);
    rows.insert(rows.end(), more.begin(), more.end());
  }
  return rows;
}

Json to_json(const std::vector<ImageStatsRow>& rows, const ImageStatsOptions& options) {
  Json out = Json::array();
  for (const auto& r : rows)
    out.push_back({{"dataset", r.dataset},
                   {"path", r.path},
                   {"camera", r.camera},
                   {"source_bit_depth", r.source_bit_depth},
                   {"frames", r.frames},
                   {"frozen_skipped", r.frozen_skipped},
                   {"stats",
                    {{"spectrum_slope", to_json(r.spectrum_slope)},
                     {"peak_ratio", to_json(r.peak_ratio)},
                     {"peak_cycles_per_px", to_json(r.peak_cycles_per_px)},
                     {"gradient_p50", to_json(r.gradient_p50)},
                     {"gradient_p90", to_json(r.gradient_p90)},
                     {"gradient_p99", to_json(r.gradient_p99)},
                     {"temporal_noise", to_json(r.temporal_noise)},
                     {"temporal_noise_raw", to_json(r.temporal_noise_raw)},
                     {"column_noise", to_json(r.column_noise)},
                     {"row_noise", to_json(r.row_noise)},
                     {"saturated_fraction", to_json(r.saturated_fraction)},
                     {"zero_fraction", to_json(r.zero_fraction)},
                     {"mean", to_json(r.mean)},
                     {"stddev", to_json(r.stddev)},
                     {"masked_fraction", to_json(r.masked_fraction)}}}});
  const auto& s = options.selection;
  return {{"schema", "firebot.image-stats/1"},
          {"method", method_json(options)},
          {"protocol",
           {{"selection", {{"first", s.first}, {"count", s.count ? Json(*s.count) : Json(0)}, {"stride", s.stride}}},
            {"cameras", options.right ? Json::array({"left", "right"}) : Json::array({"left"})},
            {"skip_frozen", options.skip_frozen},
            {"thermal", to_json(options.thermal)}}},
          {"sequences", out}};
}

}  // namespace firebot

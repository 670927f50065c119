#include "core/thermal.h"

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace firebot {

cv::Mat hot_region_mask(const cv::Mat& raw16, int max_intensity, int margin_px) {
  if (raw16.type() != CV_16UC1) throw Error("hot_region_mask: expected a CV_16UC1 image");
  cv::Mat hot;
  // compare() gives 255 where raw16 > max_intensity.
  cv::compare(raw16, cv::Scalar(max_intensity), hot, cv::CMP_GT);
  if (margin_px > 0 && cv::countNonZero(hot) > 0) {
    const int size = 2 * margin_px + 1;
    cv::dilate(hot, hot, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(size, size)));
  }
  cv::Mat usable;
  cv::bitwise_not(hot, usable);
  return usable;
}

bool FrozenFrameDetector::update(const cv::Mat& raw) {
  bool frozen = false;
  if (!previous_.empty() && previous_.size() == raw.size() && previous_.type() == raw.type()) {
    last_diff_ = cv::norm(raw, previous_, cv::NORM_L1) / static_cast<double>(raw.total());
    frozen = last_diff_ <= threshold_;
  } else {
    last_diff_ = -1.0;
  }
  run_length_ = frozen ? run_length_ + 1 : 0;
  raw.copyTo(previous_);
  return frozen;
}

void FrozenFrameDetector::reset() {
  previous_.release();
  run_length_ = 0;
  last_diff_ = -1.0;
}

const ParamSchema& hot_mask_schema() {
  static const ParamSchema schema = {
      {"enabled", true, "mask pixels above agc.max_intensity for detection"},
      {"margin_px", 5, "dilation radius around hot pixels [px]", 0.0, 100.0},
  };
  return schema;
}

const ParamSchema& frozen_schema() {
  static const ParamSchema schema = {
      {"max_mean_abs_diff", 0.5,
       "a frame whose mean absolute raw difference to the previous one is at most this is frozen (FFC)", 0.0,
       65535.0},
  };
  return schema;
}


ThermalParams thermal_params_from_file(const std::string& file) {
  const Json config = read_json_file(file);
  try {
    return thermal_params_from_json(config);
  } catch (const ConfigError& e) {
    throw ConfigError(file + ": " + e.what());
  }
}

ThermalParams thermal_params_from_json(const Json& config) {
  const ParamSchema sections = {
      {"agc", Json::object(), "linear AGC, eqs. 9-11"},
      {"hot_mask", Json::object(), "hot-region mask"},
      {"frozen", Json::object(), "frozen-frame detection"},
  };
  const Json top = resolve_params(sections, config, "thermal config");
  ThermalParams out;
  out.agc = agc_params_from_json(top["agc"]);
  const Json hot = resolve_params(hot_mask_schema(), top["hot_mask"], "hot_mask");
  out.hot_mask_enabled = hot["enabled"].get<bool>();
  out.hot_mask_margin_px = hot["margin_px"].get<int>();
  const Json frozen = resolve_params(frozen_schema(), top["frozen"], "frozen");
  out.frozen_max_mean_abs_diff = frozen["max_mean_abs_diff"].get<double>();
  return out;
}

Json to_json(const ThermalParams& params) {
  return {{"agc", to_json(params.agc)},
          {"hot_mask", {{"enabled", params.hot_mask_enabled}, {"margin_px", params.hot_mask_margin_px}}},
          {"frozen", {{"max_mean_abs_diff", params.frozen_max_mean_abs_diff}}}};
}

ThermalStats preprocess_frame(Frame& frame, const ThermalParams& params, FrozenFrameDetector& frozen) {
  if (frame.raw16.empty()) throw Error("preprocess_frame: frame has no raw image");
  ThermalStats stats;
  const bool is_16bit = frame.source_bit_depth == 16;
  stats.agc = apply_agc(is_16bit ? frame.raw16 : frame.img8, params.agc);
  frame.img8 = stats.agc.img8;

  if (is_16bit && params.hot_mask_enabled) {
    cv::Mat usable = hot_region_mask(frame.raw16, params.agc.max_intensity, params.hot_mask_margin_px);
    if (!frame.mask.empty()) cv::bitwise_and(usable, frame.mask, usable);
    frame.mask = usable;
  }
  if (!frame.mask.empty())
    stats.masked_fraction = 1.0 - static_cast<double>(cv::countNonZero(frame.mask)) / static_cast<double>(frame.mask.total());

  frame.frozen = frozen.update(frame.raw16);
  stats.frozen = frame.frozen;
  return stats;
}

}  // namespace firebot

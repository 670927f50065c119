#include "features/frame_preparation.h"

namespace firebot {

FramePreparation::FramePreparation(ThermalParams thermal, std::optional<Rectification> rectification)
    : thermal_(std::move(thermal)),
      rectification_(std::move(rectification)),
      frozen_left_(thermal_.frozen_max_mean_abs_diff),
      frozen_right_(thermal_.frozen_max_mean_abs_diff) {}

ThermalStats FramePreparation::prepare(Frame& frame, Side side) {
  const bool left = side == Side::Left;
  ThermalStats stats = preprocess_frame(frame, thermal_, left ? frozen_left_ : frozen_right_);
  if (rectification_) rectify_frame(frame, *rectification_, left);
  return stats;
}

bool FramePreparation::prepare(StereoFrame& pair) {
  prepare(pair.left, Side::Left);
  prepare(pair.right, Side::Right);
  return !pair.left.frozen && !pair.right.frozen;
}

StereoFrame FramePreparation::load(const AslDataset& dataset, std::size_t index) {
  StereoFrame pair = dataset.load_pair(index);
  prepare(pair);
  return pair;
}

void FramePreparation::reset() {
  frozen_left_.reset();
  frozen_right_.reset();
}

}  // namespace firebot

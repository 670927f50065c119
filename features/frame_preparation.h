#pragma once
// The one frame-preparation stage: everything between a loaded image and
// what the feature plugins see, for the benchmark, the keypoint survey, the
// CNN patch export, the micro-benchmarks, the tests and the SLAM alike:
//
//   load -> AGC (8-bit view) -> hot mask -> frozen flag -> rectify
//
// per side, for 8- and 16-bit sources (core/thermal.h says what each step
// does with 8-bit input). Frozen detection compares a camera's frame with
// its previous one, so one FramePreparation follows one stream of pairs in
// time order; use a new one (or reset()) for another sequence.

#include <optional>

#include "core/calibration.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"

namespace firebot {

enum class Side { Left, Right };

class FramePreparation {
 public:
  // Without a rectification the frames stay in the cameras' geometry.
  explicit FramePreparation(ThermalParams thermal = {}, std::optional<Rectification> rectification = std::nullopt);

  // AGC, hot mask and frozen flag of one camera's frame, then its
  // rectification; returns what the thermal steps did.
  ThermalStats prepare(Frame& frame, Side side);
  // Both sides of a pair; true when neither is frozen (a repeated image
  // says nothing new about the scene).
  bool prepare(StereoFrame& pair);
  // Loads pair `index` of the dataset and prepares it.
  StereoFrame load(const AslDataset& dataset, std::size_t index);

  const ThermalParams& thermal() const { return thermal_; }
  const Rectification* rectification() const { return rectification_ ? &*rectification_ : nullptr; }
  // Forgets the previous frames (a new sequence starts).
  void reset();

 private:
  ThermalParams thermal_;
  std::optional<Rectification> rectification_;
  FrozenFrameDetector frozen_left_, frozen_right_;
};

}  // namespace firebot

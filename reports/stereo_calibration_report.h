#pragma once
// What `firebot calib stereo` writes besides the calibration itself:
// stereo_calibration.json (every number), stereo_calibration.md (the
// thesis's quality numbers, table 4's comparison, the error map) and two
// SVGs: where in the image the rectified rows disagree (eq. 19 per region,
// figs. 5.3-5.4) and which board views were fitted.

#include <filesystem>
#include <optional>

#include "calib/stereo_calibration.h"
#include "core/params.h"

namespace firebot::report {

Json stereo_calibration_json(const calib::StereoCalibrationResult& result,
                             const calib::StereoCalibrationOptions& options,
                             const std::optional<StereoCalibration>& reference);

// Writes the JSON, Markdown and SVG files into `out` (which exists).
void write_stereo_calibration_report(const std::filesystem::path& out, const calib::StereoCalibrationResult& result,
                                     const calib::StereoCalibrationOptions& options,
                                     const std::optional<StereoCalibration>& reference);

}  // namespace firebot::report

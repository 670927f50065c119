#pragma once
// The IMU samples of a sequence, made fit for preintegration: sorted by time,
// one sample per stamp, no NaN or infinite value. Every repair is reported
// once per kind of problem (count, first sample affected), so a user sees
// what the file had wrong without a warning per line.

#include <string>
#include <vector>

#include "core/frame.h"
#include "datasets/asl_dataset.h"
#include "slam/imu_preintegration.h"

namespace firebot::slam {

struct ImuGap {
  TimestampNs start_ns = 0, end_ns = 0;  // the samples on either side: [start, end)
  double seconds() const { return ns_to_seconds(end_ns - start_ns); }
};

class ImuStream {
 public:
  ImuStream() = default;
  // `source` names where the samples came from (a file), for the messages.
  ImuStream(std::vector<ImuSample> samples, std::string source);

  const std::vector<ImuSample>& samples() const { return samples_; }
  const std::string& source() const { return source_; }
  bool empty() const { return samples_.empty(); }
  // One line per kind of repair, e.g. "imu0/data.csv: 3 samples out of time
  // order (first: sample 12, t = ... ns); sorted by time".
  std::vector<std::string> warnings() const { return warnings_; }

  // A copy in another clock: every stamp minus offset_ns (camera clock =
  // IMU stamp - offset). Throws firebot::Error if a stamp would overflow.
  ImuStream shift(TimestampNs offset_ns) const;

  // The gaps between consecutive samples longer than min_gap_s.
  std::vector<ImuGap> gaps(double min_gap_s) const;
  // Whether there are samples at or before t0 and at or after t1 (gaps are
  // preintegrate()'s to report).
  bool covers(TimestampNs t0_ns, TimestampNs t1_ns) const;

  // preintegrate() over these samples; an empty stream or an interval it
  // does not cover is a DataError naming the source.
  Preintegration preintegrate(TimestampNs t0_ns, TimestampNs t1_ns, const ImuBias& bias, const ImuNoise& noise,
                              double max_gap_s = 0.5) const;

 private:
  std::vector<ImuSample> samples_;
  std::string source_;
  std::vector<std::string> warnings_;
};

}  // namespace firebot::slam

#include "slam/imu_stream.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/error.h"

namespace firebot::slam {

namespace {

bool finite(const cv::Vec3d& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

// Where a problem was first seen: the 1-based position in the input and the stamp.
std::string first_at(std::size_t index, TimestampNs t_ns) {
  return "first: sample " + std::to_string(index + 1) + ", t = " + std::to_string(t_ns) + " ns";
}

std::string samples_word(std::size_t n) { return std::to_string(n) + (n == 1 ? " sample" : " samples"); }

// Input position travels with each sample, so a warning can name the sample
// as the file had it even after sorting.
struct Indexed {
  ImuSample sample;
  std::size_t index = 0;
};

std::vector<Indexed> drop_non_finite(const std::vector<ImuSample>& in, const std::string& source,
                                     std::vector<std::string>& warnings) {
  std::vector<Indexed> out;
  out.reserve(in.size());
  std::size_t dropped = 0, first = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (finite(in[i].gyro) && finite(in[i].accel)) {
      out.push_back({in[i], i});
    } else if (dropped++ == 0) {
      first = i;
    }
  }
  if (dropped > 0)
    warnings.push_back(source + ": " + samples_word(dropped) + " with a NaN or infinite value dropped (" +
                       first_at(first, in[first].t_ns) + ")");
  return out;
}

void sort_by_time(std::vector<Indexed>& samples, const std::string& source, std::vector<std::string>& warnings) {
  std::size_t out_of_order = 0, first = 0;
  for (std::size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].sample.t_ns < samples[i - 1].sample.t_ns && out_of_order++ == 0) first = i;
  }
  if (out_of_order == 0) return;
  warnings.push_back(source + ": " + samples_word(out_of_order) + " earlier than the sample before (" +
                     first_at(samples[first].index, samples[first].sample.t_ns) + "); sorted by time");
  // Stable: of two samples with one stamp, the file's first stays first (and is the one kept).
  std::stable_sort(samples.begin(), samples.end(),
                   [](const Indexed& a, const Indexed& b) { return a.sample.t_ns < b.sample.t_ns; });
}

// Keeps the first sample of each stamp (sorted input).
void drop_duplicate_stamps(std::vector<Indexed>& samples, const std::string& source,
                           std::vector<std::string>& warnings) {
  std::vector<Indexed> kept;
  kept.reserve(samples.size());
  std::size_t dropped = 0;
  const Indexed* first = nullptr;
  for (const Indexed& s : samples) {
    if (!kept.empty() && kept.back().sample.t_ns == s.sample.t_ns) {
      if (dropped++ == 0) first = &s;
      continue;
    }
    kept.push_back(s);
  }
  if (dropped > 0)
    warnings.push_back(source + ": " + samples_word(dropped) + " with the stamp of an earlier sample dropped (" +
                       first_at(first->index, first->sample.t_ns) + ")");
  samples = std::move(kept);
}

}  // namespace

ImuStream::ImuStream(std::vector<ImuSample> samples, std::string source) : source_(std::move(source)) {
  std::vector<Indexed> clean = drop_non_finite(samples, source_, warnings_);
  sort_by_time(clean, source_, warnings_);
  drop_duplicate_stamps(clean, source_, warnings_);
  samples_.reserve(clean.size());
  for (const Indexed& s : clean) samples_.push_back(s.sample);
}

ImuStream ImuStream::shift(TimestampNs offset_ns) const {
  ImuStream out = *this;
  for (ImuSample& s : out.samples_) {
    if (__builtin_sub_overflow(s.t_ns, offset_ns, &s.t_ns))
      throw Error(source_ + ": shifting the IMU stamps by " + std::to_string(offset_ns) + " ns overflows");
  }
  return out;
}

std::vector<ImuGap> ImuStream::gaps(double min_gap_s) const {
  std::vector<ImuGap> out;
  for (std::size_t i = 1; i < samples_.size(); ++i) {
    const ImuGap gap{samples_[i - 1].t_ns, samples_[i].t_ns};
    if (gap.seconds() > min_gap_s) out.push_back(gap);
  }
  return out;
}

bool ImuStream::covers(TimestampNs t0_ns, TimestampNs t1_ns) const {
  return !samples_.empty() && t0_ns <= t1_ns && samples_.front().t_ns <= t0_ns && samples_.back().t_ns >= t1_ns;
}

Preintegration ImuStream::preintegrate(TimestampNs t0_ns, TimestampNs t1_ns, const ImuBias& bias,
                                       const ImuNoise& noise, double max_gap_s) const {
  if (samples_.empty()) throw DataError(source_, "no usable IMU samples to preintegrate");
  try {
    return slam::preintegrate(samples_, t0_ns, t1_ns, bias, noise, max_gap_s);
  } catch (const DataError&) {
    throw;
  } catch (const Error& e) {
    throw DataError(source_, e.what());
  }
}

}  // namespace firebot::slam

#pragma once
// A feature pipeline of the benchmark and of the SLAM: extractor + optional
// descriptor + matcher, built from the JSON pipeline objects of DESIGN.md:
//   { "name": "SURF-BRIEF", "extractor": {"type": "surf", "params": {...}},
//     "descriptor": {"type": "brief"}, "matcher": {"type": "bruteforce"} }
// A pipeline whose matcher tracks (the gradient method's NCC tracker) has no
// descriptor and detects on the left image only. Its parts are public: the
// SLAM frontend calls features() per frame with its own budget and mask and
// the matcher's knn / ratio / window searches; the benchmark times run()
// (bench/bench_runner.cpp).

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/params.h"
#include "features/features.h"

namespace firebot {

// What one stereo pair gives: keypoints of both images (for a tracker the
// right ones are the tracked positions) and the matches. `left` and `right`
// hold what the descriptor described; a descriptor drops keypoints it cannot
// describe (FREAK and BRISK many of ORB's large ones near the border), so
// the counts of the detector come separately: they are eq. 39's N_kl, the
// same for every descriptor on one detector, as in the thesis's tables.
struct PairFeatures {
  std::vector<cv::KeyPoint> left;
  std::vector<cv::KeyPoint> right;
  std::vector<cv::DMatch> matches;
  std::size_t detected_left = 0, detected_right = 0;
};

class Pipeline {
 public:
  // `where` names the source (config file and index) in error messages.
  Pipeline(const Json& spec, const std::string& where);

  const std::string& name() const { return name_; }
  const std::string& extractor_type() const { return extractor_type_; }
  const std::string& descriptor_type() const { return descriptor_type_; }  // empty for trackers
  const std::string& matcher_type() const { return matcher_type_; }
  bool tracks() const { return matcher_->tracks(); }

  const Extractor& extractor() const { return *extractor_; }
  const Descriptor* descriptor() const { return descriptor_.get(); }  // nullptr for trackers
  const Matcher& matcher() const { return *matcher_; }

  // Keypoints and descriptors of one frame (detect_and_describe).
  FeatureSet features(const Frame& frame, const DetectOptions& options = {}) const;

  // The benchmark's protocol on a preprocessed, rectified pair: features of
  // both images and the matcher's match(), or features of the left image
  // and the matcher's track() into the right one.
  PairFeatures run(const Frame& left, const Frame& right) const;

 private:
  std::string name_, extractor_type_, descriptor_type_, matcher_type_;
  std::unique_ptr<Extractor> extractor_;
  std::unique_ptr<Descriptor> descriptor_;
  std::unique_ptr<Matcher> matcher_;
};

// Reads {"schema": "firebot.pipelines/1", "pipelines": [...]}: every pipeline
// is built (so unknown plugins and parameters fail here, naming the file,
// the pipeline and the valid names), and names must be unique.
std::vector<std::unique_ptr<Pipeline>> load_pipelines(const std::filesystem::path& config_file);
std::vector<std::unique_ptr<Pipeline>> load_pipelines(const Json& config, const std::string& where);

}  // namespace firebot

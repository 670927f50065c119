// `firebot train-freak`: selects FREAK's 512 test pairs from training images
// by the paper's procedure (features/plugins/common/freak_training.h) and writes them
// as a versioned pairs file (the shipped one is features/plugins/data/freak_pairs_v1.txt).

#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "apps/commands.h"
#include "core/error.h"
#include "features/plugins/common/binary_pattern.h"
#include "features/plugins/common/freak_training.h"

namespace firebot::cli {

namespace {

struct TrainFreakOptions {
  std::vector<std::string> inputs;  // folders (searched recursively) or glob patterns
  std::string out;
  int max_keypoints = 50000;
  std::string note;
};

bool is_image_file(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".pgm" || ext == ".tif" || ext == ".tiff" || ext == ".jpg" || ext == ".bmp";
}

// Every image file named by the inputs, sorted (so training is deterministic).
std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const auto& input : inputs) {
    std::vector<cv::String> found;
    try {
      cv::glob(input, found, std::filesystem::is_directory(input));
    } catch (const cv::Exception&) {
      found.clear();  // a pattern in a folder that does not exist: reported below
    }
    std::size_t images = 0;
    for (const auto& file : found)
      if (is_image_file(file)) {
        files.push_back(file);
        ++images;
      }
    if (images == 0) throw DataError(input, "no image files (png, pgm, tif, jpg, bmp) found");
  }
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());
  return files;
}

// 8-bit images: 16-bit ones are stretched linearly over their own range.
cv::Mat read_training_image(const std::string& file) {
  const cv::Mat image = cv::imread(file, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw DataError(file, "cannot read image");
  if (image.type() == CV_8UC1) return image;
  cv::Mat image8;
  cv::normalize(image, image8, 0, 255, cv::NORM_MINMAX, CV_8UC1);
  return image8;
}

// "N images, K keypoints" for the files that came from one --images input.
std::string input_summary(const std::string& input, const std::vector<std::string>& files,
                          const freak::TrainingResult& result) {
  const std::vector<std::string> own = expand_inputs({input});
  int images = 0, keypoints = 0;
  for (std::size_t i = 0; i < files.size(); ++i)
    if (std::find(own.begin(), own.end(), files[i]) != own.end()) {
      ++images;
      keypoints += result.keypoints_per_image[i];
    }
  return std::to_string(images) + " images, " + std::to_string(keypoints) + " keypoints";
}

int run_train_freak(const TrainFreakOptions& options) {
  const std::vector<std::string> files = expand_inputs(options.inputs);
  std::vector<cv::Mat> images;
  for (const auto& file : files) images.push_back(read_training_image(file));

  freak::TrainingSetOptions training;
  training.max_keypoints = options.max_keypoints;
  const freak::TrainingResult result = freak::train_pairs(images, training);

  std::vector<int> numbers;
  for (const auto& [a, b] : result.pairs) numbers.insert(numbers.end(), {a, b});
  std::ostringstream summary;
  summary << "trained by `firebot train-freak` on " << files.size() << " images, " << result.keypoints
          << " ORB keypoints (nFeatures " << training.keypoints_per_image << " per image), final |correlation| < "
          << std::fixed << std::setprecision(2) << result.threshold;
  std::vector<std::string> comments{
      "FREAK test pairs, Alahi et al. 2012, selected from the 903 pairs of the 43-point pattern",
      summary.str(),
      "sampling: patternScale=15 nOctaves=4 scaleNormalized=true orientationNormalized=true",
  };
  for (const auto& input : options.inputs) comments.push_back("input " + input + ": " + input_summary(input, files, result));
  if (!options.note.empty()) comments.push_back("training set: " + options.note);
  comments.push_back("columns: a b (point indices of freak::retina_pattern(); test bit = I(a) - I(b) > 0)");
  binary::write_binary_pattern(options.out, "freak", 1, 2, numbers, comments);
  std::cout << "train-freak: " << result.pairs.size() << " pairs from " << result.keypoints << " keypoints ("
            << files.size() << " images), threshold " << result.threshold << ", wrote " << options.out << '\n';
  return 0;
}

void add_train_freak_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("train-freak", "Select FREAK's 512 test pairs from training images");
  auto options = std::make_shared<TrainFreakOptions>();
  cmd->add_option("--images", options->inputs, "Image folders (recursive) or glob patterns")->required();
  cmd->add_option("--out", options->out, "Output pairs file")->required();
  cmd->add_option("--max-keypoints", options->max_keypoints, "Training keypoints over all images")
      ->check(CLI::Range(2, 10000000));
  cmd->add_option("--note", options->note, "What the images are, recorded in the file header");
  cmd->callback([&action, options] {
    action = [options] { return run_train_freak(*options); };
  });
}

const CommandRegistrar kRegisterTrainFreak("train-freak", add_train_freak_command);

}  // namespace
}  // namespace firebot::cli

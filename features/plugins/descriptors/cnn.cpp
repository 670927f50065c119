// CNN descriptor (thesis sec. 4.3): the branch of the siamese network trained
// by cnn/train.py, exported to ONNX and run with OpenCV's cv::dnn. Float
// descriptors, unit length, matched with L2 (sec. 4.3.4).
//
// - Patches: features/cnn_patch.h, the same code that exported the
//   training patches (window = patchScale x keypoint size, resampled to
//   inputSize, standardised per patch), so training and deployment see the
//   same input. 8-bit (the AGC view, as trained) or 16-bit raw counts: the
//   per-patch standardisation removes the scale difference.
// - The network's raw output is L2-normalised here, not in the graph, as in
//   training (cnn/model.py: DescriptorNet.describe).
// - Inference runs in batches of batchSize; with threads > 1 the keypoints are
//   split into that many contiguous slices, each run by its own copy of the
//   network (cv::dnn::Net::forward is not thread-safe), so the result does not
//   depend on the thread count. The benchmark sets cv::setNumThreads(1); these
//   threads are the plugin's own, so a `threads` > 1 row is timed on more
//   than one core (its run file records the parameter).
// - A missing or unreadable model, one that does not take inputSize x
//   inputSize patches, or one whose output is not descriptorSize long is a
//   DataError naming the file, raised when the plugin is created.

#include <filesystem>
#include <mutex>
#include <opencv2/dnn.hpp>
#include <thread>

#include "core/data_paths.h"
#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/cnn_patch.h"

namespace firebot {
namespace {

namespace fs = std::filesystem;

// The shipped model of a configuration: cnn/models/cnn<input>_d<size>.onnx,
// found among the data roots (core/data_paths.h).
fs::path model_path(const std::string& configured, int input_size, int descriptor_size) {
  if (!configured.empty()) return configured;
  const fs::path relative = fs::path("cnn") / "models" /
                            ("cnn" + std::to_string(input_size) + "_d" + std::to_string(descriptor_size) + ".onnx");
  try {
    return find_data_file(relative);
  } catch (const DataError&) {
    // Not every size is shipped. The parameters are checked after the path
    // is made (a bad inputSize is a ConfigError), and load_net() says how to
    // train a missing model: name the source tree's place, as before.
    return data_roots().back() / relative;
  }
}

cv::dnn::Net load_net(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    throw DataError(file, "CNN model not found (train one with scripts/train_cnn.sh, or set parameter 'model')");
  try {
    cv::dnn::Net net = cv::dnn::readNetFromONNX(file.string());
    if (net.empty()) throw DataError(file, "not a readable ONNX model (cv::dnn returned an empty network)");
    net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    return net;
  } catch (const cv::Exception& e) {
    throw DataError(file, std::string("not a readable ONNX model: ") + e.what());
  }
}

class CnnDescriptor final : public Descriptor {
 public:
  explicit CnnDescriptor(const Json& p)
      : file_(model_path(p["model"].get<std::string>(), p["inputSize"].get<int>(), p["descriptorSize"].get<int>())),
        descriptor_size_(p["descriptorSize"].get<int>()),
        batch_size_(p["batchSize"].get<int>()),
        depth_(p["depth"].get<std::string>() == "16" ? InputDepth::Bits16 : InputDepth::Bits8) {
    geometry_.size = checked_input_size(p["inputSize"].get<int>());
    geometry_.scale = p["patchScale"].get<double>();
    geometry_.max_window = p["maxWindow"].get<int>();
    const int threads = p["threads"].get<int>();
    for (int t = 0; t < threads; ++t) {
      workers_.push_back(std::make_unique<Worker>());
      workers_.back()->net = load_net(file_);
    }
    check_shapes(workers_.front()->net);
  }

  cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept_index,
                   const DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, depth_);
    detection_mask(frame);  // validates the mask; description itself ignores it
    const int side = geometry_.size;
    cv::Mat patches(static_cast<int>(keypoints.size()), side * side, CV_32F);
    std::vector<cv::KeyPoint> kept;
    kept.reserve(keypoints.size());
    cv::Mat patch;
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      const cv::KeyPoint& kp = keypoints[i];
      if (!cnn::extract_patch(image, kp, geometry_, patch)) continue;
      cnn::standardise_patch(patch, patches.ptr<float>(static_cast<int>(kept.size())));
      kept.push_back(kp);
      kept_index.push_back(static_cast<int>(i));
    }
    keypoints = std::move(kept);
    cv::Mat descriptors(static_cast<int>(keypoints.size()), descriptor_size_, CV_32F);
    run_slices(patches.rowRange(0, static_cast<int>(keypoints.size())), descriptors);
    return descriptors;
  }
  DescriptorInfo info() const override { return {descriptor_size_, CV_32F, DescriptorNorm::L2}; }
  InputDepth input_depth() const override { return depth_; }

 private:
  struct Worker {
    std::mutex mutex;  // one forward() at a time per network copy
    cv::dnn::Net net;
  };

  static int checked_input_size(int size) {
    if (size != 32 && size != 64)
      throw ConfigError("descriptor 'cnn': parameter 'inputSize' = " + std::to_string(size) + " is not one of: 32, 64");
    return size;
  }

  // One forward pass of `rows` standardised patches (a row each) into `out`.
  void forward(Worker& worker, const cv::Mat& rows, cv::Mat out) const {
    const int dims[] = {rows.rows, 1, geometry_.size, geometry_.size};
    const cv::Mat blob(4, dims, CV_32F, const_cast<float*>(rows.ptr<float>()));
    cv::Mat result;
    {
      const std::lock_guard<std::mutex> lock(worker.mutex);
      worker.net.setInput(blob);
      result = worker.net.forward();
    }
    result.reshape(1, rows.rows).copyTo(out);
    for (int r = 0; r < out.rows; ++r) cv::normalize(out.row(r), out.row(r));  // unit L2 length
  }

  void run_batches(Worker& worker, const cv::Mat& patches, cv::Mat out) const {
    for (int begin = 0; begin < patches.rows; begin += batch_size_) {
      const int end = std::min(patches.rows, begin + batch_size_);
      forward(worker, patches.rowRange(begin, end), out.rowRange(begin, end));
    }
  }

  void run_slices(const cv::Mat& patches, cv::Mat& out) const {
    const int n = patches.rows;
    const int slices = std::min<int>(static_cast<int>(workers_.size()), std::max(1, n / batch_size_ + 1));
    if (slices <= 1 || n < 2) {
      run_batches(*workers_.front(), patches, out);
      return;
    }
    std::vector<std::thread> threads;
    std::vector<std::exception_ptr> errors(static_cast<std::size_t>(slices));
    for (int s = 0; s < slices; ++s) {
      const int begin = n * s / slices, end = n * (s + 1) / slices;
      threads.emplace_back([&, s, begin, end] {
        try {
          run_batches(*workers_[static_cast<std::size_t>(s)], patches.rowRange(begin, end), out.rowRange(begin, end));
        } catch (...) {
          errors[static_cast<std::size_t>(s)] = std::current_exception();
        }
      });
    }
    for (auto& t : threads) t.join();
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
  }

  // A probe patch through the network: a model trained for another input
  // size fails in cv::dnn (its dense layer expects another length), and the
  // output must be descriptorSize long.
  void check_shapes(cv::dnn::Net& net) const {
    const int dims[] = {1, 1, geometry_.size, geometry_.size};
    const cv::Mat probe(4, dims, CV_32F, cv::Scalar(0));
    cv::Mat result;
    try {
      net.setInput(probe);
      result = net.forward();
    } catch (const cv::Exception& e) {
      throw DataError(file_, "the model does not take " + std::to_string(geometry_.size) + "x" +
                                 std::to_string(geometry_.size) + " patches (parameter 'inputSize'): " + e.what());
    }
    if (static_cast<int>(result.total()) != descriptor_size_)
      throw DataError(file_, "the model gives " + std::to_string(result.total()) +
                                 "-d descriptors, parameter 'descriptorSize' is " + std::to_string(descriptor_size_));
  }

  fs::path file_;
  cnn::PatchGeometry geometry_;
  int descriptor_size_;
  int batch_size_;
  InputDepth depth_;
  std::vector<std::unique_ptr<Worker>> workers_;  // one network copy per thread
};

const Registrar<Descriptor> kRegisterCnn({
    "cnn",
    "CNN descriptor (ONNX, cv::dnn), float, L2; the siamese branch of thesis sec. 4.3",
    {
        {"model", std::string(""), "ONNX file; empty = the shipped cnn/models/cnn<inputSize>_d<descriptorSize>.onnx"},
        {"inputSize", 32, "patch side the model takes [px]: 32 or 64", 32.0, 64.0},
        {"descriptorSize", 128, "descriptor length the model gives", 1.0, 4096.0},
        {"batchSize", 256, "patches per forward pass", 1.0, 65536.0},
        {"patchScale", 1.5, "window side / keypoint size (as in training)", 0.1, 10.0},
        {"maxWindow", 128, "largest window side [px] (as in training)", 8.0, 1024.0},
        {"threads", 1, "inference threads, each with its own copy of the network", 1.0, 64.0},
        {"depth", std::string("8"), "input image: 8-bit view or 16-bit raw counts", {}, {}, {"8", "16"}},
    },
    [](const Json& p) { return std::make_unique<CnnDescriptor>(p); },
});

}  // namespace
}  // namespace firebot

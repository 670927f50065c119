#pragma once
// The files of a SLAM output folder that the operator view may serve
// (`firebot view OUT_DIR`, and `firebot slam --serve` once the run has
// written them), by bare name from a fixed allow-list, plus the ground truth
// mapped into the estimate's world frame so the page draws both as they are.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/params.h"

namespace firebot::view {

class RunFolder {
 public:
  // `groundtruth`: a TUM or ASL trajectory of the left camera; empty: the
  // one eval.json names, else DATASET/groundtruth.tum of slam.json's dataset,
  // else none. With `require_outputs`, DataError naming the folder when it
  // does not exist or holds neither map.ply nor trajectory.tum (a wrong path
  // should say so, not serve an empty page); an unreadable given ground
  // truth is a DataError naming it.
  RunFolder(std::filesystem::path dir, std::filesystem::path groundtruth, bool require_outputs);

  // The servable names present now (plain files, no links, in the allow-list).
  std::vector<std::string> files() const;
  // The bytes of an allowed, present file; nullopt for anything else.
  std::optional<std::string> read(const std::string& name) const;
  // dataset, pipeline, config, completed from slam.json (nulls when absent).
  Json run_info() const;
  const std::filesystem::path& dir() const { return dir_; }
  // Where the ground truth came from (empty: none) and how it was aligned.
  const std::filesystem::path& groundtruth_source() const { return groundtruth_source_; }
  const std::string& groundtruth_alignment() const { return alignment_; }

 private:
  void load_groundtruth(std::filesystem::path given);
  std::optional<Json> read_json(const std::string& name) const;

  std::filesystem::path dir_;
  std::filesystem::path groundtruth_source_;
  std::string alignment_;       // "eval.json", "first pose"
  std::string groundtruth_tum_;  // in the estimate's world frame; empty: none
};

// The names RunFolder may serve from the folder itself.
const std::vector<std::string>& servable_output_names();

}  // namespace firebot::view

#include "slam/map.h"

#include <algorithm>
#include <limits>

namespace firebot::slam {

KeyFrame* Map::keyframe(Id id) {
  const auto it = keyframes_.find(id);
  return it == keyframes_.end() ? nullptr : &it->second;
}

const KeyFrame* Map::keyframe(Id id) const {
  const auto it = keyframes_.find(id);
  return it == keyframes_.end() ? nullptr : &it->second;
}

MapPoint* Map::point(Id id) {
  const auto it = points_.find(id);
  return it == points_.end() ? nullptr : &it->second;
}

const MapPoint* Map::point(Id id) const {
  const auto it = points_.find(id);
  return it == points_.end() ? nullptr : &it->second;
}

void Map::add_observation(Id point_id, Id keyframe_id, int keypoint) {
  MapPoint* p = point(point_id);
  KeyFrame* k = keyframe(keyframe_id);
  if (!p || !k || keypoint < 0 || keypoint >= static_cast<int>(k->points.size())) return;
  if (k->points[static_cast<std::size_t>(keypoint)] != 0) return;
  if (p->observations.count(keyframe_id)) return;
  p->observations[keyframe_id] = keypoint;
  k->points[static_cast<std::size_t>(keypoint)] = point_id;
}

void Map::erase_observation(Id point_id, Id keyframe_id) {
  MapPoint* p = point(point_id);
  KeyFrame* k = keyframe(keyframe_id);
  if (!p) return;
  const auto it = p->observations.find(keyframe_id);
  if (it == p->observations.end()) return;
  if (k && it->second < static_cast<int>(k->points.size())) k->points[static_cast<std::size_t>(it->second)] = 0;
  p->observations.erase(it);
  if (p->observations.empty()) p->bad = true;
  else if (p->reference_keyframe == keyframe_id) p->reference_keyframe = p->observations.begin()->first;
}

void Map::erase_point(Id point_id) {
  MapPoint* p = point(point_id);
  if (!p) return;
  for (const auto& [kf, idx] : p->observations) {
    KeyFrame* k = keyframe(kf);
    if (k && idx < static_cast<int>(k->points.size())) k->points[static_cast<std::size_t>(idx)] = 0;
  }
  p->observations.clear();
  p->bad = true;
  points_.erase(point_id);
}

void Map::erase_keyframe(Id keyframe_id) {
  KeyFrame* k = keyframe(keyframe_id);
  if (!k) return;
  const auto neighbours = covisible(keyframe_id);
  if (!neighbours.empty())
    if (const KeyFrame* parent = keyframe(neighbours.front().first))
      erased_[keyframe_id] = {parent->id, k->T_cw * parent->T_cw.inverse()};
  const std::vector<Id> pts = k->points;
  for (Id p : pts)
    if (p) {
      erase_observation(p, keyframe_id);
      MapPoint* mp = point(p);
      if (mp && mp->observations.empty()) points_.erase(p);
    }
  keyframes_.erase(keyframe_id);
}

std::vector<std::pair<Id, int>> Map::covisible(Id keyframe_id) const {
  const auto it = keyframes_.find(keyframe_id);
  if (it == keyframes_.end()) return {};
  std::map<Id, int> shared;
  for (Id p : it->second.points) {
    if (!p) continue;
    const MapPoint* mp = point(p);
    if (!mp) continue;
    for (const auto& [kf, idx] : mp->observations)
      if (kf != keyframe_id) ++shared[kf];
  }
  std::vector<std::pair<Id, int>> out(shared.begin(), shared.end());
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return out;
}

void Map::update_descriptor(Id point_id) {
  MapPoint* p = point(point_id);
  if (!p || p->observations.size() < 2) return;
  std::vector<cv::Mat> rows;
  DescriptorNorm norm = DescriptorNorm::Hamming;
  for (const auto& [kf, idx] : p->observations) {
    const KeyFrame* k = keyframes_.count(kf) ? &keyframes_.at(kf) : nullptr;
    if (!k) continue;
    rows.push_back(k->features.descriptors.row(idx));
    norm = k->features.norm;
  }
  if (rows.size() < 2) return;
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_i = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    std::vector<double> d;
    for (std::size_t j = 0; j < rows.size(); ++j)
      if (j != i) d.push_back(descriptor_distance(rows[i], rows[j], norm));
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    if (d[d.size() / 2] < best) {
      best = d[d.size() / 2];
      best_i = i;
    }
  }
  p->descriptor = rows[best_i];
}

int Map::live_points() const {
  return static_cast<int>(std::count_if(points_.begin(), points_.end(), [](const auto& e) { return !e.second.bad; }));
}

std::optional<Pose> Map::keyframe_pose(Id id) const {
  Pose relative = Pose::Identity();  // T_cw[id] * T_cw[current]^-1
  // Parents are older or covisible keyframes; a chain longer than the
  // erased set would be a cycle, which erasure cannot create.
  for (std::size_t hops = 0; hops <= erased_.size(); ++hops) {
    if (const auto it = keyframes_.find(id); it != keyframes_.end()) return relative * it->second.T_cw;
    const auto e = erased_.find(id);
    if (e == erased_.end()) return std::nullopt;
    relative = relative * e->second.second;
    id = e->second.first;
  }
  return std::nullopt;
}

Map& Atlas::current() {
  std::lock_guard<std::mutex> lock(list_mutex_);
  return *maps_.back();
}

bool Atlas::empty() const {
  std::lock_guard<std::mutex> lock(list_mutex_);
  return maps_.empty();
}

Map* Atlas::map_of(Id keyframe) {
  std::lock_guard<std::mutex> lock(list_mutex_);
  // Reads only the keyframe table's index: the caller holds the map it
  // works on, and other maps' tables change only in the mapping thread.
  for (auto& m : maps_)
    if (m->keyframes().count(keyframe)) return m.get();
  return nullptr;
}

std::size_t Atlas::map_count() const {
  std::lock_guard<std::mutex> lock(list_mutex_);
  return maps_.size();
}

Map* Atlas::map(int id) {
  std::lock_guard<std::mutex> lock(list_mutex_);
  for (auto& m : maps_)
    if (m->id() == id) return m.get();
  return nullptr;
}

void Atlas::absorb(Map& into, int from_id) {
  Map* from = map(from_id);
  if (!from || from == &into) return;
  std::lock_guard<std::mutex> lock(list_mutex_);
  for (auto& [id, kf] : from->keyframes()) into.keyframes().emplace(id, std::move(kf));
  for (auto& [id, p] : from->points()) into.points().emplace(id, std::move(p));
  for (auto& [id, e] : from->erased_keyframes()) into.erased_keyframes().emplace(id, e);
  // The emptied map is destroyed after the caller releases its mutex.
  for (auto it = maps_.begin(); it != maps_.end(); ++it)
    if (it->get() == from) {
      retired_.push_back(std::move(*it));
      maps_.erase(it);
      break;
    }
}

Map& Atlas::start_map() {
  std::lock_guard<std::mutex> lock(list_mutex_);
  // Ids stay unique when maps were absorbed (merged) or loaded.
  int id = 0;
  for (const auto* list : {&maps_, &retired_})
    for (const auto& m : *list) id = std::max(id, m->id() + 1);
  maps_.push_back(std::make_unique<Map>(id));
  return *maps_.back();
}

Map& Atlas::add_map(std::unique_ptr<Map> map) {
  std::lock_guard<std::mutex> lock(list_mutex_);
  maps_.push_back(std::move(map));
  return *maps_.back();
}

}  // namespace firebot::slam

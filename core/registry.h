#pragma once
// Registry<T>: plugin name -> factory taking validated JSON parameters.
//
// A plugin registers itself from its own .cpp file with a static Registrar:
//
//   const Registrar<Extractor> kRegisterOrb({"orb", "ORB (OpenCV)", kOrbSchema,
//       [](const Json& p) { return std::make_unique<OrbExtractor>(p); }});
//
// Registration survives static linking because the plugins are built as a
// CMake OBJECT library (firebot_plugins): every object file is linked into the
// executable, so every registrar runs. T must define
// `static constexpr const char* kind` ("extractor", "descriptor", "matcher").

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/params.h"
#include "core/suggest.h"

namespace firebot {

template <class T>
class Registry {
 public:
  using Factory = std::function<std::unique_ptr<T>(const Json& resolved_params)>;
  struct Entry {
    std::string name;     // lower-case type name used in configs
    std::string summary;  // one line for `firebot plugins`
    ParamSchema params;
    Factory factory;
  };

  // A function-local static: constructed on first use, so registrars in other
  // translation units can run in any static-initialisation order.
  static Registry& instance() {
    static Registry registry;
    return registry;
  }

  void add(Entry entry) {
    const std::string name = entry.name;
    if (!entries_.emplace(name, std::move(entry)).second)
      throw Error(std::string("duplicate ") + T::kind + " plugin '" + name + "'");
  }

  bool contains(const std::string& name) const { return entries_.count(name) > 0; }

  const Entry& entry(const std::string& name) const {
    const auto found = entries_.find(name);
    if (found == entries_.end())
      throw ConfigError(std::string("unknown ") + T::kind + " '" + name + "'" + did_you_mean(name, names()) +
                        "; valid " + T::kind + "s: " + joined_names());
    return found->second;
  }

  // Parameters with defaults filled in, validated against the schema.
  Json resolve(const std::string& name, const Json& params) const {
    return resolve_params(entry(name).params, params, std::string(T::kind) + " '" + name + "'");
  }

  std::unique_ptr<T> create(const std::string& name, const Json& params = Json::object()) const {
    return entry(name).factory(resolve(name, params));
  }

  // Sorted by name (std::map), so listings are deterministic.
  const std::map<std::string, Entry>& entries() const { return entries_; }

  std::vector<std::string> names() const {
    std::vector<std::string> list;
    for (const auto& [name, unused] : entries_) list.push_back(name);
    return list;
  }

  std::string joined_names() const {
    std::string names;
    for (const auto& [name, unused] : entries_) names += (names.empty() ? "" : ", ") + name;
    return names.empty() ? "(none registered)" : names;
  }

 private:
  Registry() = default;
  std::map<std::string, Entry> entries_;
};

template <class T>
struct Registrar {
  explicit Registrar(typename Registry<T>::Entry entry) { Registry<T>::instance().add(std::move(entry)); }
};

}  // namespace firebot

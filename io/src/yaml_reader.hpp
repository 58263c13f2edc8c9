#pragma once
// Checked access to yaml-cpp nodes for the YAML loaders (internal to vgrasp::io):
// every error is a std::runtime_error "SOURCE: KEY.PATH: what was expected, got what".
#include <cmath>
#include <initializer_list>
#include <set>
#include <stdexcept>
#include <string>

#include <yaml-cpp/yaml.h>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::io::detail {

struct YamlReader {
  std::string source;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw std::runtime_error(source + ": " + key + ": " + what);
  }

  static std::string describe(const YAML::Node& n) {
    if (!n.IsDefined() || n.IsNull()) return "nothing";
    if (n.IsScalar()) return "'" + n.Scalar() + "'";
    if (n.IsSequence()) return "a list of " + std::to_string(n.size());
    return "a map";
  }

  YAML::Node child(const YAML::Node& map, const std::string& key, const std::string& name) const {
    if (!map.IsMap()) fail(key, "expected a map, got " + describe(map));
    const YAML::Node n = map[name];
    if (!n.IsDefined() || n.IsNull()) fail(key + (key.empty() ? "" : ".") + name, "missing");
    return n;
  }

  void only_keys(const YAML::Node& map, const std::string& key, std::initializer_list<const char*> allowed) const {
    const std::set<std::string> ok(allowed.begin(), allowed.end());
    for (const auto& kv : map) {
      const std::string k = kv.first.as<std::string>();
      if (!ok.count(k)) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        fail(key.empty() ? k : key + "." + k, "unknown key (expected one of: " + list + ")");
      }
    }
  }

  double number(const YAML::Node& map, const std::string& key, const std::string& name) const {
    const std::string full = key.empty() ? name : key + "." + name;
    const YAML::Node n = child(map, key, name);
    if (!n.IsScalar()) fail(full, "expected a number, got " + describe(n));
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(full, "expected a number, got " + describe(n));
    }
    if (!std::isfinite(v)) fail(full, "expected a finite number, got " + describe(n));
    return v;
  }

  std::string text(const YAML::Node& map, const std::string& key, const std::string& name) const {
    const YAML::Node n = child(map, key, name);
    if (!n.IsScalar()) fail(key + "." + name, "expected a string, got " + describe(n));
    return n.Scalar();
  }

  Vec3 vec3(const YAML::Node& map, const std::string& key, const std::string& name) const {
    const std::string full = key.empty() ? name : key + "." + name;
    const YAML::Node n = child(map, key, name);
    if (!n.IsSequence() || n.size() != 3) fail(full, "expected a list of 3 numbers, got " + describe(n));
    Vec3 v;
    for (std::size_t i = 0; i < 3; ++i) {
      try {
        v[static_cast<int>(i)] = n[i].as<double>();
      } catch (const YAML::Exception&) {
        fail(full + "[" + std::to_string(i) + "]", "expected a number, got " + describe(n[i]));
      }
    }
    return v;
  }

};

}  // namespace vgrasp::io::detail

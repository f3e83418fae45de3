#pragma once
// The reader behind the YAML config files of the C++ programs (config/controller.yaml,
// config/dds_bridge.yaml): a schema of sections and keys, each key a setter into the config struct.
// Every section and key is optional; an empty section keeps its defaults. Unknown sections and keys
// are refused with the closest known name, values that do not convert with the key and the reason.
// Value ranges are each loader's own validate().

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstddef>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace egohumanoid::yaml_schema {

template <class Config>
using Setter = std::function<void(Config&, const YAML::Node&)>;
template <class Config>
using Section = std::map<std::string, Setter<Config>>;
template <class Config>
using Schema = std::map<std::string, Section<Config>>;

// `config.*field = node.as<T>()`.
template <class Config, class T>
Setter<Config> scalar(T Config::*field) {
  return [field](Config& c, const YAML::Node& n) { c.*field = n.as<T>(); };
}

// A list of exactly N values; `what` says what is expected ("a list of 3 numbers").
template <class Config, class T, std::size_t N>
Setter<Config> list(std::array<T, N> Config::*field, std::string what) {
  return [field, what](Config& c, const YAML::Node& n) {
    if (!n.IsSequence() || n.size() != N) throw std::runtime_error("expected " + what);
    for (std::size_t i = 0; i < N; ++i) (c.*field)[i] = n[i].as<T>();
  };
}

// Levenshtein distance.
std::size_t edit_distance(const std::string& a, const std::string& b);

// " (did you mean '<prefix><closest>'?)" when one of `known` is close to `name` (a name missing its
// unit suffix, "max_tilt" for "max_tilt_rad", is closest), else " (known: a, b, ...)".
std::string suggestion(const std::string& name, const std::vector<std::string>& known, const std::string& prefix = "");

// A YAML file's root; std::runtime_error "cannot read <what> '<path>'" or "<path>: YAML syntax error: ...".
YAML::Node load_file(const std::string& path, const std::string& what);
// YAML text's root; std::runtime_error "<where>: YAML syntax error: ...".
YAML::Node load_text(const std::string& text, const std::string& where);

// Sets `c` from `root` by `schema`. `retired`: "section.key" -> why it is no longer read (the error
// says so instead of "unknown key"). Throws std::runtime_error starting with "<where>: ".
template <class Config>
void apply(const YAML::Node& root, const Schema<Config>& schema, Config& c, const std::string& where,
           const std::map<std::string, std::string>& retired = {});

// ---- implementation -------------------------------------------------------------------------------
namespace detail {
template <class M>
std::vector<std::string> names(const M& m) {
  std::vector<std::string> out;
  for (const auto& [name, _] : m) out.push_back(name);
  return out;
}
// "<where>: bad value for '<key>': <reason>", from the exception of a setter.
[[noreturn]] void bad_value(const std::string& where, const std::string& key);
}  // namespace detail

template <class Config>
void apply(const YAML::Node& root, const Schema<Config>& schema, Config& c, const std::string& where,
           const std::map<std::string, std::string>& retired) {
  if (!root || root.IsNull()) return;
  if (!root.IsMap()) throw std::runtime_error(where + ": the top level must be a mapping of sections");
  for (const auto& sec : root) {
    const auto name = sec.first.as<std::string>();
    const auto it = schema.find(name);
    if (it == schema.end())
      throw std::runtime_error(where + ": unknown section '" + name + "'" + suggestion(name, detail::names(schema)));
    if (sec.second.IsNull()) continue;
    if (!sec.second.IsMap()) throw std::runtime_error(where + ": section '" + name + "' must be a mapping");
    for (const auto& kv : sec.second) {
      const auto key = name + "." + kv.first.as<std::string>();
      const auto f = it->second.find(kv.first.as<std::string>());
      if (f == it->second.end()) {
        const auto r = retired.find(key);
        if (r != retired.end()) throw std::runtime_error(where + ": " + key + " " + r->second);
        throw std::runtime_error(where + ": unknown key '" + key + "'" +
                                 suggestion(kv.first.as<std::string>(), detail::names(it->second), name + "."));
      }
      try {
        f->second(c, kv.second);
      } catch (...) {
        detail::bad_value(where, key);
      }
    }
  }
}

}  // namespace egohumanoid::yaml_schema

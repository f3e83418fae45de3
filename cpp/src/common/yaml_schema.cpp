#include "common/yaml_schema.hpp"

#include <algorithm>
#include <exception>

namespace egohumanoid::yaml_schema {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string suggestion(const std::string& name, const std::vector<std::string>& known, const std::string& prefix) {
  std::string best;
  std::size_t best_d = static_cast<std::size_t>(-1);
  for (const auto& k : known) {
    const std::size_t d = !name.empty() && k.rfind(name, 0) == 0 ? 0 : edit_distance(name, k);
    if (d < best_d) best_d = d, best = k;
  }
  if (!best.empty() && best_d <= std::max<std::size_t>(3, name.size() / 3))
    return " (did you mean '" + prefix + best + "'?)";
  std::string all;
  for (const auto& k : known) all += (all.empty() ? "" : ", ") + prefix + k;
  return " (known: " + all + ")";
}

YAML::Node load_file(const std::string& path, const std::string& what) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error("cannot read " + what + " '" + path + "'");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": YAML syntax error: " + e.what());
  }
}

YAML::Node load_text(const std::string& text, const std::string& where) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(where + ": YAML syntax error: " + e.what());
  }
}

namespace detail {
void bad_value(const std::string& where, const std::string& key) {
  std::string why = "unknown error";
  try {
    throw;
  } catch (const YAML::Exception& e) {
    why = e.msg;
  } catch (const std::exception& e) {
    why = e.what();
  } catch (...) {
  }
  throw std::runtime_error(where + ": bad value for '" + key + "': " + why);
}
}  // namespace detail

}  // namespace egohumanoid::yaml_schema

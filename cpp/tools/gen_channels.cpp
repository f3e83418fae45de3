// Build-time generator: config/channels.yaml -> a C++ header of the default LCM URL and channel
// names (egohumanoid/channels_generated.hpp in the build tree, never committed), so the C++ and
// the Python stack take their defaults from the same file.
//
//   ego_gen_channels CHANNELS_YAML OUT_HEADER
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace {

std::string camel(const std::string& key) {  // action_chunk -> kActionChunk
  std::string out = "k";
  bool up = true;
  for (char c : key) {
    if (c == '_') {
      up = true;
      continue;
    }
    out += up ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
    up = false;
  }
  return out;
}

bool plain(const std::string& s) {  // safe inside a C++ string literal as is
  for (char c : s)
    if (c == '"' || c == '\\' || !std::isprint(static_cast<unsigned char>(c))) return false;
  return !s.empty();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: ego_gen_channels CHANNELS_YAML OUT_HEADER\n");
    return 2;
  }
  const std::string in = argv[1];
  std::ostringstream h;
  try {
    const YAML::Node root = YAML::LoadFile(in);
    const std::string url = root["lcm_url"].as<std::string>();
    const YAML::Node ch = root["channels"];
    if (!ch || !ch.IsMap() || ch.size() == 0) throw std::runtime_error("'channels' must be a non-empty map");
    if (!plain(url)) throw std::runtime_error("lcm_url must be printable, without quotes or backslashes");
    h << "#pragma once\n// Generated from config/channels.yaml by cpp/tools/gen_channels.cpp at build time. Do not "
         "edit.\n\n"
      << "#include <string_view>\n\nnamespace egohumanoid::channels {\n\n"
      << "inline constexpr std::string_view kLcmUrl = \"" << url << "\";\n\n";
    std::ostringstream all;
    for (const auto& kv : ch) {
      const std::string key = kv.first.as<std::string>();
      const std::string name = kv.second["name"].as<std::string>();
      const std::string type = kv.second["type"].as<std::string>();
      if (!plain(key) || !plain(name) || !plain(type))
        throw std::runtime_error("channel '" + key + "': key, name and type must be printable, without quotes");
      h << "inline constexpr std::string_view " << camel(key) << " = \"" << name << "\";  // " << type << "\n";
      all << "    {\"" << key << "\", \"" << name << "\", \"" << type << "\"},\n";
    }
    h << "\nstruct Channel {\n  std::string_view key, name, type;\n};\n"
      << "inline constexpr Channel kAll[] = {\n"
      << all.str() << "};\n\n}  // namespace egohumanoid::channels\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_gen_channels: %s: %s\n", in.c_str(), e.what());
    return 1;
  }
  std::ofstream out(argv[2]);
  out << h.str();
  if (!out) {
    std::fprintf(stderr, "ego_gen_channels: cannot write %s\n", argv[2]);
    return 1;
  }
  return 0;
}

// The C++ defaults of the LCM URL and channel names are generated from config/channels.yaml at
// build time (channels_generated.hpp): equal to the file, every channel of it, and used by the
// bridge's defaults.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <set>
#include <string>

#include "egohumanoid/channels_generated.hpp"
#include "lcm_bridge/lcm_bridge.hpp"
#include "loop/controller_config.hpp"

using namespace egohumanoid;

TEST(Channels, GeneratedHeaderEqualsChannelsYaml) {
  const YAML::Node root = YAML::LoadFile(resolve_repo_path("config/channels.yaml"));
  EXPECT_EQ(std::string(channels::kLcmUrl), root["lcm_url"].as<std::string>());
  const YAML::Node ch = root["channels"];
  ASSERT_EQ(std::size(channels::kAll), ch.size()) << "a channel of the YAML is missing (or extra) in the header";
  std::set<std::string> keys;
  for (const channels::Channel& c : channels::kAll) {
    const YAML::Node n = ch[std::string(c.key)];
    ASSERT_TRUE(n) << c.key << " is not in config/channels.yaml";
    EXPECT_EQ(std::string(c.name), n["name"].as<std::string>()) << c.key;
    EXPECT_EQ(std::string(c.type), n["type"].as<std::string>()) << c.key;
    keys.insert(std::string(c.key));
  }
  EXPECT_EQ(keys.size(), ch.size());
}

TEST(Channels, BridgeDefaultsAreTheGeneratedNamesWithTheSuffix) {
  const YAML::Node ch = YAML::LoadFile(resolve_repo_path("config/channels.yaml"))["channels"];
  auto yaml = [&](const char* key) { return ch[key]["name"].as<std::string>(); };
  const BridgeChannels d;
  EXPECT_EQ(d.action_chunk, yaml("action_chunk"));
  EXPECT_EQ(d.robot_state, yaml("robot_state"));
  EXPECT_EQ(d.joint_command, yaml("joint_command"));
  EXPECT_EQ(d.locomotion_command, yaml("locomotion_command"));
  EXPECT_EQ(d.controller_status, yaml("controller_status"));
  EXPECT_EQ(d.operator_command, yaml("operator_command"));
  EXPECT_EQ(d.sim_clock, yaml("sim_clock"));
  const BridgeChannels s = BridgeChannels::with_suffix("_T1");
  EXPECT_EQ(s.action_chunk, yaml("action_chunk") + "_T1");
  EXPECT_EQ(s.sim_clock, yaml("sim_clock") + "_T1");
}

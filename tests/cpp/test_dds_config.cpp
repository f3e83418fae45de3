// config/dds_bridge.yaml: the committed file loads; bad keys and values get errors that say what to fix.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "dds_bridge/bridge_config.hpp"
#include "dds_bridge/loco_rpc.hpp"

using namespace egohumanoid::dds;

namespace {
std::string load_error(const std::string& yaml) {
  const std::string path = testing::TempDir() + "dds_bridge_test.yaml";
  std::ofstream(path) << yaml;
  try {
    load_bridge_config(path);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(DdsConfig, CommittedFileLoadsWithTheFakesDefaults) {
  const BridgeConfig c = load_bridge_config(EGO_SOURCE_DIR "/config/dds_bridge.yaml");
  EXPECT_EQ(c.domain_id, 1);
  EXPECT_EQ(c.network_interface, "lo");
  EXPECT_EQ(c.mode, "arm_sdk");
  EXPECT_GE(c.ramp_out_s, 2.0);
  EXPECT_DOUBLE_EQ(c.max_tilt_rad, 1.0);
  EXPECT_DOUBLE_EQ(c.state_timeout_ms, 1000.0);
}

TEST(DdsConfig, UnknownKeysAndBadValuesAreRejectedWithWhatToFix) {
  EXPECT_NE(load_error("guards: {max_tilt: 1.0}\n").find("did you mean 'guards.max_tilt_rad'"), std::string::npos);
  EXPECT_NE(load_error("gaurds: {}\n").find("did you mean 'guards'"), std::string::npos);
  EXPECT_NE(load_error("ramp: {ramp_out_s: 1.0}\n").find(">= 2 s"), std::string::npos);
  EXPECT_NE(load_error("dds: {mode: wholebody}\n").find("'arm_sdk' or 'lowcmd'"), std::string::npos);
  EXPECT_NE(load_error("hands: {left_motor_order: [0, 1, 2, 3, 4, 5, 5]}\n").find("permutation"), std::string::npos);
  EXPECT_NE(load_error("guards: {max_step_rad: -1}\n").find("positive"), std::string::npos);
  EXPECT_NE(load_error("locomotion: {resend_period_ms: 800}\n").find("half the request duration"), std::string::npos);
  EXPECT_NE(load_error("dds: {domain_id: abc}\n").find("dds.domain_id"), std::string::npos);
  EXPECT_EQ(load_error("ramp: {soft_start_s: 3.0}\n"), "");
}

TEST(DdsConfig, RpcJson) {
  EXPECT_EQ(velocity_json(0.2, -0.1, 0.3, 1.0), "{\"velocity\": [0.2000, -0.1000, 0.3000], \"duration\": 1.000}");
  EXPECT_EQ(data_json(500), "{\"data\": 500}");
  EXPECT_EQ(data_json(0.75), "{\"data\": 0.7500}");
  double h = 0;
  EXPECT_TRUE(json_number("{\"data\": 0.74}", "data", h));
  EXPECT_DOUBLE_EQ(h, 0.74);
  EXPECT_FALSE(json_number("{\"name\": \"ai\"}", "data", h));
  EXPECT_FALSE(json_number("{\"data\": \"x\"}", "data", h));
}

#pragma once
// The bridge's DDS entities (Cyclone DDS C API): one participant on the configured domain, bound to
// the configured network interface only; readers for rt/lowstate, rt/dex3/*/state and the sport
// RPC response; writers for rt/arm_sdk or rt/lowcmd, rt/dex3/*/cmd and the sport RPC request.
// Dry run creates no writer at all, so nothing can be published. Readers are best-effort (they
// match the robot's writers whatever their reliability); writers are reliable.

#include <dds/dds.h>

#include <string>

#include "dds_bridge/bridge_config.hpp"

extern "C" {
#include "unitree_api.h"
#include "unitree_hg.h"
}

namespace egohumanoid::dds {

// The Cyclone configuration for one interface (no other interface is ever used).
std::string cyclone_config_xml(const std::string& network_interface);

class DdsLink {
 public:
  // Throws std::runtime_error (with Cyclone's message) when an entity cannot be created.
  DdsLink(const BridgeConfig& cfg, bool dry_run);
  ~DdsLink();
  DdsLink(const DdsLink&) = delete;
  DdsLink& operator=(const DdsLink&) = delete;

  dds_entity_t lowstate_reader() const { return rd_lowstate_; }
  dds_entity_t hand_state_reader(int side) const { return rd_hand_[side]; }
  enum Service { kSport = 0, kMotionSwitcher = 1 };  // rt/api/<sport|motion_switcher>/{request,response}
  dds_entity_t rpc_response_reader(int service) const { return rd_resp_[service]; }

  bool can_publish() const { return wr_body_ > 0; }
  // The robot's RPC server has been discovered (a request written before would be lost).
  bool request_matched(int service = kSport) const;
  bool write_body(const unitree_hg_msg_dds__LowCmd_& m);
  bool write_hand(int side, const unitree_hg_msg_dds__HandCmd_& m);
  bool write_request(int service, const unitree_api_msg_dds__Request_& m);
  const std::string& body_topic() const { return body_topic_; }

 private:
  dds_entity_t domain_ = 0, participant_ = 0;
  dds_entity_t rd_lowstate_ = 0, rd_hand_[2] = {0, 0}, rd_resp_[2] = {0, 0};
  dds_entity_t wr_body_ = 0, wr_hand_[2] = {0, 0}, wr_req_[2] = {0, 0};
  std::string body_topic_;
};

}  // namespace egohumanoid::dds

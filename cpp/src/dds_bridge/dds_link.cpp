#include "dds_bridge/dds_link.hpp"

#include <stdexcept>

namespace egohumanoid::dds {
namespace {
dds_entity_t check(dds_entity_t e, const std::string& what) {
  if (e < 0) throw std::runtime_error("DDS: cannot create " + what + ": " + dds_strretcode(e));
  return e;
}
}  // namespace

std::string cyclone_config_xml(const std::string& network_interface) {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"" + network_interface +
         "\"/></Interfaces></General></Domain></CycloneDDS>";
}

DdsLink::DdsLink(const BridgeConfig& cfg, bool dry_run) {
  const auto dom = static_cast<dds_domainid_t>(cfg.domain_id);
  domain_ = check(dds_create_domain(dom, cyclone_config_xml(cfg.network_interface).c_str()),
                  "domain " + std::to_string(cfg.domain_id) + " on interface '" + cfg.network_interface + "'");
  participant_ = check(dds_create_participant(dom, nullptr, nullptr), "participant");
  dds_qos_t* rq = dds_create_qos();
  dds_qset_reliability(rq, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(rq, DDS_HISTORY_KEEP_LAST, 32);
  dds_qos_t* wq = dds_create_qos();
  dds_qset_reliability(wq, DDS_RELIABILITY_RELIABLE, DDS_MSECS(10));
  dds_qset_history(wq, DDS_HISTORY_KEEP_LAST, 8);
  auto topic = [&](const dds_topic_descriptor_t* d, const char* name) {
    return check(dds_create_topic(participant_, d, name, nullptr, nullptr), std::string("topic ") + name);
  };
  const auto t_state = topic(&unitree_hg_msg_dds__LowState__desc, "rt/lowstate");
  const char* state_names[2] = {"rt/dex3/left/state", "rt/dex3/right/state"};
  const char* cmd_names[2] = {"rt/dex3/left/cmd", "rt/dex3/right/cmd"};
  rd_lowstate_ = check(dds_create_reader(participant_, t_state, rq, nullptr), "reader rt/lowstate");
  for (int s = 0; s < 2; ++s)
    rd_hand_[s] =
        check(dds_create_reader(participant_, topic(&unitree_hg_msg_dds__HandState__desc, state_names[s]), rq, nullptr),
              state_names[s]);
  const char* services[2] = {"sport", "motion_switcher"};
  for (int s = 0; s < 2; ++s) {
    const std::string name = std::string("rt/api/") + services[s] + "/response";
    rd_resp_[s] =
        check(dds_create_reader(participant_, topic(&unitree_api_msg_dds__Response__desc, name.c_str()), rq, nullptr),
              "reader " + name);
  }
  body_topic_ = cfg.mode == "arm_sdk" ? "rt/arm_sdk" : "rt/lowcmd";
  if (!dry_run) {
    wr_body_ = check(
        dds_create_writer(participant_, topic(&unitree_hg_msg_dds__LowCmd__desc, body_topic_.c_str()), wq, nullptr),
        "writer " + body_topic_);
    for (int s = 0; s < 2; ++s)
      wr_hand_[s] =
          check(dds_create_writer(participant_, topic(&unitree_hg_msg_dds__HandCmd__desc, cmd_names[s]), wq, nullptr),
                cmd_names[s]);
    for (int s = 0; s < 2; ++s) {
      const std::string name = std::string("rt/api/") + services[s] + "/request";
      wr_req_[s] =
          check(dds_create_writer(participant_, topic(&unitree_api_msg_dds__Request__desc, name.c_str()), wq, nullptr),
                "writer " + name);
    }
  }
  dds_delete_qos(rq);
  dds_delete_qos(wq);
}

DdsLink::~DdsLink() {
  if (participant_ > 0) dds_delete(participant_);
  if (domain_ > 0) dds_delete(domain_);
}

bool DdsLink::request_matched(int service) const {
  dds_publication_matched_status_t st{};
  return wr_req_[service] > 0 && dds_get_publication_matched_status(wr_req_[service], &st) == DDS_RETCODE_OK &&
         st.current_count > 0;
}

bool DdsLink::write_body(const unitree_hg_msg_dds__LowCmd_& m) { return wr_body_ > 0 && dds_write(wr_body_, &m) >= 0; }
bool DdsLink::write_hand(int side, const unitree_hg_msg_dds__HandCmd_& m) {
  return wr_hand_[side] > 0 && dds_write(wr_hand_[side], &m) >= 0;
}
bool DdsLink::write_request(int service, const unitree_api_msg_dds__Request_& m) {
  return wr_req_[service] > 0 && dds_write(wr_req_[service], &m) >= 0;
}

}  // namespace egohumanoid::dds

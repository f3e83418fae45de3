#include "dds_bridge/loco_rpc.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace egohumanoid::dds {

const char* loco_error_name(int32_t code) {
  switch (code) {
    case 7301: return "loco state unavailable";
    case 7302: return "bad fsm";
    case 3104: return "client timeout";
    default: return "unknown";
  }
}

std::string velocity_json(double vx, double vy, double wz, double duration_s) {
  char b[160];
  std::snprintf(b, sizeof b, "{\"velocity\": [%.4f, %.4f, %.4f], \"duration\": %.3f}", vx, vy, wz, duration_s);
  return b;
}

std::string data_json(double v) {
  char b[64];
  if (v == static_cast<double>(static_cast<int64_t>(v)))
    std::snprintf(b, sizeof b, "{\"data\": %lld}", static_cast<long long>(v));
  else std::snprintf(b, sizeof b, "{\"data\": %.4f}", v);
  return b;
}

bool json_number(const std::string& json, const char* key, double& out) {
  const std::string k = std::string("\"") + key + "\"";
  const auto p = json.find(k);
  if (p == std::string::npos) return false;
  const auto colon = json.find(':', p + k.size());
  if (colon == std::string::npos) return false;
  const char* start = json.c_str() + colon + 1;
  char* end = nullptr;
  out = std::strtod(start, &end);
  return end != start && std::isfinite(out);
}

int64_t LocoRpc::send(int64_t api_id, const std::string& json, int64_t now_us) {
  if (!link_.can_publish()) return -1;
  unitree_api_msg_dds__Request_ req;
  std::memset(&req, 0, sizeof req);
  req.header.identity.id = next_id_++;
  req.header.identity.api_id = api_id;
  req.header.policy.priority = 0;
  req.header.policy.noreply = false;
  std::string p = json;
  req.parameter = p.data();
  req.binary._length = req.binary._maximum = 0;
  req.binary._buffer = nullptr;
  if (!link_.write_request(service_, req)) {
    ++errors_;
    last_error_ = "sport api " + std::to_string(api_id) + ": DDS write failed";
    return -1;
  }
  ++sent_;
  auto& slot = pending_[static_cast<std::size_t>(req.header.identity.id) % pending_.size()];
  if (slot.id >= 0) {  // overwritten before a response: count as unanswered
    ++errors_;
    last_error_ = "sport api " + std::to_string(slot.api) + ": no response (request " + std::to_string(slot.id) + ")";
  }
  slot = {req.header.identity.id, api_id, now_us};
  return req.header.identity.id;
}

void LocoRpc::poll(int64_t now_us) {
  void* samples[16] = {nullptr};
  dds_sample_info_t infos[16];
  const dds_return_t n = dds_take(link_.rpc_response_reader(service_), samples, infos, 16, 16);
  for (int i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto* r = static_cast<const unitree_api_msg_dds__Response_*>(samples[i]);
    auto& slot = pending_[static_cast<std::size_t>(r->header.identity.id) % pending_.size()];
    if (slot.id != r->header.identity.id) continue;  // not ours (another client of the service)
    slot.id = -1;
    const int32_t code = r->header.status.code;
    if (code == 0) {
      answered_id_ = r->header.identity.id;
      answered_data_ = r->data ? r->data : "";
    } else {
      ++errors_;
      last_error_ = "sport api " + std::to_string(r->header.identity.api_id) + ": code " + std::to_string(code) + " (" +
                    loco_error_name(code) + ")";
    }
  }
  if (n > 0) dds_return_loan(link_.rpc_response_reader(service_), samples, n);
  for (auto& p : pending_) {
    if (p.id >= 0 && now_us - p.t_us > timeout_us_) {
      ++errors_;
      last_error_ =
          "sport api " + std::to_string(p.api) + ": no response within " + std::to_string(timeout_us_ / 1000) + " ms";
      p.id = -1;
    }
  }
}

}  // namespace egohumanoid::dds

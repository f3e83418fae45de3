#pragma once
// Unitree's LocoClient RPC over DDS (service "sport"): requests with a JSON parameter on
// rt/api/sport/request, responses matched by request id on rt/api/sport/response. Errors (a
// non-zero status code, or no response within the timeout) are counted and described.

#include <array>
#include <cstdint>
#include <string>

#include "dds_bridge/dds_link.hpp"

namespace egohumanoid::dds {

inline constexpr int64_t kApiCheckMode = 1001, kApiGetStandHeight = 7005, kApiSetFsmId = 7101,
                         kApiSetStandHeight = 7104, kApiSetVelocity = 7105;

const char* loco_error_name(int32_t code);  // 7301, 7302, 3104, or "unknown"

class LocoRpc {
 public:
  // service: DdsLink::kSport or DdsLink::kMotionSwitcher.
  LocoRpc(DdsLink& link, int service, double timeout_ms)
      : link_(link), service_(service), timeout_us_(static_cast<int64_t>(timeout_ms * 1e3)) {}
  // Sends one request (nothing in dry run); returns its id, or -1 when not sent.
  int64_t send(int64_t api_id, const std::string& json, int64_t now_us);
  // Takes responses and expires requests older than the timeout.
  void poll(int64_t now_us);

  // The data of the newest successful response to request `id` (true once it arrived).
  bool response_data(int64_t id, std::string& data) const {
    if (id < 0 || id != answered_id_) return false;
    data = answered_data_;
    return true;
  }
  int64_t sent() const { return sent_; }
  int64_t errors() const { return errors_; }
  const std::string& last_error() const { return last_error_; }

 private:
  struct Pending {
    int64_t id = -1, api = 0, t_us = 0;
  };
  DdsLink& link_;
  int service_;
  int64_t timeout_us_;
  int64_t next_id_ = 1, sent_ = 0, errors_ = 0;
  std::array<Pending, 64> pending_{};
  std::string last_error_, answered_data_;
  int64_t answered_id_ = -1;
};

// The number after "data" in a response's JSON ({"data": 0.75}); false when there is none.
bool json_number(const std::string& json, const char* key, double& out);

std::string velocity_json(double vx, double vy, double wz, double duration_s);
std::string data_json(double v);

}  // namespace egohumanoid::dds

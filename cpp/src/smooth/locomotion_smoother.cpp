#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <ruckig/ruckig.hpp>

#include "smooth/smoother.hpp"

namespace egohumanoid {

struct LocomotionSmoother::Impl {
  ruckig::Ruckig<3> vel;
  ruckig::InputParameter<3> vin;
  ruckig::OutputParameter<3> vout;
  ruckig::Ruckig<1> height;
  ruckig::InputParameter<1> hin;
  ruckig::OutputParameter<1> hout;
  explicit Impl(double dt) : vel(dt), height(dt) {}
};

void validate_config(const LocomotionSmootherConfig& c) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("LocomotionSmootherConfig." + what); };
  auto pos = [](double x) { return std::isfinite(x) && x > 0; };
  if (!pos(c.control_period_s)) bad("control_period_s: must be finite and > 0");
  for (int i = 0; i < 3; ++i) {
    std::string k = "[";  // (built stepwise: GCC 12 warns falsely on "literal" + std::string)
    k += std::to_string(i);
    k += ']';
    if (!(std::isfinite(c.max_speed[i]) && c.max_speed[i] >= 0)) bad("max_speed" + k + ": must be finite and >= 0");
    if (!pos(c.max_acceleration[i])) bad("max_acceleration" + k + ": must be finite and > 0");
    if (!pos(c.max_jerk[i])) bad("max_jerk" + k + ": must be finite and > 0");
  }
  if (!(std::isfinite(c.height_min_m) && std::isfinite(c.height_max_m) && c.height_min_m <= c.height_max_m)) {
    bad("height_min_m/height_max_m: need finite min <= max");
  }
  if (!pos(c.height_max_velocity_m_s)) bad("height_max_velocity_m_s: must be finite and > 0");
  if (!pos(c.height_max_acceleration_m_s2)) bad("height_max_acceleration_m_s2: must be finite and > 0");
  if (!pos(c.height_max_jerk_m_s3)) bad("height_max_jerk_m_s3: must be finite and > 0");
}

LocomotionSmoother::LocomotionSmoother(const LocomotionSmootherConfig& config) : config_(config) {
  validate_config(config_);
  impl_ = std::make_unique<Impl>(config_.control_period_s);
  auto& v = impl_->vin;
  v.control_interface = ruckig::ControlInterface::Velocity;
  v.synchronization = ruckig::Synchronization::None;
  for (int i = 0; i < 3; ++i) {
    v.max_velocity[i] = config_.max_speed[i];  // unused by the velocity interface; kept consistent
    v.max_acceleration[i] = config_.max_acceleration[i];
    v.max_jerk[i] = config_.max_jerk[i];
  }
  auto& h = impl_->hin;
  h.max_velocity[0] = config_.height_max_velocity_m_s;
  h.max_acceleration[0] = config_.height_max_acceleration_m_s2;
  h.max_jerk[0] = config_.height_max_jerk_m_s3;
  reset(0.5 * (config_.height_min_m + config_.height_max_m));
}

LocomotionSmoother::~LocomotionSmoother() = default;

void LocomotionSmoother::reset(double height_m) noexcept {
  const double mid = 0.5 * (config_.height_min_m + config_.height_max_m);
  const double h0 = std::isfinite(height_m) ? std::clamp(height_m, config_.height_min_m, config_.height_max_m) : mid;
  auto& v = impl_->vin;
  for (int i = 0; i < 3; ++i) {
    // ruckig leaves positions uninitialised and compares the whole input to decide whether to
    // recompute: an unset target position made that choice (and a result's last bits) depend on
    // what the heap held before. Every field it compares is set here.
    v.current_position[i] = v.target_position[i] = 0.0;
    v.current_velocity[i] = v.current_acceleration[i] = 0.0;
    v.target_velocity[i] = v.target_acceleration[i] = 0.0;
  }
  auto& h = impl_->hin;
  h.current_position[0] = h.target_position[0] = h0;
  h.current_velocity[0] = h.current_acceleration[0] = 0.0;
  h.target_velocity[0] = 0.0;
  impl_->vel.reset();
  impl_->height.reset();
}

void LocomotionSmoother::update(const LocomotionCommand& target, LocomotionCommand& out) noexcept {
  auto& v = impl_->vin;
  const double t[3] = {target.vx_m_s, target.vy_m_s, target.yaw_rate_rad_s};
  for (int i = 0; i < 3; ++i) {
    const double ti = std::isfinite(t[i]) ? std::clamp(t[i], -config_.max_speed[i], config_.max_speed[i]) : 0.0;
    v.target_velocity[i] = ti;
  }
  double vel[3];
  if (impl_->vel.update(v, impl_->vout) >= 0) {
    for (int i = 0; i < 3; ++i) {
      // The profile only moves between the current and the target velocity; the cap is a guard.
      vel[i] = std::clamp(impl_->vout.new_velocity[i], -config_.max_speed[i], config_.max_speed[i]);
      v.current_position[i] = impl_->vout.new_position[i];  // unused by this interface; kept equal
      v.current_velocity[i] = vel[i];                       // so ruckig recomputes only on change
      v.current_acceleration[i] = impl_->vout.new_acceleration[i];
    }
  } else {
    for (int i = 0; i < 3; ++i) vel[i] = v.current_velocity[i] = v.current_acceleration[i] = 0.0;
    impl_->vel.reset();
  }
  auto& h = impl_->hin;
  const double ht = std::isfinite(target.height_m)
                        ? std::clamp(target.height_m, config_.height_min_m, config_.height_max_m)
                        : h.target_position[0];
  h.target_position[0] = ht;
  double hpos = h.current_position[0];
  if (impl_->height.update(h, impl_->hout) >= 0) {
    hpos = std::clamp(impl_->hout.new_position[0], config_.height_min_m, config_.height_max_m);
    h.current_position[0] = hpos;
    h.current_velocity[0] = impl_->hout.new_velocity[0];
    h.current_acceleration[0] = impl_->hout.new_acceleration[0];
  } else {
    h.current_velocity[0] = h.current_acceleration[0] = 0.0;
    impl_->height.reset();
  }
  out.vx_m_s = vel[0];
  out.vy_m_s = vel[1];
  out.yaw_rate_rad_s = vel[2];
  out.height_m = hpos;
}

}  // namespace egohumanoid

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <ruckig/ruckig.hpp>

#include "smooth/smoother.hpp"

namespace egohumanoid {

namespace {

constexpr double kVelocityFloor = 1e-4;  // smallest accepted velocity limit [rad/s]

// Largest speed from which a stop (acceleration a, jerk j, starting at zero acceleration) fits in
// distance d: positive root of v^2/(2a) + v a/(2j) = d, an upper bound of the exact stopping distance.
double brake_velocity(double d, double a, double j) {
  if (d <= 0.0) return 0.0;
  const double c = a * a / j;
  return 0.5 * (-c + std::sqrt(c * c + 8.0 * a * d));
}

// The time-optimal jerk-limited stop of one joint moving toward +x (v >= 0; a of any sign, |a| <= A):
// up to three constant-jerk phases that end at v = 0 (and a = 0 unless v reaches 0 while a < 0 is
// still ramping up). Stop is exact: sampling it at any time gives a state on the same stop.
struct Stop {
  int n = 0;
  double jerk[3] = {0, 0, 0};
  double dur[3] = {0, 0, 0};
};

Stop plan_stop(double v, double a, double A, double J) {
  Stop s;
  if (a < 0 && v <= a * a / (2 * J)) {  // v hits 0 while a ramps up at +J
    const double disc = std::max(0.0, a * a - 2 * J * v);
    s.n = 1;
    s.jerk[0] = J;
    s.dur[0] = std::max(0.0, (-a - std::sqrt(disc)) / J);
    return s;
  }
  const double a1sq = J * v + 0.5 * a * a;
  if (a1sq <= A * A) {  // jerk down to a1, then up to 0: no constant-deceleration phase
    const double a1 = -std::sqrt(a1sq);
    s.n = 2;
    s.jerk[0] = -J;
    s.dur[0] = std::max(0.0, (a - a1) / J);
    s.jerk[1] = J;
    s.dur[1] = -a1 / J;
    return s;
  }
  const double v1 = v + (a * a - A * A) / (2 * J);  // velocity when a reaches -A
  s.n = 3;
  s.jerk[0] = -J;
  s.dur[0] = std::max(0.0, (a + A) / J);
  s.jerk[1] = 0.0;
  s.dur[1] = std::max(0.0, (v1 - A * A / (2 * J)) / A);
  s.jerk[2] = J;
  s.dur[2] = A / J;
  return s;
}

// Integrate (p, v, a) along `s` for time t (beyond its end: at rest, a = 0).
void sample_stop(const Stop& s, double t, double& p, double& v, double& a) {
  for (int k = 0; k < s.n && t > 0; ++k) {
    const double h = std::min(t, s.dur[k]);
    const double j = s.jerk[k];
    p += v * h + a * h * h / 2 + j * h * h * h / 6;
    v += a * h + j * h * h / 2;
    a += j * h;
    t -= h;
  }
  if (t > 0) {  // the stop is over
    v = std::max(v, 0.0);
    if (s.n >= 2) a = 0.0;
  }
}

// Direction of travel for stopping purposes: +1, -1, or 0 at rest.
int travel_direction(double v, double a) {
  if (v > 0 || (v == 0 && a > 0)) return 1;
  if (v < 0 || (v == 0 && a < 0)) return -1;
  return 0;
}

// Where a full stop from (p, v, a) ends, for the limit that the motion heads to.
double stop_position(double p, double v, double a, double A, double J) {
  const int dir = travel_direction(v, a);
  if (dir == 0) return p;
  const Stop s = plan_stop(dir * v, dir * a, A, J);
  double x = 0, vv = dir * v, aa = dir * a;
  sample_stop(s, 1e9, x, vv, aa);
  return p + dir * x;
}

// One cycle (dt) of the full stop from (p, v, a).
void brake_step(double& p, double& v, double& a, double A, double J, double dt) {
  const int dir = travel_direction(v, a);
  if (dir == 0) return;
  const Stop s = plan_stop(dir * v, dir * a, A, J);
  double x = 0, vv = dir * v, aa = dir * a;
  sample_stop(s, dt, x, vv, aa);
  p += dir * x;
  v = dir * vv;
  a = dir * aa;
}

// One ruckig instance over N consecutive joints, with our position-limit enforcement.
template <size_t N>
class Group {
 public:
  Group(const JointLimit* limits, double dt, double target_period, double margin, double timeout_factor, bool scheduled)
      : otg_(dt), dt_(dt), period_(target_period), margin_(margin), timeout_(timeout_factor * target_period),
        scheduled_(scheduled) {
    for (size_t i = 0; i < N; ++i) lim_[i] = limits[i];
    in_.synchronization = sync_mode();
    for (size_t i = 0; i < N; ++i) {
      in_.max_velocity[i] = lim_[i].max_velocity_rad_s;
      in_.max_acceleration[i] = lim_[i].max_acceleration_rad_s2;
      in_.max_jerk[i] = lim_[i].max_jerk_rad_s3;
      const double mid = 0.5 * (lim_[i].lower_rad + lim_[i].upper_rad);
      in_.current_position[i] = in_.target_position[i] = prev_target_[i] = mid;
    }
  }

  int reset(const double* q, const double* dq) {
    int clamped = 0;
    for (size_t i = 0; i < N; ++i) {
      const double p = std::isfinite(q[i]) ? q[i] : 0.5 * (lim_[i].lower_rad + lim_[i].upper_rad);
      const double v = (dq != nullptr && std::isfinite(dq[i])) ? dq[i] : 0.0;
      const double pc = std::clamp(p, lim_[i].lower_rad, lim_[i].upper_rad);
      const double vc = std::clamp(v, -lim_[i].max_velocity_rad_s, lim_[i].max_velocity_rad_s);
      clamped += (pc != q[i]) || (dq != nullptr && vc != dq[i]);
      in_.current_position[i] = pc;
      in_.current_velocity[i] = vc;
      in_.current_acceleration[i] = 0.0;
      in_.target_position[i] = clamp_target(i, pc);
      in_.target_velocity[i] = 0.0;
      prev_target_[i] = in_.target_position[i];
      vff_[i] = 0.0;
    }
    have_prev_ = false;
    since_target_ = 0;
    new_target_ = true;
    in_.synchronization = sync_mode();
    in_.minimum_duration.reset();
    otg_.reset();
    return clamped;
  }

  int set_target(const double* q) {
    int clamped = 0;
    const bool use_ff = have_prev_ && static_cast<double>(since_target_) * dt_ <= timeout_;
    for (size_t i = 0; i < N; ++i) {
      const double t = std::isfinite(q[i]) ? clamp_target(i, q[i]) : in_.target_position[i];
      clamped += (t != q[i]);
      double v = 0.0;
      if (use_ff && lim_[i].velocity_feedforward > 0.0) {
        v = lim_[i].velocity_feedforward * (t - prev_target_[i]) / period_;
        // a stop inside the limits must stay possible from the target state
        const double room = v > 0 ? lim_[i].upper_rad - t : t - lim_[i].lower_rad;
        const double vb = std::min(lim_[i].max_velocity_rad_s,
                                   brake_velocity(room, lim_[i].max_acceleration_rad_s2, lim_[i].max_jerk_rad_s3));
        v = std::clamp(v, -vb, vb);
      }
      in_.target_position[i] = t;
      in_.target_velocity[i] = v;
      vff_[i] = v;
      prev_target_[i] = t;
    }
    have_prev_ = true;
    since_target_ = 0;
    new_target_ = true;
    in_.synchronization = sync_mode();
    for (size_t i = 0; i < N; ++i) in_.max_jerk[i] = lim_[i].max_jerk_rad_s3;
    return clamped;
  }

  void hold() {
    for (size_t i = 0; i < N; ++i) vff_[i] = in_.target_velocity[i] = 0.0;
    have_prev_ = false;
    new_target_ = true;  // recompute now: come to rest on the current targets
  }

  // One cycle; writes N values into p/v/a. Returns the ruckig result.
  int update(double* p, double* v, double* a, int& brake_int, int& pos_int, int& vel_int, bool& new_calc) {
    bool changed = new_target_;
    new_target_ = false;
    ++since_target_;
    if (static_cast<double>(since_target_) * dt_ > timeout_) {
      for (size_t i = 0; i < N; ++i) {
        vff_[i] = 0.0;
        if (in_.target_velocity[i] != 0.0) {
          in_.target_velocity[i] = 0.0;
          changed = true;
        }
      }
    }
    if (changed) {
      if (scheduled_) {
        in_.minimum_duration = std::max(0.0, period_ - static_cast<double>(since_target_ - 1) * dt_);
      } else {
        in_.minimum_duration.reset();
      }
    }

    ruckig::Result res = otg_.update(in_, out_);
    if (res < 0 && in_.synchronization != ruckig::Synchronization::None) {
      // Time synchronization can fail numerically (ErrorSynchronizationCalculation) on some
      // near-degenerate inputs; every DoF on its own always has a profile: retry that way.
      in_.synchronization = ruckig::Synchronization::None;
      in_.minimum_duration.reset();
      res = otg_.update(in_, out_);  // stays unsynchronized until the next target
      ++fallbacks_;
    }
    if (res < 0) {
      // ruckig 0.19.4 fails numerically on some inputs that sit on a profile boundary, e.g. a
      // rest-to-rest move of exactly 2 a^3 / j^2 (0.25 rad at a = 50, j = 1000) plus rounding
      // (ErrorExecutionTimeCalculation, -110). A jerk limit 1e-6 lower moves off the boundary;
      // it stays until the next target (set_target restores the limits).
      for (size_t i = 0; i < N; ++i) in_.max_jerk[i] = lim_[i].max_jerk_rad_s3 * (1.0 - 1e-6);
      res = otg_.update(in_, out_);
      ++fallbacks_;
    }
    new_calc = out_.new_calculation;
    for (size_t i = 0; i < N; ++i) {
      const JointLimit& L = lim_[i];
      const double A = L.max_acceleration_rad_s2, J = L.max_jerk_rad_s3;
      double pi, vi, ai;
      bool ok = false;
      if (res >= 0) {
        pi = out_.new_position[i];
        vi = out_.new_velocity[i];
        ai = out_.new_acceleration[i];
        // Accept ruckig's state only if a full stop from it still ends inside the limits.
        const double ps = stop_position(pi, vi, ai, A, J);
        ok = pi >= L.lower_rad && pi <= L.upper_rad && ps >= L.lower_rad - kStopSlack && ps <= L.upper_rad + kStopSlack;
      }
      if (!ok) {
        // Brake instead: one cycle of the full stop from the previous state (which could stop in
        // time, by this same rule), so jerk and acceleration stay within their limits.
        pi = in_.current_position[i];
        vi = in_.current_velocity[i];
        ai = in_.current_acceleration[i];
        brake_step(pi, vi, ai, A, J, dt_);
        ++brake_int;
      }
      // Last resort (an unstoppable start from reset): the hard limits.
      if (pi > L.upper_rad || pi < L.lower_rad) {
        pi = std::clamp(pi, L.lower_rad, L.upper_rad);
        if ((pi >= L.upper_rad && vi > 0) || (pi <= L.lower_rad && vi < 0)) vi = 0.0;
        ai = 0.0;
        ++pos_int;
      }
      if (std::abs(vi) > L.max_velocity_rad_s) {  // ruckig reaches v_max up to rounding: clamp always,
        vel_int += std::abs(vi) > L.max_velocity_rad_s * (1.0 + 1e-9);  // count what is more than that
        vi = std::clamp(vi, -L.max_velocity_rad_s, L.max_velocity_rad_s);
      }
      p[i] = in_.current_position[i] = pi;
      v[i] = in_.current_velocity[i] = vi;
      a[i] = in_.current_acceleration[i] = ai;
    }
    if (res < 0) otg_.reset();
    return static_cast<int>(res);
  }

  int64_t fallbacks_ = 0;  // cycles that needed the unsynchronized retry

 private:
  static constexpr double kStopSlack = 1e-12;  // [rad] rounding slack of the stop test

  ruckig::Synchronization sync_mode() const {
    return scheduled_ ? ruckig::Synchronization::Time : ruckig::Synchronization::None;
  }
  // Targets stay limit_margin_rad inside the limits (less for very short ranges).
  double clamp_target(size_t i, double q) const {
    const double m = std::min(margin_, 0.5 * (lim_[i].upper_rad - lim_[i].lower_rad));
    return std::clamp(q, lim_[i].lower_rad + m, lim_[i].upper_rad - m);
  }

  ruckig::Ruckig<N> otg_;
  ruckig::InputParameter<N> in_;
  ruckig::OutputParameter<N> out_;
  std::array<JointLimit, N> lim_{};
  std::array<double, N> prev_target_{};
  std::array<double, N> vff_{};
  double dt_, period_, margin_, timeout_;
  bool scheduled_;
  bool have_prev_ = false;
  bool new_target_ = false;
  int64_t since_target_ = 0;
};

}  // namespace

struct JointSmoother::Impl {
  static constexpr int kWaist = 0, kLeft = 3, kRight = 10, kHands = kSmoothedBodyJoints;
  Group<3> waist;
  Group<7> left;
  Group<7> right;
  Group<14> hands;
  explicit Impl(const JointSmootherConfig& c)
      : waist(&c.joints[kWaist], c.control_period_s, c.target_period_s, c.limit_margin_rad,
              c.feedforward_timeout_factor, true),
        left(&c.joints[kLeft], c.control_period_s, c.target_period_s, c.limit_margin_rad, c.feedforward_timeout_factor,
             true),
        right(&c.joints[kRight], c.control_period_s, c.target_period_s, c.limit_margin_rad,
              c.feedforward_timeout_factor, true),
        hands(&c.joints[kHands], c.control_period_s, c.target_period_s, c.limit_margin_rad,
              c.feedforward_timeout_factor, false) {}
};

void validate_config(const JointSmootherConfig& c) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("JointSmootherConfig." + what); };
  if (!(std::isfinite(c.control_period_s) && c.control_period_s > 0)) bad("control_period_s: must be finite and > 0");
  if (!(std::isfinite(c.target_period_s) && c.target_period_s >= c.control_period_s)) {
    bad("target_period_s: must be finite and >= control_period_s");
  }
  if (!(std::isfinite(c.feedforward_timeout_factor) && c.feedforward_timeout_factor >= 1.0)) {
    bad("feedforward_timeout_factor: must be finite and >= 1");
  }
  if (!(std::isfinite(c.limit_margin_rad) && c.limit_margin_rad >= 0)) bad("limit_margin_rad: must be finite and >= 0");
  for (int i = 0; i < kSmoothedJoints; ++i) {
    const JointLimit& L = c.joints[i];
    const std::string j = "joints[" + std::to_string(i) + "].";
    if (!(std::isfinite(L.lower_rad) && std::isfinite(L.upper_rad) && L.lower_rad < L.upper_rad)) {
      bad(j + "lower_rad/upper_rad: need finite lower < upper (fill the limits from the robot model)");
    }
    if (!(std::isfinite(L.max_velocity_rad_s) && L.max_velocity_rad_s > kVelocityFloor)) {
      bad(j + "max_velocity_rad_s: must be finite and > 1e-4");
    }
    if (!(std::isfinite(L.max_acceleration_rad_s2) && L.max_acceleration_rad_s2 > 0)) {
      bad(j + "max_acceleration_rad_s2: must be finite and > 0");
    }
    if (!(std::isfinite(L.max_jerk_rad_s3) && L.max_jerk_rad_s3 > 0))
      bad(j + "max_jerk_rad_s3: must be finite and > 0");
    if (!(L.velocity_feedforward >= 0 && L.velocity_feedforward <= 1))
      bad(j + "velocity_feedforward: must be in [0, 1]");
  }
}

JointSmoother::JointSmoother(const JointSmootherConfig& config) : config_(config) {
  validate_config(config_);
  impl_ = std::make_unique<Impl>(config_);
}

JointSmoother::~JointSmoother() = default;

int JointSmoother::reset(const JointVector& q, const JointVector* dq) noexcept {
  const double* v = dq != nullptr ? dq->data() : nullptr;
  auto off = [&](int k) { return v != nullptr ? v + k : nullptr; };
  int n = impl_->waist.reset(q.data() + Impl::kWaist, off(Impl::kWaist));
  n += impl_->left.reset(q.data() + Impl::kLeft, off(Impl::kLeft));
  n += impl_->right.reset(q.data() + Impl::kRight, off(Impl::kRight));
  n += impl_->hands.reset(q.data() + Impl::kHands, off(Impl::kHands));
  return n;
}

void JointSmoother::hold() noexcept {
  impl_->waist.hold();
  impl_->left.hold();
  impl_->right.hold();
  impl_->hands.hold();
}

void JointSmoother::update(const JointSmootherInput& in, JointSmootherOutput& out) noexcept {
  out.brake_interventions = out.position_interventions = out.velocity_interventions = out.targets_clamped = 0;
  if (in.new_target) {
    const double* t = in.target_position_rad.data();
    out.targets_clamped += impl_->waist.set_target(t + Impl::kWaist);
    out.targets_clamped += impl_->left.set_target(t + Impl::kLeft);
    out.targets_clamped += impl_->right.set_target(t + Impl::kRight);
    out.targets_clamped += impl_->hands.set_target(t + Impl::kHands);
  }
  bool nc[4] = {false, false, false, false};
  int r[4];
  double* p = out.position_rad.data();
  double* v = out.velocity_rad_s.data();
  double* a = out.acceleration_rad_s2.data();
  int& bi = out.brake_interventions;
  int& pi = out.position_interventions;
  int& vi = out.velocity_interventions;
  r[0] = impl_->waist.update(p + Impl::kWaist, v + Impl::kWaist, a + Impl::kWaist, bi, pi, vi, nc[0]);
  r[1] = impl_->left.update(p + Impl::kLeft, v + Impl::kLeft, a + Impl::kLeft, bi, pi, vi, nc[1]);
  r[2] = impl_->right.update(p + Impl::kRight, v + Impl::kRight, a + Impl::kRight, bi, pi, vi, nc[2]);
  r[3] = impl_->hands.update(p + Impl::kHands, v + Impl::kHands, a + Impl::kHands, bi, pi, vi, nc[3]);
  const int worst = *std::min_element(r, r + 4);
  const bool all_finished = std::all_of(r, r + 4, [](int x) { return x == ruckig::Result::Finished; });
  out.result = worst < 0 ? worst : (all_finished ? 1 : 0);
  out.new_calculation = nc[0] || nc[1] || nc[2] || nc[3];

  ++counters_.cycles;
  counters_.recalculations += out.new_calculation;
  counters_.brake_interventions += bi;
  counters_.position_interventions += pi;
  counters_.velocity_interventions += vi;
  counters_.targets_clamped += out.targets_clamped;
  counters_.errors += worst < 0;
  counters_.sync_fallbacks =
      impl_->waist.fallbacks_ + impl_->left.fallbacks_ + impl_->right.fallbacks_ + impl_->hands.fallbacks_;
}

}  // namespace egohumanoid

#include "bsw/sample_check.hpp"

#include <algorithm>
#include <cmath>

namespace bsw {

const char* reject_name(Reject r) {
  switch (r) {
    case Reject::non_finite: return "non_finite";
    case Reject::non_unit_quaternion: return "non_unit_quaternion";
    case Reject::wrong_sender: return "wrong_sender";
    case Reject::step_outside_window: return "step_outside_window";
    case Reject::stamp: return "stamp";
    case Reject::invalid_value: return "invalid_value";
  }
  return "unknown";
}

std::int64_t step_window_half_width(double control_hz) {
  return std::max<std::int64_t>(kStepWindowMin, static_cast<std::int64_t>(std::ceil(kStepWindow_s * control_hz)));
}

StepWindow window_around(std::int64_t k, double control_hz, std::int64_t k_end) {
  const std::int64_t h = step_window_half_width(control_hz);
  return {std::max<std::int64_t>(0, k - h), std::min(k + h, k_end)};
}

StepWindow receiver_window(bool lockstep, std::int64_t k_now, double control_hz, std::int64_t k_end, double start_at_s,
                           double wall_now_s) {
  if (lockstep) return k_now < 0 ? StepWindow{0, k_end} : window_around(k_now, control_hz, k_end);
  if (start_at_s <= 0.0) return {0, k_end};
  const double grid = std::floor((wall_now_s - start_at_s) * control_hz);
  const std::int64_t k_wall = grid > 0.0 ? static_cast<std::int64_t>(grid) : 0;
  // No honest sender is ahead of the grid; a late receiver (an overloaded machine) still accepts
  // what its neighbours, as late as itself, send for its own step.
  StepWindow w = window_around(k_wall, control_hz, k_end);
  if (k_now >= 0 && k_now < k_wall) w.first = window_around(k_now, control_hz, k_end).first;
  return w;
}

std::optional<Reject> check_header(std::uint64_t sender, std::uint64_t step, double stamp_s, int expected_sender,
                                   const StepWindow& w, const StampRule& stamps) {
  if (expected_sender < 0 || sender != static_cast<std::uint64_t>(expected_sender)) return Reject::wrong_sender;
  if (!w.contains(step)) return Reject::step_outside_window;
  if (!std::isfinite(stamp_s)) return Reject::non_finite;
  if (stamps.lockstep) {
    // The sender computed the same expression (tick_time): equal to the last bit.
    if (stamp_s != static_cast<double>(step) / stamps.control_hz) return Reject::stamp;
  } else if (std::abs(stamp_s - stamps.wall_now_s) > kStampTolerance_s) {
    return Reject::stamp;
  }
  return std::nullopt;
}

namespace {
bool finite(const Vec3& v) { return v.allFinite(); }
bool finite(const Quat& q) { return q.coeffs().allFinite(); }
}  // namespace

bool is_unit(const Quat& q) { return std::abs(q.norm() - 1.0) <= kUnitQuaternionTolerance; }

std::optional<Reject> check_value(const RigidBodyState& x) {
  if (!finite(x.p_W) || !finite(x.v_W) || !finite(x.q_WB) || !finite(x.omega_B)) return Reject::non_finite;
  if (!is_unit(x.q_WB)) return Reject::non_unit_quaternion;
  return std::nullopt;
}

std::optional<Reject> check_value(const NeighborBroadcast& b) {
  if (!finite(b.omega_B) || !finite(b.accel_B)) return Reject::non_finite;
  return std::nullopt;
}

std::optional<Reject> check_value(const ActuatorSample& a) {
  if (!finite(a.accel_demand_F) || !finite(a.accel_limited_F) || !std::isfinite(a.demand.thrust_N) ||
      !std::isfinite(a.applied.thrust_N) || !finite(a.demand.torque_B) || !finite(a.applied.torque_B) ||
      !std::isfinite(a.tilt_rad)) {
    return Reject::non_finite;
  }
  if (a.applied.thrust_N < 0.0 || a.tilt_rad < 0.0 || a.tilt_rad > kPi) return Reject::invalid_value;
  return std::nullopt;
}

std::optional<Reject> check_value(const LeaderReference& r, double scale) {
  if (!finite(r.p_W) || !finite(r.v_W) || !finite(r.a_W) || !finite(r.q_WD) || !finite(r.omega_D) ||
      !finite(r.domega_D) || !std::isfinite(scale)) {
    return Reject::non_finite;
  }
  if (!is_unit(r.q_WD)) return Reject::non_unit_quaternion;
  if (!(scale > 0.0)) return Reject::invalid_value;
  return std::nullopt;
}

std::uint64_t RejectCounts::total() const {
  std::uint64_t t = 0;
  for (auto n : n_) t += n;
  return t;
}

std::string RejectCounts::describe() const {
  std::string s;
  for (int c = 0; c < kRejectCauses; ++c) {
    if (n_[static_cast<size_t>(c)] == 0) continue;
    s += (s.empty() ? "" : ", ") + std::string(reject_name(static_cast<Reject>(c))) + " " + std::to_string(n_[static_cast<size_t>(c)]);
  }
  return s.empty() ? "none" : s;
}

}  // namespace bsw

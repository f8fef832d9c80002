// What a received sample must be before anything uses it: the one check of every sample that
// arrives from outside the process (an agent's neighbours' truth and state, a leader agent's
// reference, the monitor's truth and status), the same rules in every executable. DDS-free: the
// executables convert a sample to core types, then ask.
//
// A sample is rejected when
//   - a number in it is NaN or infinite;
//   - its quaternion is not unit (| |q| - 1 | > kUnitQuaternionTolerance);
//   - its sender id is not the one the topic belongs to (agent_id of bsw/v1/agent/3/state is 3);
//   - its step lies outside the receiver's step window (StepWindow);
//   - its stamp disagrees with its step (simulated clock: t_k = k / control_hz exactly) or with
//     the receiver's wall clock by more than kStampTolerance_s (real time);
//   - a value is outside its domain (an enum value the wire version does not define, a formation
//     scale that is not positive).
// A rejected sample is counted by cause (RejectCounts), never stored, and so never reaches a
// controller, the leader process or the monitor's judgement. Well-formed samples from a stranger
// who claims an agent's topic pass these checks: shutting strangers out is DDS-Security's job.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "bsw/agent_runtime.hpp"
#include "bsw/airframe.hpp"
#include "bsw/control.hpp"

namespace bsw {

enum class Reject : std::uint8_t { non_finite, non_unit_quaternion, wrong_sender, step_outside_window, stamp, invalid_value };
constexpr int kRejectCauses = 6;
/// "non_finite", "non_unit_quaternion", ... (the names the logs and the tests use).
const char* reject_name(Reject r);

/// | |q| - 1 | above this is not a unit quaternion. Every airframe renormalizes its attitude each
/// step (|q| within 1e-15 of 1), so any honest sample passes by nine orders of magnitude.
constexpr double kUnitQuaternionTolerance = 1e-6;
/// Real time: a stamp further than this from the receiver's wall clock, ahead or behind, is
/// rejected. Hosts must keep their clocks this close (NTP does by far); data that is merely old is
/// the link's to judge (link.hpp, max_age_periods), not this check's.
constexpr double kStampTolerance_s = 5.0;

/// The steps a receiver accepts: [first, last], both inclusive.
struct StepWindow {
  std::int64_t first = 0;
  std::int64_t last = 0;
  bool contains(std::uint64_t step) const {
    return last >= 0 && step <= static_cast<std::uint64_t>(last) && static_cast<std::int64_t>(step) >= first;
  }
};

/// Steps more than this far from the receiver's reference step are outside its window: at least
/// kStepWindowMin steps, and one second of steps at fast rates. An honest neighbour is at most
/// one step ahead in lockstep, and never ahead of the common wall-clock grid in real time; the
/// leader process is at most a few steps ahead of its leader agents.
constexpr std::int64_t kStepWindowMin = 64;
constexpr double kStepWindow_s = 1.0;
std::int64_t step_window_half_width(double control_hz);
/// The window around reference step k (the receiver's current step in lockstep, the wall-clock
/// grid's step in real time), cut to [0, k_end]: no honest sender has a step beyond its run's end.
StepWindow window_around(std::int64_t k, double control_hz, std::int64_t k_end);

/// A receiver's window: in lockstep around its own current step k_now ([0, k_end] with k_now < 0);
/// in real time around the step of the common wall-clock grid that starts at start_at_s (never
/// before step 0: a swarm announces step 0 ahead of its start), reaching back to k_now's window
/// when the receiver runs late (k_now < 0: it has no step of its own); without a common start,
/// [0, k_end].
StepWindow receiver_window(bool lockstep, std::int64_t k_now, double control_hz, std::int64_t k_end, double start_at_s,
                           double wall_now_s);

/// How a sample's stamp must relate to its step: the simulated clock stamps t_k = k / control_hz
/// exactly; real time stamps the sender's wall clock [s since the Unix epoch].
struct StampRule {
  bool lockstep = true;
  double control_hz = 1.0;
  double wall_now_s = 0.0;  ///< real time: the receiver's wall clock when the sample arrived
};

/// The header of a sample: who sent it, at which step, with which stamp.
std::optional<Reject> check_header(std::uint64_t sender, std::uint64_t step, double stamp_s, int expected_sender,
                                   const StepWindow& w, const StampRule& stamps);

std::optional<Reject> check_value(const RigidBodyState& x);
std::optional<Reject> check_value(const NeighborBroadcast& b);
std::optional<Reject> check_value(const LeaderReference& r, double scale);
/// Finite numbers, a thrust that is not negative and a tilt within [0, pi].
std::optional<Reject> check_value(const ActuatorSample& a);
bool is_unit(const Quat& q);

/// Rejections counted by cause. Not thread-safe: the caller holds the lock of what it protects.
class RejectCounts {
 public:
  /// Counts one; true when it is the first of its cause (log it then: once per cause).
  bool add(Reject r) { return ++n_[static_cast<size_t>(r)] == 1; }
  std::uint64_t count(Reject r) const { return n_[static_cast<size_t>(r)]; }
  std::uint64_t total() const;
  /// "non_finite 3, wrong_sender 2" in cause order, "none" when nothing was rejected.
  std::string describe() const;

 private:
  std::array<std::uint64_t, kRejectCauses> n_{};
};

}  // namespace bsw

// The leaders' manoeuvre schedule and the formation reference it defines: an origin moving with a
// base velocity plus altitude changes, a scale, and a heading (the formation orientation R_d).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bsw/control.hpp"

namespace bsw {

/// A smooth change of one quantity, starting at its phase's t_start. The profile is the quintic
/// smoothstep, so the reference's acceleration and angular acceleration stay continuous.
struct Maneuver {
  double value = 0.0;     ///< scale: the target scale; altitude: delta z [m, +down]; heading: delta [rad]
  double duration = 1.0;  ///< [s]
};

struct Phase {
  std::string name;
  double t_start = 0.0;
  double t_end = 0.0;  ///< the next phase's t_start, or the run's duration
  std::optional<Maneuver> scale, altitude, heading;
  double max_bearing_error = 1e-3;   ///< pass threshold at t_end
  double max_attitude_error = 1e-2;  ///< pass threshold at t_end
};

/// A curve the formation's origin flies instead of a base velocity (`schedule.path`), level, from
/// the anchor leader's start, its tangent there along the initial heading. The formation's heading
/// follows the tangent (the path sets it: no heading manoeuvre goes with a path); scale and
/// altitude manoeuvres add to it as they do to a straight leg. The curve's parameter phi runs at
/// a rate that rises from 0 to its full value over ramp_s by the quintic smoothstep, so the
/// leaders' acceleration and angular acceleration are continuous from rest on; the leaders' feed-
/// forward is the path's exact acceleration. The project's addition: the paper flies straight legs.
///
/// Waypoints are joined by a cubic spline whose parameter is the chord length (so the origin flies
/// at about `speed`): clamped at the start along the initial heading, natural (no curvature) at
/// the last point, twice continuously differentiable, so the acceleration is continuous and the
/// heading rate too; the heading acceleration steps at the waypoints. The origin comes to rest at
/// the last point, its rate falling over ramp_s as it rose, and holds there with the last heading.
struct Path {
  enum class Shape { none, circle, figure_eight, waypoints };
  Shape shape = Shape::none;
  double radius_m = 0.0;   ///< circle
  double speed_m_s = 0.0;  ///< circle: the speed along it at the full rate
  bool left = false;       ///< circle: turns left (heading decreasing, z down), else right
  double size_m = 0.0;     ///< figure eight: A of the lemniscate of Gerono x = A sin phi, y = A/2 sin 2 phi
  double period_s = 0.0;   ///< figure eight: one loop at the full rate
  double start_s = 0.0;    ///< the origin waits at rest until then
  double ramp_s = 0.0;     ///< from rest to the full rate
  /// Waypoints: world x, y from the anchor's start [m], in order (the start is the first knot);
  /// speed_m_s is the rate of the chord length. set_waypoints builds the spline.
  std::vector<std::array<double, 2>> points;
  struct Spline {
    std::vector<double> s;                     ///< knots: cumulative chord length [m], s[0] = 0
    std::vector<std::array<double, 2>> y, m;  ///< the knots' points and second derivatives
    std::vector<double> theta;                 ///< the tangent's angle, unwrapped, at kThetaSamples per segment
  } spline;
  static constexpr int kThetaSamples = 16;
  /// The full rate of phi: speed / radius or 2 pi / period [rad/s]; for waypoints speed [m/s].
  double rate() const;
  /// Where phi ends (the waypoints' total chord length [m]); 0: it never ends.
  double end() const { return spline.s.empty() ? 0.0 : spline.s.back(); }
};

/// Makes p a waypoint path through `points` whose tangent at the start is along `initial_heading`
/// [rad]. Throws std::invalid_argument, saying why, for two points less than 1 mm apart (the
/// start counts), a path shorter than its two ramps at full speed (speed x ramp_s), or a spline
/// whose speed along its parameter falls below 0.2 (a turn too sharp for its spacing: the heading
/// would swing through a near-cusp).
void set_waypoints(Path* p, std::vector<std::array<double, 2>> points, double initial_heading);
const char* to_string(Path::Shape s);

struct Schedule {
  Vec3 base_velocity_W = Vec3::Zero();  ///< translation throughout [m/s] (zero with a path)
  Path path;                            ///< or a curve (shape none: none)
  /// false (the default, the project's square so far): the base velocity stays fixed in W while
  /// the formation turns. true (`base_velocity_frame: formation`, Case 4 as the paper describes
  /// it): the base velocity is given in the formation frame and turns with R_d(t), so that after a
  /// turn the formation flies along its new heading; the origin is then the integral of
  /// R_d(t) v_b, exact between turns and by 16-point Gauss-Legendre quadrature over each turn.
  bool velocity_turns_with_heading = false;
  Vec3 origin_W = Vec3::Zero();         ///< the anchor leader's target at t = 0 [m]
  double initial_scale = 1.0;
  double initial_heading = 0.0;  ///< [rad]
  std::vector<Phase> phases;
};

/// The formation reference at one instant, with first and second time derivatives.
struct FormationState {
  Vec3 origin = Vec3::Zero(), origin_dot = Vec3::Zero(), origin_ddot = Vec3::Zero();
  double scale = 1.0, scale_dot = 0.0, scale_ddot = 0.0;
  double heading = 0.0, heading_dot = 0.0, heading_ddot = 0.0;
  /// R_d(t) as q_WD: the rotation about the world z axis by the heading.
  Quat orientation() const { return yaw_quat(heading); }
};

FormationState evaluate(const Schedule& schedule, double t);

/// The reference of a leader whose target is r_F from the anchor in the nominal shape:
/// p = o + s R_d r_F, with v and a its exact derivatives, Q_d = R_d, omega_d = heading rate.
LeaderReference leader_reference(const FormationState& f, const Vec3& r_F);

/// A held reference (operator HOLD or LAND): the same pose, at rest.
LeaderReference frozen(LeaderReference r);

/// A leader agent whose references have stopped coming (the leader process is lost, or late)
/// flies the last one it received, decelerated to hover: dt_s after it, each component of the
/// velocity is critically damped, v(t) = (v0 + (a0 + v0/tau) t) e^(-t/tau), tau = kReferenceDecay_s,
/// and so is the heading rate (from w0 and its rate); the position and the heading are their
/// integrals. Position, velocity and acceleration are continuous at dt = 0 (to second order it is
/// the last reference carried forward, p0 + v0 t + a0 t^2/2, so a leader that starts to decelerate
/// feels no step), and the reference comes to rest 2 v0 tau + a0 tau^2 further on (the
/// heading 2 w0 tau + dw0 tau^2). Every leader agent decelerates the same way, so the formation
/// keeps its shape. The project's rule; the paper assumes the reference is always there
/// (Assumption 2).
constexpr double kReferenceDecay_s = 0.5;
/// ... on a leg of constant velocity the decelerated reference comes to rest where the schedule
/// is kReferenceRest_s = 2 tau later (v0 2 tau further on).
constexpr double kReferenceRest_s = 2.0 * kReferenceDecay_s;
LeaderReference decelerated(const LeaderReference& last, double dt_s);

/// The index of the phase active at t (the last with t_start <= t).
int phase_at(const Schedule& schedule, double t);

/// The operator's commands to the whole swarm (bsw_command, or bsw_simulate --command).
enum class OperatorCommand {
  resume,  ///< continue the schedule from where it was held
  hold,    ///< keep formation, stop translating: the reference freezes
  land,    ///< freeze the reference for good; every agent stops after kLandSettle_s
};
const char* to_string(OperatorCommand c);

/// After LAND, agents keep controlling this long before their loops stop [s] (a project choice).
constexpr double kLandSettle_s = 20.0;

/// A command that takes effect at a control step (the first step it applies to).
struct TimedCommand {
  OperatorCommand kind = OperatorCommand::hold;
  std::int64_t step = 0;
};

/// Parses "KIND@SECONDS" (hold@60, resume@80, land@100) into a command at the step of that time;
/// throws std::invalid_argument with the reason.
TimedCommand parse_timed_command(const std::string& text, double control_hz);

/// The leaders' references step by step: the schedule with the operator's commands applied at
/// the steps they take effect. HOLD freezes the schedule (the same pose, at rest: frozen()),
/// RESUME continues it from where it was held, LAND freezes it for good. The leader process and
/// the in-process simulator both use it, so that commands do the same in both.
class ReferenceGenerator {
 public:
  /// Starts at step first_step of the schedule (a late joiner of a common start starts later).
  ReferenceGenerator(const Schedule& schedule, double control_hz, std::int64_t first_step = 0);
  /// Queues a command; it applies at max(its step, the next step evaluated).
  void command(const TimedCommand& c);

  /// What one step of the generator gives.
  struct Step {
    std::int64_t k = 0;       ///< the control step
    double schedule_t = 0.0;  ///< the schedule time it evaluates [s]; stops while held
    FormationState f;
    bool held = false;        ///< held or landed: every reference is frozen
    std::uint32_t phase = 0;
    /// The reference of a leader r_F from the anchor (leader_reference, frozen when held).
    LeaderReference leader(const Vec3& r_F) const;
  };
  /// Step k's references: applies the commands due at k, then evaluates. Call for consecutive
  /// steps, starting at first_step.
  Step next(std::int64_t k);

  /// The step at which LAND took effect, or -1.
  std::int64_t landed_at() const { return landed_at_; }
  /// The schedule tick the next step evaluates (it does not advance while held).
  std::int64_t schedule_step() const { return k_sched_; }
  bool held() const { return held_; }

 private:
  const Schedule& schedule_;
  double hz_;
  std::int64_t k_sched_;  // schedule ticks: they do not advance while held
  bool held_ = false;
  std::int64_t landed_at_ = -1;
  std::vector<TimedCommand> pending_;
};

/// Where the leader process's schedule is, kept beyond the life of its process (bsw_leader
/// --schedule-file writes it every kScheduleRecordPeriod_s; a restarted leader process, bsw_leader
/// --restart, continues from it). One line:
///   bsw-schedule 2 step=K schedule_step=S held=0|1 landed=0|1 command_seq=N
/// `step`: the last control step published; `schedule_step`: the schedule tick the next step
/// evaluates (ReferenceGenerator::schedule_step); held, landed: the operator's commands in force.
struct ScheduleRecord {
  std::int64_t step = 0;
  std::int64_t schedule_step = 0;
  bool held = false;
  bool landed = false;
  /// The newest operator command's sequence number the process took (0: none). A restarted
  /// process ignores every command up to it: an operator's writer still lingering with its last
  /// RESUME must not end the restart's hold.
  std::uint32_t command_seq = 0;
};
constexpr double kScheduleRecordPeriod_s = 0.1;
/// The schedule tick a restarted leader process holds at (bsw_leader --restart): kReferenceRest_s
/// after the record's, where the leader agents' decelerated references came to rest (v0 2 tau
/// further on: exactly the schedule's pose 2 tau later on a leg of constant velocity); the record's
/// own tick when it was held or landed (its references were at rest already).
std::int64_t restart_schedule_step(const ScheduleRecord& r, double control_hz);
std::string format_schedule_record(const ScheduleRecord& r);
/// The record of one line, or nothing with `error` saying what is wrong with it.
std::optional<ScheduleRecord> parse_schedule_record(const std::string& line, std::string* error);

}  // namespace bsw

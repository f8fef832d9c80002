// The run policy: one set of rules, used by the in-process simulator and by the DDS monitor, for
//   - the ticks a run samples (TickSchedule): every logged tick, every phase end, the last tick;
//   - which agents are present in a sample, and when a tick can be sampled (SwarmTracker);
//   - when an agent is alive or lost (one definition, below);
//   - how a run ends, and its outcome: completed, landed, lost or interrupted (RunRecorder,
//     SwarmTracker), with the exit status that goes with it.
//
// Definitions (README, "Run policy"):
//   alive    an agent is alive until it has been silent (neither truth nor status heard) for
//            kLivenessTimeout_s. Agents publish their status at least every kStatusPeriod_s, also
//            while a lockstep waits and while a real-time run waits for its common start.
//            Silence is counted while the judge runs: a gap between two polls longer than
//            kStatusPeriod_s (the monitor itself starved of CPU, as with 32 agents under
//            SCHED_FIFO on 2 cores) counts as kStatusPeriod_s, so that the judge's own stall
//            never reads as the agents'. The same holds for the stall rule. Never heard: not yet
//            alive; a lockstep waits for it, real time for kJoinTimeout_s once the swarm flies.
//   present  an agent is present in the sample of tick k when its newest truth at or before k is
//            usable at k by the link's stale rule (link.hpp), and it has not finished before k.
//            Lockstep samples need the exact truth of tick k. An absent agent leaves a gap in
//            agents.csv, and its edges are not judged at a phase end (the phase fails).
//   lost     the run's outcome when some agent was absent from a sample it should have been in:
//            it fell silent, stopped before the end, or never came.
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bsw/agent_runtime.hpp"
#include "bsw/liveness.hpp"
#include "bsw/run_folder.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

/// A swarm that samples no tick for this long while an agent is lost has stalled (a lockstep
/// cannot step without every agent): the run ends, lost.
constexpr double kStallTimeout_s = 5.0;
/// Real time: an agent never heard holds the others back this long after the first step beyond 0
/// was heard (the swarm has begun to fly), then the run goes on without it (lost, "never heard").
/// While the swarm waits for its common start it only announces step 0, and nobody is late. A
/// lockstep always waits.
constexpr double kJoinTimeout_s = 5.0;
/// When the judge hears no agent at all, the silence may be its own: its host's link to the swarm
/// cut (a ground station off the LAN). It waits this long after it last heard any agent before it
/// ends the run lost; an agent heard again meanwhile rejoins the samples (its gap is a loss).
constexpr double kSwarmSilenceTimeout_s = 10.0;

/// The one end-step formula: the last control tick of a run of duration_s.
std::int64_t end_step(double duration_s, double control_hz);
/// Throws std::invalid_argument unless log_hz divides control_hz (the one check of it).
void check_log_rate(double control_hz, double log_hz);

/// The ticks a run samples.
class TickSchedule {
 public:
  TickSchedule(const Scenario& s, double duration_s, double log_hz);
  std::int64_t end() const { return end_; }
  std::int64_t log_every() const { return log_every_; }
  double control_hz() const { return hz_; }
  double time(std::int64_t k) const { return tick_time(k, hz_); }
  bool logged(std::int64_t k) const { return k >= 0 && k <= end_ && k % log_every_ == 0; }
  bool phase_end(std::int64_t k) const;
  bool needed(std::int64_t k) const { return logged(k) || phase_end(k); }
  /// The first needed tick at or after k (end() + 1 past the end).
  std::int64_t next(std::int64_t k) const;

 private:
  double hz_;
  std::int64_t end_, log_every_;
  std::vector<std::int64_t> phase_ends_;  // ascending, with end_
};

/// The exit statuses of bsw_simulate, bsw_monitor and run_square.sh (README, "Exit statuses"):
/// completed 0 (every phase passed) or 1 (one failed), lost 4, landed 5, interrupted 130.
int exit_status(const RunSummary& r);

/// Turns samples into the run folder's rows and the summary's phase results.
class RunRecorder {
 public:
  RunRecorder(const Scenario& s, const TickSchedule& ticks, const std::string& source, RunFolderWriter* writer);
  /// The sample of tick k. `present` (null: everyone) marks the agents in it. It is logged when
  /// the tick is, or when it is the run's last sample (`last`); the phases ending at k are
  /// judged on it, and the final entry when it is the last.
  void record(std::int64_t k, const std::vector<RigidBodyState>& x, const Quat& q_WD, const std::vector<bool>* present,
              bool last = false);
  /// Ends the run: the outcome, and the losses the tracker saw. Returns the summary.
  RunSummary& finish(Outcome outcome, double wall_time_s);

  RunSummary& summary() { return summary_; }
  bool recorded() const { return last_k_ >= 0; }
  std::int64_t last_tick() const { return last_k_; }
  double last_max_bearing() const { return max_bearing_; }
  double last_max_attitude() const { return max_attitude_; }

 private:
  const Scenario& s_;
  const TickSchedule& ticks_;
  RunFolderWriter* writer_;
  RunSummary summary_;
  std::vector<EdgeError> errors_;
  std::int64_t last_k_ = -1;
  double max_bearing_ = 0.0, max_attitude_ = 0.0;
};

/// The quadrotors' actuator samples as the monitor hears them (actuators.csv), gathered per logged
/// tick and handed out in tick order: a tick once every agent has sent its sample of it, or once
/// the recorder has sampled `patience` ticks beyond it (an agent lost, a best-effort sample
/// dropped: its row is left out), and every tick still held at the end. Ticks the schedule does
/// not log, the run's last tick (no command follows it) and ticks already handed out are ignored.
class ActuatorRows {
 public:
  ActuatorRows(const TickSchedule& ticks, size_t agents, std::int64_t patience);
  void add(size_t agent, std::int64_t k, const ActuatorSample& a);
  struct Row {
    std::int64_t k = 0;
    std::vector<std::optional<ActuatorSample>> a;  // by agent
  };
  /// Appends the ticks that are ready once the recorder has sampled tick `recorded`, in order.
  void take(std::int64_t recorded, std::vector<Row>* out);
  /// Appends every tick held before tick `end` (the recorder's last), in order.
  void take_all(std::int64_t end, std::vector<Row>* out);
  /// Whether every tick held before `end` is complete (the end can wait for the rest).
  bool complete_before(std::int64_t end) const;

 private:
  const TickSchedule& ticks_;
  size_t n_;
  std::int64_t patience_;
  std::map<std::int64_t, Row> rows_;
  std::int64_t next_ = 0;  // ticks before it were handed out
};

/// What the monitor hears of the swarm, and the policy that turns it into samples. DDS-free: the
/// monitor feeds it from its listeners (under its own lock) and polls it from its loop. Times are
/// seconds on the caller's steady clock.
class SwarmTracker {
 public:
  enum class Report { running, stopped, landed };
  SwarmTracker(const Scenario& s, const TickSchedule& ticks, bool lockstep);

  /// A reader that joins a running swarm late samples from tick k on (earlier ticks: not reached).
  void start_at(std::int64_t k) { next_ = std::max(next_, k); }

  void on_truth(size_t agent, std::int64_t k, const RigidBodyState& x, double now);
  /// A status sample: `final` is set by the agent's last one (stopped or landed at step k).
  void on_status(size_t agent, std::int64_t k, Report report, double now);
  /// A reference of the anchor leader, heard at `now`. A lockstep samples tick k once the
  /// reference of k has come, unless the references have stopped for kLivenessTimeout_s (the
  /// leader process is lost: the leader agents fly their last one to hover, reference.hpp
  /// decelerated); a sample then takes the last reference's Q_d.
  void on_reference(std::int64_t k, const Quat& q_WD, double now);
  /// The leader process is lost: its references were heard, and have stopped for
  /// kLivenessTimeout_s; in lockstep, moreover, a leader agent has got past the newest one (it
  /// waits for the leader process). A lockstep leader process sends nothing while it waits for its
  /// leader agents, as when they wait for a lost neighbour.
  bool reference_lost(double now) const;

  struct Sample {
    std::int64_t k = 0;
    std::vector<RigidBodyState> x;
    std::vector<bool> present;
    Quat q_WD = Quat::Identity();
    bool last = false;
  };
  /// Appends every sample that can be taken now, in tick order. Returns the run's outcome once it
  /// has ended (after its last sample), nothing while it goes on.
  std::optional<Outcome> poll(double now, std::vector<Sample>* out);
  /// Hands back samples that poll() gave and the caller is done with (cleared): later samples
  /// reuse their storage instead of allocating.
  void recycle(std::vector<Sample>* taken);
  /// Ends the run now (a signal, or the caller's timeout): the outcome it would have.
  Outcome stop_now() const { return any_absent_ ? Outcome::lost : Outcome::interrupted; }

  bool alive(size_t agent, double now) const;
  size_t alive_count(double now) const;
  const std::vector<AgentLoss>& losses() const { return losses_; }
  std::int64_t next_tick() const { return next_; }

 private:
  struct View {
    std::map<std::int64_t, RigidBodyState> truth;  // recent, by step
    std::int64_t newest = -1;      // newest truth step
    std::optional<std::int64_t> final_step;  // stopped or landed at this step
    bool landed = false;
    bool absent = false;           // absent from the last sample
    std::int64_t extra = -1;       // lockstep: the kept step that is not a sampled tick
  };
  template <class T> void keep(std::map<std::int64_t, T>& history, std::int64_t* extra, std::int64_t k, const T& value);
  /// The truth agent `v`'s state at tick k is taken from: in lockstep k's own; in real time the
  /// newest at or before k within link.max_age_periods, or else the oldest after k within as many
  /// periods (its samples around k lost on the way); nothing when there is none.
  std::optional<std::map<std::int64_t, RigidBodyState>::const_iterator> truth_for(const View& v, std::int64_t k) const;
  bool present_at(const View& v, std::int64_t k) const;
  /// Agent i's loss at tick k, with its edges.
  AgentLoss loss(size_t i, std::int64_t k, const char* why) const;
  std::int64_t reached(const View& v) const;
  void take(std::int64_t k, bool last, double now, std::vector<Sample>* out);

  const Scenario& s_;
  const TickSchedule& ticks_;
  bool lockstep_;
  std::vector<View> views_;
  Liveness live_;  // truth or status heard, per agent
  Liveness ref_live_{1};  // the anchor leader's references
  std::map<std::int64_t, Quat> q_WD_;
  std::int64_t newest_ref_ = -1;
  std::int64_t q_extra_ = -1;
  std::int64_t next_ = 0;            // the next tick to sample
  double last_progress_ = -1.0;
  double first_flying_ = -1.0;      // when a step beyond 0 was first heard
  double last_heard_ = -1.0;        // when any agent's truth or status was last heard
  bool any_absent_ = false;
  std::vector<AgentLoss> losses_;
  size_t keep_steps_;
  std::vector<Sample> spare_;  // recycle()'s
};

}  // namespace bsw

// One agent's loop: everything an agent decides at each control step, behind one object that the
// in-process simulator and the agent process (bsw_agent) both drive.
//
//   inputs                         AgentLoop                              outputs
//   neighbours' truth, broadcast -> runtime().link(n)  (link.hpp)        state, truth, measurements
//   the leader process's refs    -> reference()        (ReferenceLink)   health(), counters()
//   operator commands            -> command()          (LAND: the stop)  done(): the loop ends
//   the clock: lateness          -> on_late_start()    (missed deadlines, skipping to the grid)
//   rejoining                    -> jump_to()          (rejoin_step, left_behind)
//
// A driver, each step k: deliver what arrived (links, reference, commands), ask done(), then
// step(). The simulator delivers in memory; bsw_agent translates DDS samples at its edges and
// keeps only the transport, the clock and the process. Time inside is control steps, the grid
// t_k = k / control_hz (agent_runtime.hpp), so a rule decided here is the same in every clock.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "bsw/agent_runtime.hpp"
#include "bsw/reference.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

/// How an agent's loop is doing; its status and state samples carry it (the IDL's LoopHealth).
enum class LoopHealth {
  ok,        ///< every neighbour's data fresh this step (and, a leader, its reference)
  degraded,  ///< some neighbours missing: law (22) ran over the rest
  hold,      ///< a follower the remaining neighbours do not determine, in its safe hold; a leader
             ///< without a fresh reference, flying its last one decelerated to hover
  landed,    ///< at rest after a LAND; the loop has stopped
  stopped,   ///< the loop has stopped for another reason (the run's end, a signal)
};

/// The leader reference on its way from the leader process to one leader agent, and the one
/// stale rule for it (the project's; the paper assumes the reference is always there,
/// Assumption 2). A reference of step s is fresh at step k while k - s <= max_age_periods (the
/// neighbours' rule, link.hpp usable_at). Older, the leader agent flies the newest one decelerated
/// to hover from the moment it went stale (reference.hpp, decelerated): position, velocity and
/// acceleration go on continuously from the reference flown the step before. The scenario's
/// `link.reference_outages` lose every reference sent in their windows, in the simulator and in
/// the agent process alike.
class ReferenceLink {
 public:
  ReferenceLink(int max_age_periods, double control_hz, std::vector<Outage> outages = {});
  /// The reference of step `step` (on the receiver's grid) arrives; an older one than the newest
  /// held is ignored, and one an outage covers is lost.
  void deliver(std::int64_t step, const LeaderReference& r);
  struct Use {
    const LeaderReference* ref = nullptr;  ///< valid until the next deliver() or use()
    bool stale = false;                    ///< past the stale limit: decelerated
    std::int64_t age = 0;                  ///< steps since the newest reference was sent
  };
  /// What step k flies: nothing before the first reference. Not thread-safe (a stale reference
  /// is decelerated into the link's own copy).
  std::optional<Use> use(std::int64_t k) const;
  /// The step of the newest reference held (-1: none yet).
  std::int64_t newest() const { return step_; }

 private:
  int max_age_;
  double hz_;
  std::vector<Outage> outages_;
  std::int64_t step_ = -1;
  LeaderReference last_;
  mutable LeaderReference decelerated_;  // use()'s, when stale
};

/// What a loop counted over its run (bsw_agent prints them at its end).
struct LoopCounters {
  std::int64_t degraded = 0;         ///< steps flown without every neighbour (degraded or held)
  std::int64_t held = 0;             ///< of which the follower's safe hold
  std::int64_t reference_stale = 0;  ///< a leader's steps on a decelerated (or absent) reference
  std::int64_t missed = 0;           ///< steps started more than a period late, or skipped
  std::int64_t left_behind = 0;      ///< take-offs after the swarm flew on without this agent
};

class AgentLoop {
 public:
  /// Agent `index` of `s`, from `initial`, until step k_end (the run's last); after a LAND it
  /// keeps controlling land_settle_s before its loop stops.
  AgentLoop(const Scenario& s, int index, const RigidBodyState& initial, std::int64_t k_end,
            double land_settle_s = kLandSettle_s);

  AgentRuntime& runtime() { return rt_; }
  const AgentRuntime& runtime() const { return rt_; }
  Role role() const { return rt_.role(); }
  ReferenceLink& reference() { return ref_; }

  /// The step the loop is at (the next one step() flies).
  std::int64_t k() const { return k_; }
  /// The run's last step, or the stop after a LAND.
  std::int64_t stop_step() const { return stop_; }

  /// An operator command, effective from step `from` (the first step it applies to; negative:
  /// the step at hand). Agents act on LAND only (HOLD and RESUME act through the leader process's
  /// reference): the first LAND stops the loop land_settle_s after it took effect.
  void command(OperatorCommand c, std::int64_t from);
  /// Whether the loop has ended at step k(): applies the commands due first.
  bool done();
  bool landed() const { return landed_; }

  /// One control period, from t_k to t_{k+1}: the links' and the reference's data of step k, the
  /// controller, the airframe.
  void step();
  /// The health of the last step flown (what the next state sample says).
  LoopHealth health() const { return health_; }
  /// The final status: landed after a LAND, else stopped.
  LoopHealth final_health() const { return landed_ ? LoopHealth::landed : LoopHealth::stopped; }
  const LoopCounters& counters() const { return counters_; }

  /// Real time: step k() starts `late_s` after its instant on the grid. More than one period
  /// late is a missed deadline. kLivenessTimeout_s or more means this process did not run long
  /// enough for its neighbours to find it lost and fly on: rather than fly the missed steps in a
  /// burst on data that is gone, it skips them (each a missed deadline) and its airframe takes
  /// off again at rest where it is. Returns how many steps it skipped.
  std::int64_t on_late_start(double late_s);
  /// The loop goes on at step `k` (a replacement joining a running swarm, or one left behind).
  /// With `take_off_again`, the airframe takes off again at rest and level where it is
  /// (AgentRuntime::take_off_again: nothing flew it meanwhile) and it counts as left behind.
  void jump_to(std::int64_t k, bool take_off_again);

 private:
  AgentRuntime rt_;
  ReferenceLink ref_;
  double hz_;
  std::int64_t settle_steps_;
  std::int64_t k_ = 0;
  std::int64_t stop_;
  std::optional<std::int64_t> land_from_;  // a LAND received, effective from this step
  bool landed_ = false;
  LoopHealth health_ = LoopHealth::ok;
  LoopCounters counters_;
};

/// Lockstep rejoining, for a replacement (bsw_agent --rejoin) or a process left behind after a
/// stall: neighbours more than kRejoinBehind steps ahead of it have not waited for it.
constexpr std::int64_t kRejoinBehind = 64;
/// ... it then joins this far ahead of the newest step heard from them (at most 3/4 of the
/// neighbours' step window, sample_check.hpp): its readers take no history, so the newest step
/// heard is live, and its first data reaches them within milliseconds, while the lockstep goes
/// about a step a millisecond.
constexpr std::int64_t kRejoinAhead = 128;
/// Whether a loop at step k, whose neighbours' newest step heard is `newest`, was left behind.
inline bool left_behind(std::int64_t k, std::int64_t newest) { return newest > k + kRejoinBehind; }
/// The step a loop rejoins at, ahead of the newest step heard, within the run (k_end).
std::int64_t rejoin_step(std::int64_t newest, std::int64_t k_end, double control_hz);

}  // namespace bsw

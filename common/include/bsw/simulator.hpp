// The in-process simulator: every agent of a scenario in one process, deterministically, with
// exactly the data flow of the distributed system (see agent_runtime.hpp), the leader process's
// reference generator with the operator's commands, and the run policy of the monitor
// (run_policy.hpp).
#pragma once

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bsw/agent_loop.hpp"
#include "bsw/reference.hpp"
#include "bsw/run_folder.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

class Simulation {
 public:
  /// Every agent's loop runs to step k_end (default: the scenario's duration), or its stop after
  /// a LAND among `commands`.
  explicit Simulation(const Scenario& s, const std::vector<TimedCommand>& commands = {}, std::int64_t k_end = -1);
  /// Advances every agent by one control period (from tick k to k + 1).
  void step();
  std::int64_t tick() const { return k_; }
  double time() const { return tick_time(k_, s_.rates.control_hz); }
  /// True states of every agent at the current tick.
  const std::vector<RigidBodyState>& states() const { return x_; }
  /// The references of the current tick (what the leader process publishes for it).
  const ReferenceGenerator::Step& reference() const { return ref_; }
  /// The desired formation orientation q_WD at the current tick.
  Quat desired_orientation() const { return ref_.f.orientation(); }
  /// Whether every agent's loop has ended at the current tick (the run's end, or kLandSettle_s
  /// after a LAND took effect: AgentLoop::done).
  bool done();
  /// Whether the loops ended by a LAND.
  bool landed() const { return !agents_.empty() && agents_.front().landed(); }
  /// Per-edge errors at the current tick, against R_d of the current time.
  const std::vector<EdgeError>& errors();
  /// Agent i's runtime (its airframe, links, sensors and last step's inputs and output).
  const AgentRuntime& agent(size_t i) const { return agents_[i].runtime(); }
  /// Agent i's loop (its health and counters).
  const AgentLoop& loop(size_t i) const { return agents_[i]; }
  /// Every agent's actuator sample of the last step (quadrotor scenarios; empty otherwise).
  const std::vector<ActuatorSample>& actuators();

 private:
  const Scenario& s_;
  std::int64_t k_ = 0;
  ReferenceGenerator gen_;
  ReferenceGenerator::Step ref_;
  std::vector<AgentLoop> agents_;
  std::vector<RigidBodyState> x_;           // snapshot of truths at tick k
  std::vector<NeighborBroadcast> msgs_;     // broadcasts of tick k
  std::vector<Vec3> leader_offsets_;
  std::vector<EdgeError> errors_;
  std::vector<ActuatorSample> actuators_;
};

struct SimOptions {
  std::optional<std::string> out_dir;  ///< no run folder when empty
  std::optional<double> log_hz;        ///< overrides the scenario's
  std::optional<double> duration_s;    ///< overrides the scenario's (shorter or longer runs)
  std::vector<TimedCommand> commands;  ///< operator commands, as bsw_command gives them
  /// Called about every 1 % of the run with (t, max bearing error, max attitude error).
  std::function<void(double, double, double)> progress;
  /// When set and true, the run stops at the next control step: what was simulated is logged and
  /// summarised (phases not reached are reported as such), and its outcome is `interrupted`.
  const std::atomic<bool>* stop = nullptr;
};

/// Runs a scenario to its end (or its landing), logging and judging it by the run policy.
/// Returns the summary.
RunSummary simulate(const Scenario& s, const SimOptions& opt);

}  // namespace bsw

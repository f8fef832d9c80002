// The in-process simulator: every agent of a scenario in one process, deterministically, with
// exactly the data flow of the distributed system (see agent_runtime.hpp).
#pragma once

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bsw/agent_runtime.hpp"
#include "bsw/run_folder.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

class Simulation {
 public:
  explicit Simulation(const Scenario& s);
  /// Advances every agent by one control period (from tick k to k + 1).
  void step();
  std::int64_t tick() const { return k_; }
  double time() const { return tick_time(k_, s_.rates.control_hz); }
  /// True states of every agent at the current tick.
  const std::vector<RigidBodyState>& states() const { return x_; }
  const std::vector<AgentRuntime>& agents() const { return agents_; }
  /// The schedule's desired formation orientation q_WD at the current tick.
  Quat desired_orientation() const;
  /// Per-edge errors at the current tick, against R_d of the current time.
  const std::vector<EdgeError>& errors();

 private:
  const Scenario& s_;
  std::int64_t k_ = 0;
  std::vector<AgentRuntime> agents_;
  std::vector<RigidBodyState> x_;           // snapshot of truths at tick k
  std::vector<NeighborBroadcast> msgs_;     // broadcasts of tick k
  std::vector<std::vector<const RigidBodyState*>> nbr_truth_;
  std::vector<std::vector<const NeighborBroadcast*>> nbr_msg_;
  std::vector<Vec3> leader_offsets_;
  std::vector<EdgeError> errors_;
};

struct SimOptions {
  std::optional<std::string> out_dir;  ///< no run folder when empty
  std::optional<double> log_hz;        ///< overrides the scenario's
  std::optional<double> duration_s;    ///< overrides the scenario's (shorter or longer runs)
  /// Called about every 1 % of the run with (t, max bearing error, max attitude error).
  std::function<void(double, double, double)> progress;
  /// When set and true, the run stops at the next control step: what was simulated is logged and
  /// summarised (phases not reached are reported as such), and the summary says `interrupted`.
  const std::atomic<bool>* stop = nullptr;
};

/// Runs a scenario to its end, logging and evaluating the phase ends. Returns the summary.
RunSummary simulate(const Scenario& s, const SimOptions& opt);

}  // namespace bsw

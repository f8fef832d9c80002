// The run folder, a public interface (docs/run-folder.md): agents.csv, edges.csv,
// summary.json and a copy of the scenario. The in-process simulator and the DDS monitor both
// write it through this class. Numbers are written at full round-trip precision.
#pragma once

#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <mutex>
#include <string>
#include <utility>
#include <thread>
#include <vector>

#include "bsw/agent_runtime.hpp"
#include "bsw/bearing.hpp"
#include "bsw/sample_check.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

constexpr int kRunFolderFormatVersion = 9;  // 2: agents.csv gained position_error; 3: outcome, losses, edges_unjudged;
                                            // 4: summary.json's resolved_scenario (no reader needs scenario.yaml);
                                            // 5: rejected (the samples the judge refused, by cause),
                                            //    losses[].edges; 6: resolved_scenario.link.edges (links with faults of their own);
                                            // 7: resolved_scenario.quadrotor and .sensor, actuators.csv (quadrotor scenarios);
                                            // 8: resolved_scenario.schedule.path (null, or a circle or a figure eight);
                                            // 9: gains.formation.rotating_frame, gains.attitude.accel_feedforward,
                                            //    schedule.path's waypoints

/// max(a, b) that keeps NaN: a diverged error must never read as zero.
inline double max_keep_nan(double a, double b) { return (b > a || b != b) && a == a ? b : a; }

/// Appends the shortest decimal text that reads back as exactly v.
void append_number(std::string& out, double v);

struct PhaseResult {
  std::string name;
  double t_start = 0.0, t_end = 0.0;
  std::int64_t k_end = 0;  ///< the tick it is judged at
  /// Maxima over the edges judged (both agents present).
  double max_bearing_error_end = 0.0, max_attitude_error_end = 0.0;
  double threshold_bearing = 0.0, threshold_attitude = 0.0;
  int edges_unjudged = 0;  ///< edges with an agent absent at k_end: the phase cannot pass
  bool measured = false;   ///< false if the run stopped before k_end
  bool pass() const {
    return measured && edges_unjudged == 0 && max_bearing_error_end < threshold_bearing &&
           max_attitude_error_end < threshold_attitude;
  }
};

/// How a run ended (run_policy.hpp).
enum class Outcome {
  completed,    ///< it reached its last tick with every agent
  landed,       ///< a LAND ended it early; every agent came to rest and stopped
  lost,         ///< some agent was absent from some sample: fell silent, stopped early, never came
  interrupted,  ///< stopped by a signal, or the swarm made no progress
};
const char* to_string(Outcome o);

/// One agent's absence, as the run policy saw it.
struct AgentLoss {
  int agent_id = 0;
  std::int64_t k = 0;   ///< the first tick it was missing from
  double t = 0.0;       ///< that tick's time [s]
  std::string reason;   ///< "silent", "stopped early", "never heard"
  std::int64_t k_back = -1;  ///< the tick it was present again, -1: never
  std::vector<std::pair<int, int>> edges;  ///< the graph's edges it is on (ids, i < j): unjudged while it is missing
};

struct RunSummary {
  std::string source;  ///< "in-process" or "dds"
  std::vector<PhaseResult> phases;
  PhaseResult final;   ///< at the run's last sample, with the final thresholds
  double t_end = 0.0;
  double duration_s = 0.0;  ///< the run's planned duration (the scenario's unless overridden)
  double log_hz = 0.0;      ///< the run folder's sample rate (the scenario's unless overridden)
  double wall_time_s = 0.0;
  std::int64_t control_steps = 0;
  Outcome outcome = Outcome::completed;
  std::vector<AgentLoss> losses;
  /// Samples the run's judge received and refused (bsw/sample_check.hpp): the monitor's; an
  /// in-process run receives none.
  RejectCounts rejected;
  /// The run completed, and every phase it reached passed, and so did its end. A phase not
  /// reached (a run shortened by --duration, or ended early) is judged neither way:
  /// phases_reached() says how many were, and summary_table() prints it.
  bool pass() const;
  int phases_reached() const;
};

/// The per-phase table printed at the end of every run (simulator and monitor alike).
std::string summary_table(const RunSummary& r);

/// Phase results with thresholds and judging ticks filled in and nothing measured yet, for a run
/// of `duration_s` logged at `log_hz`.
RunSummary make_summary(const Scenario& s, const std::string& source, double duration_s, double log_hz);

/// Formatting and writing happen on a background thread, so that a long run's logging overlaps
/// its simulation; the output is the same, byte for byte, as if written inline.
class RunFolderWriter {
 public:
  /// Creates the folder (and parents), copies the scenario, opens the CSVs and writes headers.
  RunFolderWriter(const std::string& dir, const Scenario& s);
  ~RunFolderWriter();
  RunFolderWriter(const RunFolderWriter&) = delete;
  RunFolderWriter& operator=(const RunFolderWriter&) = delete;

  /// One logged sample: every agent's state and every edge's errors at time t, with q_WD the
  /// desired formation orientation at t (for the followers' targets). Rows of agents whose
  /// `present` flag is false are left out (a lost agent leaves a gap).
  void log(double t, const std::vector<RigidBodyState>& x, const Quat& q_WD, const std::vector<EdgeError>& errors,
           const std::vector<bool>* present = nullptr);
  /// The quadrotors' actuators at time t (actuators.csv, quadrotor scenarios only): each agent's
  /// command computed at t and held over the next control period, and its airframe's tilt at t.
  /// `a` is indexed by agent; a null entry (an agent whose sample never came) leaves a gap.
  /// Written by the caller's thread.
  void log_actuators(double t, const std::vector<const ActuatorSample*>& a);
  /// Has every sample logged so far written to the CSVs soon (by the background thread; this call
  /// does not wait for it). Between two calls the files keep whole rows in memory, up to 1 MiB
  /// each: a live run (the monitor, every 0.5 s) calls it so that its files lag behind the run by
  /// no more than that, for whoever reads them meanwhile and if the process is killed.
  void flush();
  /// Writes every queued sample, closes the CSVs and writes summary.json. Throws on I/O errors.
  void finish(const RunSummary& summary);
  const std::string& dir() const { return dir_; }

 private:
  struct Sample {
    double t = 0.0;
    Quat q_WD = Quat::Identity();
    std::vector<RigidBodyState> x;
    std::vector<EdgeError> errors;
    std::vector<bool> present;
  };
  using Batch = std::vector<Sample>;
  void format(const Sample& sample);
  void flush_if_large();
  void hand_over();
  void worker();
  void stop_worker();

  const Scenario& s_;
  TargetSolver targets_;          // followers' unique targets given the leaders (delta_i)
  std::vector<Vec3> target_buf_;  // worker thread only
  std::string dir_;
  std::FILE* agents_ = nullptr;
  std::FILE* edges_ = nullptr;
  std::FILE* actuators_ = nullptr;  // quadrotor scenarios only
  std::string abuf_, ebuf_, cbuf_;

  std::mutex mutex_;
  std::condition_variable cv_;
  size_t batch_size_ = 1;  // samples handed to the worker at once (fewer wake-ups)
  Batch pending_;          // filled by log() without locking
  std::deque<Batch> queue_;
  std::vector<Batch> spare_;  // recycled buffers
  bool closing_ = false;
  bool flush_requested_ = false;  // flush(): the worker writes its buffers once the queue is empty
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace bsw

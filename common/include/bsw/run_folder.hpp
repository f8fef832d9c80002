// The run folder, a public interface (README, "Run folder"): agents.csv, edges.csv,
// summary.json and a copy of the scenario. The in-process simulator and the DDS monitor both
// write it through this class. Numbers are written at full round-trip precision.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "bsw/agent_runtime.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

constexpr int kRunFolderFormatVersion = 1;

/// Appends the shortest decimal text that reads back as exactly v.
void append_number(std::string& out, double v);

struct PhaseResult {
  std::string name;
  double t_start = 0.0, t_end = 0.0;
  double max_bearing_error_end = 0.0, max_attitude_error_end = 0.0;
  double threshold_bearing = 0.0, threshold_attitude = 0.0;
  bool measured = false;  ///< false if the run stopped before t_end
  bool pass() const {
    return measured && max_bearing_error_end < threshold_bearing && max_attitude_error_end < threshold_attitude;
  }
};

struct RunSummary {
  std::string source;  ///< "in-process" or "dds"
  std::vector<PhaseResult> phases;
  PhaseResult final;   ///< at the run's end, with the final thresholds
  double t_end = 0.0;
  double wall_time_s = 0.0;
  std::int64_t control_steps = 0;
  /// Every phase that was reached passed, and so did the run's end.
  bool pass() const;
};

/// Phase results with thresholds filled in and nothing measured yet.
RunSummary make_summary(const Scenario& s, const std::string& source);
/// Records the maxima of `errors` at time t into every phase (and the final entry) ending at t.
void record_phase_ends(RunSummary& summary, double t, const std::vector<EdgeError>& errors, double tol);

class RunFolderWriter {
 public:
  /// Creates the folder (and parents), copies the scenario, opens the CSVs and writes headers.
  RunFolderWriter(const std::string& dir, const Scenario& s);
  ~RunFolderWriter();
  RunFolderWriter(const RunFolderWriter&) = delete;
  RunFolderWriter& operator=(const RunFolderWriter&) = delete;

  /// One logged sample: every agent's state and every edge's errors at time t.
  void log(double t, const std::vector<RigidBodyState>& x, const std::vector<EdgeError>& errors);
  /// Flushes the CSVs and writes summary.json.
  void finish(const RunSummary& summary);
  const std::string& dir() const { return dir_; }

 private:
  void flush_if_large();
  const Scenario& s_;
  std::string dir_;
  std::FILE* agents_ = nullptr;
  std::FILE* edges_ = nullptr;
  std::string abuf_, ebuf_;
};

}  // namespace bsw

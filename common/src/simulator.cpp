#include "bsw/simulator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace bsw {

Simulation::Simulation(const Scenario& s) : s_(s) {
  const std::vector<RigidBodyState> x0 = initial_states(s);
  const size_t n = s.agents.size();
  agents_.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    agents_.emplace_back(s, static_cast<int>(i), x0[i]);
    leader_offsets_.push_back(leader_offset_F(s, static_cast<int>(i)));
  }
  x_ = x0;
  msgs_.resize(n);
  nbr_truth_.resize(n);
  nbr_msg_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    for (const int j : agents_[i].neighbors()) {
      nbr_truth_[i].push_back(&x_[static_cast<size_t>(j)]);
      nbr_msg_[i].push_back(&msgs_[static_cast<size_t>(j)]);
    }
  }
}

void Simulation::step() {
  const size_t n = agents_.size();
  // Everything an agent publishes at tick k is fixed before anyone steps.
  for (size_t i = 0; i < n; ++i) msgs_[i] = agents_[i].broadcast();
  const FormationState f = evaluate(s_.schedule, time());
  for (size_t i = 0; i < n; ++i) {
    if (agents_[i].role() == Role::leader) {
      const LeaderReference ref = leader_reference(f, leader_offsets_[i]);
      agents_[i].step(nbr_truth_[i], nbr_msg_[i], &ref);
    } else {
      agents_[i].step(nbr_truth_[i], nbr_msg_[i], nullptr);
    }
  }
  for (size_t i = 0; i < n; ++i) x_[i] = agents_[i].truth();
  ++k_;
}

Quat Simulation::desired_orientation() const { return evaluate(s_.schedule, time()).orientation(); }

const std::vector<EdgeError>& Simulation::errors() {
  edge_errors(s_, x_, desired_orientation(), &errors_);
  return errors_;
}

RunSummary simulate(const Scenario& s, const SimOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  const double hz = s.rates.control_hz;
  const double duration = opt.duration_s.value_or(s.duration_s);
  const double log_hz = opt.log_hz.value_or(s.rates.log_hz);
  const double per_log = hz / log_hz;
  if (!(log_hz > 0.0) || std::abs(per_log - std::round(per_log)) > 1e-9 || per_log < 1.0) {
    throw std::invalid_argument("log rate " + std::to_string(log_hz) + " Hz must divide the control rate " + std::to_string(hz) + " Hz");
  }
  const std::int64_t log_every = std::llround(per_log);
  const std::int64_t k_end = std::llround(duration * hz);
  const std::int64_t progress_every = std::max<std::int64_t>(1, k_end / 100);
  // Ticks at which a phase ends: the summary's maxima are taken there exactly.
  RunSummary summary = make_summary(s, "in-process", duration, log_hz);
  std::vector<std::int64_t> end_ticks;
  for (const auto& p : summary.phases) end_ticks.push_back(std::llround(p.t_end * hz));
  end_ticks.push_back(k_end);

  std::optional<RunFolderWriter> writer;
  if (opt.out_dir) writer.emplace(*opt.out_dir, s);
  Simulation sim(s);
  for (std::int64_t k = 0;; ++k) {
    const bool log = k % log_every == 0;
    const bool end = std::find(end_ticks.begin(), end_ticks.end(), k) != end_ticks.end();
    const bool prog = opt.progress && (k % progress_every == 0 || k == k_end);
    if (log || end || prog) {
      const auto& err = sim.errors();
      if (log && writer) writer->log(sim.time(), sim.states(), sim.desired_orientation(), err);
      if (end) record_phase_ends(summary, sim.time(), err, 0.5 / hz);
      if (prog) {
        double mb = 0.0, ma = 0.0;
        for (const auto& e : err) mb = max_keep_nan(mb, e.bearing), ma = max_keep_nan(ma, e.attitude);
        opt.progress(sim.time(), mb, ma);
      }
    }
    if (k == k_end) break;
    if (opt.stop && opt.stop->load(std::memory_order_relaxed)) {
      // Log the last state reached, unless it was just logged.
      if (!log && writer) writer->log(sim.time(), sim.states(), sim.desired_orientation(), sim.errors());
      summary.interrupted = true;
      break;
    }
    sim.step();
  }
  summary.t_end = sim.time();
  summary.control_steps = sim.tick();
  summary.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (writer) writer->finish(summary);
  return summary;
}

}  // namespace bsw

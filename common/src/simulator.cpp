#include "bsw/simulator.hpp"

#include "bsw/run_policy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace bsw {

Simulation::Simulation(const Scenario& s, const std::vector<TimedCommand>& commands, std::int64_t k_end)
    : s_(s), gen_(s.schedule, s.rates.control_hz) {
  // The leader process takes the operator's commands for the references, every agent for its
  // loop's end (LAND), as they do over DDS.
  for (const TimedCommand& c : commands) gen_.command(c);
  ref_ = gen_.next(0);
  const std::vector<RigidBodyState> x0 = initial_states(s);
  const size_t n = s.agents.size();
  if (k_end < 0) k_end = end_step(s.duration_s, s.rates.control_hz);
  agents_.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    agents_.emplace_back(s, static_cast<int>(i), x0[i], k_end);
    for (const TimedCommand& c : commands) agents_.back().command(c.kind, c.step);
    leader_offsets_.push_back(leader_offset_F(s, static_cast<int>(i)));
  }
  x_ = x0;
  msgs_.resize(n);
}

// The links' deliveries are inlined (flatten): in-process they are a copy per edge and step.
#if defined(__GNUC__)
__attribute__((flatten))
#endif
void Simulation::step() {
  const size_t n = agents_.size();
  // Everything an agent publishes at tick k is fixed before anyone steps.
  for (size_t i = 0; i < n; ++i) msgs_[i] = agents_[i].runtime().broadcast();
  // Each agent's links carry its neighbours' step-k data, as DDS does between processes: x_ and
  // msgs_ stay unchanged until every agent has stepped, so a perfect link needs no copy of them.
  for (size_t i = 0; i < n; ++i) {
    AgentRuntime& rt = agents_[i].runtime();
    const auto& nb = rt.neighbors();
    for (size_t m = 0; m < nb.size(); ++m) {
      const auto j = static_cast<size_t>(nb[m]);
      rt.link(m).deliver_snapshot(k_, x_[j], msgs_[j]);
    }
  }
  // The leader process's step-k references, through each leader agent's reference link.
  for (size_t i = 0; i < n; ++i) {
    if (agents_[i].role() == Role::leader) agents_[i].reference().deliver(k_, ref_.leader(leader_offsets_[i]));
    agents_[i].step();
  }
  for (size_t i = 0; i < n; ++i) x_[i] = agents_[i].runtime().truth();
  ++k_;
  ref_ = gen_.next(k_);
}

bool Simulation::done() {
  bool all = true;
  for (AgentLoop& a : agents_) all = a.done() && all;  // every loop applies its commands due
  return all;
}

const std::vector<EdgeError>& Simulation::errors() {
  edge_errors(s_, x_, desired_orientation(), &errors_);
  return errors_;
}

const std::vector<ActuatorSample>& Simulation::actuators() {
  actuators_.clear();
  for (const AgentLoop& a : agents_) {
    if (const auto sample = a.runtime().actuators()) actuators_.push_back(*sample);
  }
  return actuators_;
}

namespace {

/// The in-process run judged as the monitor judges one over DDS: every sampled tick's truths and
/// reference go to the run policy's SwarmTracker (lockstep, on the simulated clock: the time of
/// the tick), the loops' end to it as each agent's final status, and what it samples is recorded.
/// The tracker decides which ticks are sampled and how the run ended: one rule for both.
class Judge {
 public:
  Judge(const Scenario& s, const TickSchedule& ticks, RunRecorder& rec) : s_(s), tracker_(s, ticks, true), rec_(rec) {}
  /// The swarm at tick k; `final`: the loops have ended there (landed or not).
  std::optional<Outcome> sample(std::int64_t k, const Simulation& sim, bool final) {
    const double now = tick_time(k, s_.rates.control_hz);
    for (size_t i = 0; i < s_.agents.size(); ++i) tracker_.on_truth(i, k, sim.states()[i], now);
    tracker_.on_reference(k, sim.desired_orientation(), now);
    if (final) {
      const auto report = sim.landed() ? SwarmTracker::Report::landed : SwarmTracker::Report::stopped;
      for (size_t i = 0; i < s_.agents.size(); ++i) tracker_.on_status(i, k, report, now);
    }
    const std::optional<Outcome> o = tracker_.poll(now, &todo_);
    for (const SwarmTracker::Sample& smp : todo_) rec_.record(smp.k, smp.x, smp.q_WD, &smp.present, smp.last);
    tracker_.recycle(&todo_);
    return o;
  }
  /// Stopped by the caller: the last sample is taken as it is, and the outcome is the tracker's
  /// for a run stopped now.
  Outcome stop(std::int64_t k, const Simulation& sim) {
    rec_.record(k, sim.states(), sim.desired_orientation(), nullptr, true);
    return tracker_.stop_now();
  }

 private:
  const Scenario& s_;
  SwarmTracker tracker_;
  RunRecorder& rec_;
  std::vector<SwarmTracker::Sample> todo_;
};

}  // namespace

RunSummary simulate(const Scenario& s, const SimOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  const TickSchedule ticks(s, opt.duration_s.value_or(s.duration_s), opt.log_hz.value_or(s.rates.log_hz));
  const std::int64_t k_end = ticks.end();
  const std::int64_t progress_every = std::max<std::int64_t>(1, k_end / 100);
  std::optional<RunFolderWriter> writer;
  if (opt.out_dir) writer.emplace(*opt.out_dir, s);
  RunRecorder rec(s, ticks, "in-process", writer ? &*writer : nullptr);
  Judge judge(s, ticks, rec);
  Simulation sim(s, opt.commands, k_end);
  std::optional<Outcome> outcome;
  const bool log_actuators = writer && s.dynamics == Dynamics::quadrotor;
  std::vector<const ActuatorSample*> rows;
  for (std::int64_t k = 0;; ++k) {
    // The loops end at the run's end, or kLandSettle_s after a LAND took effect (AgentLoop).
    const bool ended = sim.done();
    if (!ended && opt.stop && opt.stop->load(std::memory_order_relaxed)) {
      outcome = judge.stop(k, sim);
    } else if (ticks.needed(k) || ended) {
      outcome = judge.sample(k, sim, ended);
    }
    if (opt.progress && (k % progress_every == 0 || outcome)) opt.progress(sim.time(), rec.last_max_bearing(), rec.last_max_attitude());
    if (outcome) break;
    sim.step();
    // The command computed at t_k and held over the next period, beside the tilt at t_k.
    if (log_actuators && ticks.needed(k)) {
      rows.clear();
      for (const ActuatorSample& a : sim.actuators()) rows.push_back(&a);
      writer->log_actuators(tick_time(k, s.rates.control_hz), rows);
    }
  }
  RunSummary& summary = rec.finish(*outcome, std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
  if (writer) writer->finish(summary);
  return summary;
}

}  // namespace bsw

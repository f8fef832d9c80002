#include "bsw/agent_loop.hpp"

#include <algorithm>
#include <cmath>

#include "bsw/liveness.hpp"
#include "bsw/sample_check.hpp"

namespace bsw {

ReferenceLink::ReferenceLink(int max_age_periods, double control_hz, std::vector<Outage> outages)
    : max_age_(max_age_periods), hz_(control_hz), outages_(std::move(outages)) {}

void ReferenceLink::deliver(std::int64_t step, const LeaderReference& r) {
  if (step <= step_ && step_ >= 0) {
    if (step == step_) last_ = r;  // a repeat replaces
    return;
  }
  for (const Outage& o : outages_) {
    if (o.covers(step, hz_)) return;
  }
  step_ = step;
  last_ = r;
}

std::optional<ReferenceLink::Use> ReferenceLink::use(std::int64_t k) const {
  if (step_ < 0) return std::nullopt;
  Use u;
  u.age = std::max<std::int64_t>(0, k - step_);
  u.stale = u.age > max_age_;
  if (u.stale) {
    decelerated_ = decelerated(last_, static_cast<double>(u.age - max_age_) / hz_);
    u.ref = &decelerated_;
  } else {
    u.ref = &last_;
  }
  return u;
}

AgentLoop::AgentLoop(const Scenario& s, int index, const RigidBodyState& initial, std::int64_t k_end, double land_settle_s)
    : rt_(s, index, initial),
      ref_(s.link.max_age_periods, s.rates.control_hz, s.reference_outages),
      hz_(s.rates.control_hz),
      settle_steps_(std::llround(land_settle_s * s.rates.control_hz)),
      stop_(k_end) {}

void AgentLoop::command(OperatorCommand c, std::int64_t from) {
  if (c != OperatorCommand::land || land_from_) return;
  land_from_ = from < 0 ? k_ : from;
}

bool AgentLoop::done() {
  if (land_from_ && !landed_ && *land_from_ <= k_) {
    landed_ = true;
    stop_ = std::min(stop_, *land_from_ + settle_steps_);
  }
  return k_ >= stop_;
}

void AgentLoop::step() {
  bool stale = false;
  if (rt_.role() == Role::leader) {
    if (const auto u = ref_.use(k_)) {
      stale = u->stale;
      rt_.step(k_, u->ref);
    } else {
      // No reference yet (a replacement whose leader process is lost too): hold where the
      // airframe is, with its heading.
      LeaderReference r;
      r.p_W = rt_.truth().p_W;
      r.q_WD = heading_of(rt_.truth().q_WB);
      stale = true;
      rt_.step(k_, &r);
    }
  } else {
    rt_.step(k_, nullptr);
  }
  const StepStatus st = rt_.last_output().status;
  if (st != StepStatus::ok) ++counters_.degraded;
  if (st == StepStatus::hold) ++counters_.held;
  if (stale) ++counters_.reference_stale;
  // A leader flying its last reference to hover holds.
  health_ = stale || st == StepStatus::hold ? LoopHealth::hold : st == StepStatus::degraded ? LoopHealth::degraded : LoopHealth::ok;
  ++k_;
}

std::int64_t AgentLoop::on_late_start(double late_s) {
  const double period = 1.0 / hz_;
  if (late_s >= kLivenessTimeout_s) {
    const std::int64_t behind = static_cast<std::int64_t>(std::floor(late_s / period));
    const std::int64_t from = k_;
    jump_to(std::min(stop_, k_ + behind), true);
    counters_.missed += k_ - from;
    return k_ - from;
  }
  if (late_s > period) ++counters_.missed;
  return 0;
}

void AgentLoop::jump_to(std::int64_t k, bool take_off_again) {
  k_ = k;
  if (!take_off_again) return;
  rt_.take_off_again();
  ++counters_.left_behind;
}

std::int64_t rejoin_step(std::int64_t newest, std::int64_t k_end, double control_hz) {
  return std::min(k_end, newest + std::min(kRejoinAhead, step_window_half_width(control_hz) * 3 / 4));
}

}  // namespace bsw

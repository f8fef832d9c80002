#include "bsw/run_policy.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bsw/sensor.hpp"

namespace bsw {

std::int64_t end_step(double duration_s, double control_hz) { return std::llround(duration_s * control_hz); }

void check_log_rate(double control_hz, double log_hz) {
  const double per = control_hz / log_hz;
  if (!(log_hz > 0.0) || std::abs(per - std::round(per)) > 1e-9 || per < 1.0 - 1e-12) {
    throw std::invalid_argument("log rate " + std::to_string(log_hz) + " Hz must divide the control rate " +
                                std::to_string(control_hz) + " Hz");
  }
}

TickSchedule::TickSchedule(const Scenario& s, double duration_s, double log_hz)
    : hz_(s.rates.control_hz), end_(end_step(duration_s, s.rates.control_hz)) {
  check_log_rate(hz_, log_hz);
  log_every_ = std::llround(hz_ / log_hz);
  for (const Phase& ph : s.schedule.phases) phase_ends_.push_back(std::llround(ph.t_end * hz_));
  phase_ends_.push_back(end_);
  std::sort(phase_ends_.begin(), phase_ends_.end());
}

bool TickSchedule::phase_end(std::int64_t k) const { return std::binary_search(phase_ends_.begin(), phase_ends_.end(), k); }

std::int64_t TickSchedule::next(std::int64_t k) const {
  if (k > end_) return end_ + 1;
  k = std::max<std::int64_t>(k, 0);
  const std::int64_t l = ((k + log_every_ - 1) / log_every_) * log_every_;
  const auto e = std::lower_bound(phase_ends_.begin(), phase_ends_.end(), k);
  return std::min(l, e == phase_ends_.end() ? l : *e);  // end_ is a phase end: never past it
}

int exit_status(const RunSummary& r) {
  switch (r.outcome) {
    case Outcome::completed: return r.pass() ? 0 : 1;
    case Outcome::lost: return 4;
    case Outcome::landed: return 5;
    case Outcome::interrupted: return 130;
  }
  return 3;
}

// ---------------------------------------------------------------------------------------------

RunRecorder::RunRecorder(const Scenario& s, const TickSchedule& ticks, const std::string& source, RunFolderWriter* writer)
    : s_(s), ticks_(ticks), writer_(writer),
      summary_(make_summary(s, source, ticks.time(ticks.end()), ticks.control_hz() / static_cast<double>(ticks.log_every()))) {}

void RunRecorder::record(std::int64_t k, const std::vector<RigidBodyState>& x, const Quat& q_WD, const std::vector<bool>* present,
                         bool last) {
  const double t = ticks_.time(k);
  edge_errors(s_, x, q_WD, &errors_);
  const auto& edges = s_.graph.edges();
  double mb = 0.0, ma = 0.0;
  int unjudged = 0;
  for (size_t e = 0; e < errors_.size(); ++e) {
    if (present && (!(*present)[static_cast<size_t>(edges[e].i)] || !(*present)[static_cast<size_t>(edges[e].j)])) {
      ++unjudged;
      continue;
    }
    mb = max_keep_nan(mb, errors_[e].bearing);
    ma = max_keep_nan(ma, errors_[e].attitude);
  }
  max_bearing_ = mb;
  max_attitude_ = ma;
  if (writer_ && (ticks_.logged(k) || last)) writer_->log(t, x, q_WD, errors_, present);
  const auto judge = [&](PhaseResult& p) {
    p.max_bearing_error_end = mb;
    p.max_attitude_error_end = ma;
    p.edges_unjudged = unjudged;
    p.measured = true;
  };
  for (auto& p : summary_.phases) {
    if (p.k_end == k) judge(p);
  }
  if (k == summary_.final.k_end || last) {
    summary_.final.k_end = k;
    summary_.final.t_end = t;
    judge(summary_.final);
  }
  last_k_ = k;
  summary_.t_end = t;
  summary_.control_steps = k;
}

RunSummary& RunRecorder::finish(Outcome outcome, double wall_time_s) {
  summary_.outcome = outcome;
  summary_.wall_time_s = wall_time_s;
  if (!summary_.final.measured && recorded()) {
    // Ended before its last tick without a last sample (a stalled swarm): the final entry is
    // judged on the last sample taken.
    summary_.final.k_end = last_k_;
    summary_.final.t_end = summary_.t_end;
    summary_.final.max_bearing_error_end = max_bearing_;
    summary_.final.max_attitude_error_end = max_attitude_;
    summary_.final.measured = true;
  }
  return summary_;
}

// ---------------------------------------------------------------------------------------------

ActuatorRows::ActuatorRows(const TickSchedule& ticks, size_t agents, std::int64_t patience)
    : ticks_(ticks), n_(agents), patience_(patience) {}

void ActuatorRows::add(size_t agent, std::int64_t k, const ActuatorSample& a) {
  if (agent >= n_ || k < next_ || k >= ticks_.end() || !ticks_.needed(k)) return;
  Row& row = rows_[k];
  if (row.a.empty()) row.k = k, row.a.resize(n_);
  row.a[agent] = a;
}

void ActuatorRows::take(std::int64_t recorded, std::vector<Row>* out) {
  while (!rows_.empty()) {
    auto it = rows_.begin();
    const bool full = std::all_of(it->second.a.begin(), it->second.a.end(), [](const auto& a) { return a.has_value(); });
    if (!full && it->first + patience_ > recorded) return;
    next_ = it->first + 1;
    out->push_back(std::move(it->second));
    rows_.erase(it);
  }
}

void ActuatorRows::take_all(std::int64_t end, std::vector<Row>* out) {
  for (auto it = rows_.begin(); it != rows_.end() && it->first < end;) {
    next_ = it->first + 1;
    out->push_back(std::move(it->second));
    it = rows_.erase(it);
  }
}

bool ActuatorRows::complete_before(std::int64_t end) const {
  for (const auto& [k, row] : rows_) {
    if (k >= end) break;
    for (const auto& a : row.a) {
      if (!a) return false;
    }
  }
  return true;
}

SwarmTracker::SwarmTracker(const Scenario& s, const TickSchedule& ticks, bool lockstep)
    : s_(s), ticks_(ticks), lockstep_(lockstep), views_(s.agents.size()), live_(s.agents.size()),
      // Enough history to align agents whose steps are up to 10 s apart (real time, no common start).
      keep_steps_(static_cast<size_t>(std::max(64.0, 10.0 * s.rates.control_hz))) {}

void SwarmTracker::on_truth(size_t i, std::int64_t k, const RigidBodyState& x, double now) {
  View& v = views_[i];
  live_.heard(i, now);
  last_heard_ = std::max(last_heard_, now);
  if (k > 0 && first_flying_ < 0.0) first_flying_ = now;
  if (!lockstep_ && k < v.newest) {
    // Steps only go forward in one agent process: this is a restarted one.
    v.truth.clear();
    v.newest = -1;
    v.final_step.reset();
    v.landed = false;
  }
  if (k + s_.link.max_age_periods < next_ && !v.truth.empty()) return;  // too old to be sampled
  keep(v.truth, &v.extra, k, x);
  v.newest = std::max(v.newest, k);
}

template <class T> void SwarmTracker::keep(std::map<std::int64_t, T>& history, std::int64_t* extra, std::int64_t k, const T& value) {
  history[k] = value;
  if (lockstep_) {
    // Samples are exact ticks: keep the ticks the schedule samples, however far the agents run
    // ahead of this reader, and the newest step (an early end samples it).
    if (!ticks_.needed(k)) {
      if (*extra >= 0 && *extra != k && !ticks_.needed(*extra)) history.erase(*extra);
      *extra = k;
    }
    return;
  }
  while (history.size() > keep_steps_) history.erase(history.begin());
}

void SwarmTracker::on_status(size_t i, std::int64_t k, Report report, double now) {
  View& v = views_[i];
  live_.heard(i, now);
  last_heard_ = std::max(last_heard_, now);
  if (k > 0 && first_flying_ < 0.0) first_flying_ = now;
  if (report == Report::running) {
    if (v.final_step && k < *v.final_step) v.final_step.reset(), v.landed = false;  // restarted
    return;
  }
  v.final_step = k;
  v.landed = report == Report::landed;
}

void SwarmTracker::on_reference(std::int64_t k, const Quat& q_WD, double now) {
  ref_live_.heard(0, now);
  if (k + s_.link.max_age_periods < next_) return;
  keep(q_WD_, &q_extra_, k, q_WD);
  newest_ref_ = std::max(newest_ref_, k);
  while (q_WD_.size() > keep_steps_) q_WD_.erase(q_WD_.begin());
}

bool SwarmTracker::alive(size_t i, double now) const { return live_.alive(i, now); }

bool SwarmTracker::reference_lost(double now) const {
  if (!ref_live_.ever_heard(0) || ref_live_.alive(0, now)) return false;
  if (!lockstep_) return true;
  for (size_t i = 0; i < views_.size(); ++i) {
    if (s_.agents[i].role == Role::leader && views_[i].newest > newest_ref_) return true;
  }
  return false;
}

AgentLoss SwarmTracker::loss(size_t i, std::int64_t k, const char* why) const {
  AgentLoss l{s_.agents[i].id, k, ticks_.time(k), why, -1, {}};
  for (const auto& e : s_.graph.edges()) {
    if (static_cast<size_t>(e.i) == i || static_cast<size_t>(e.j) == i) {
      l.edges.emplace_back(s_.agents[static_cast<size_t>(e.i)].id, s_.agents[static_cast<size_t>(e.j)].id);
    }
  }
  return l;
}

size_t SwarmTracker::alive_count(double now) const {
  size_t n = 0;
  for (size_t i = 0; i < views_.size(); ++i) n += alive(i, now) && !views_[i].final_step ? 1 : 0;
  return n;
}

std::optional<std::map<std::int64_t, RigidBodyState>::const_iterator> SwarmTracker::truth_for(const View& v, std::int64_t k) const {
  if (v.final_step && *v.final_step < k) return std::nullopt;
  auto after = v.truth.upper_bound(k);
  if (after != v.truth.begin()) {
    auto before = std::prev(after);
    if (lockstep_) return before->first == k ? std::optional(before) : std::nullopt;
    if (usable_at(before->first, k, s_.link.max_age_periods)) return before;
  }
  // Real time: the samples of k and just before were lost on the way to this reader (a lossy
  // link), but one just after k came; the agent flew on, and its state at k is that one's, taken
  // back (the same rule of age, after k).
  if (!lockstep_ && after != v.truth.end() && after->first - k <= s_.link.max_age_periods) return after;
  return std::nullopt;
}

bool SwarmTracker::present_at(const View& v, std::int64_t k) const { return truth_for(v, k).has_value(); }

std::int64_t SwarmTracker::reached(const View& v) const {
  // Lockstep samples need the exact truth, which reliable delivery brings; in real time a final
  // status says how far an agent got even when its last best-effort truth was lost.
  if (lockstep_ || !v.final_step) return v.newest;
  return std::max(v.newest, *v.final_step);
}

void SwarmTracker::take(std::int64_t k, bool last, double now, std::vector<Sample>* out) {
  Sample& smp = out->emplace_back();
  if (!spare_.empty()) {  // storage of a sample handed back (recycle)
    smp = std::move(spare_.back());
    spare_.pop_back();
  }
  smp.k = k;
  smp.last = last;
  smp.x.resize(views_.size());
  smp.present.assign(views_.size(), false);
  const double h = 1.0 / s_.rates.control_hz;
  for (size_t i = 0; i < views_.size(); ++i) {
    View& v = views_[i];
    const bool landed_before = v.landed && v.final_step && *v.final_step < k;
    if (const auto found = truth_for(v, k)) {
      const auto it = *found;
      smp.x[i] = it->first == k ? it->second : extrapolate(it->second, static_cast<double>(k - it->first) * h);
      smp.present[i] = true;
      if (v.absent && !losses_.empty()) {
        for (auto l = losses_.rbegin(); l != losses_.rend(); ++l) {
          if (l->agent_id == s_.agents[i].id && l->k_back < 0) {
            l->k_back = k;
            break;
          }
        }
      }
      v.absent = false;
      v.truth.erase(v.truth.begin(), it);  // keep the one used, and anything newer
    } else if (!landed_before) {
      // A landed agent that has stopped is at rest, not lost; anyone else missing is.
      any_absent_ = true;
      if (!v.absent) {
        const char* why = !live_.ever_heard(i) ? "never heard" : (v.final_step && *v.final_step < k) ? "stopped early" : "silent";
        losses_.push_back(loss(i, k, why));
      }
      v.absent = true;
    }
  }
  auto r = q_WD_.upper_bound(k);
  if (r != q_WD_.begin()) {
    --r;
    smp.q_WD = r->second;
    q_WD_.erase(q_WD_.begin(), r);
  } else {
    smp.q_WD = evaluate(s_.schedule, ticks_.time(k)).orientation();
  }
  next_ = k + 1;
  last_progress_ = now;
}

void SwarmTracker::recycle(std::vector<Sample>* taken) {
  for (Sample& s : *taken) spare_.push_back(std::move(s));
  taken->clear();
}

std::optional<Outcome> SwarmTracker::poll(double now, std::vector<Sample>* out) {
  if (last_progress_ < 0.0) last_progress_ = now;
  // Time passes for the swarm's silence and for the stall rule only while this judge runs: a
  // longer gap between two polls is its own stall, and counts as kStatusPeriod_s.
  last_progress_ += live_.poll(now);
  ref_live_.poll(now);
  const size_t n = views_.size();
  for (;;) {
    const std::int64_t k = ticks_.next(next_);
    if (k > ticks_.end()) {
      bool landed = false;
      for (const View& v : views_) landed = landed || v.landed;
      return any_absent_ ? Outcome::lost : landed ? Outcome::landed : Outcome::completed;
    }
    bool heard_any = false, active = false, blocked = false, lost_now = false;
    bool any_landed = false;
    std::int64_t final_max = -1;
    for (size_t i = 0; i < n; ++i) {
      const View& v = views_[i];
      heard_any = heard_any || live_.ever_heard(i);
      if (v.final_step) {
        final_max = std::max(final_max, *v.final_step);
        any_landed = any_landed || v.landed;
        if (*v.final_step < k) continue;  // finished before k
      }
      if (!live_.ever_heard(i)) {
        // Never heard. A lockstep cannot start without it; in real time the others wait for it
        // kJoinTimeout_s after the first agent was heard beyond step 0 (a swarm waiting for its
        // common start announces step 0 and may wait long), then fly on without it.
        if (lockstep_ || first_flying_ < 0.0 || now - first_flying_ < kJoinTimeout_s) blocked = true;
        continue;
      }
      if (!alive(i, now)) {
        lost_now = lost_now || !v.final_step;
        continue;
      }
      active = true;
      if (reached(v) < k) blocked = true;
    }
    if (!heard_any) return std::nullopt;  // nobody has come yet
    if (!active) {
      // Every agent has finished or is silent. Silent ones may be behind a cut of this judge's
      // own link: it waits kSwarmSilenceTimeout_s from the last agent heard before it ends.
      bool silent = false;
      for (const View& v : views_) silent = silent || !v.final_step;
      if (silent && now - last_heard_ < kSwarmSilenceTimeout_s) return std::nullopt;
      // The run ends at its last sample, the newest final step if that is still to be taken.
      if (final_max >= next_ && final_max < k) {
        take(final_max, true, now, out);
        continue;  // judge the step after it: everyone finished
      }
      for (size_t i = 0; i < n; ++i) {
        const View& v = views_[i];
        if (!(v.final_step && v.landed) && (!v.final_step || *v.final_step < ticks_.end())) {
          if (!v.absent) losses_.push_back(loss(i, k, v.final_step ? "stopped early" : "silent"));
          any_absent_ = true;
        }
      }
      if (any_absent_) return Outcome::lost;
      return any_landed ? Outcome::landed : Outcome::completed;
    }
    if (lockstep_ && newest_ref_ < k && !reference_lost(now)) blocked = true;
    if (blocked) {
      if (lost_now && now - last_progress_ > kStallTimeout_s) {
        // A lockstep cannot step without every agent: the lost one stalled it.
        for (size_t i = 0; i < n; ++i) {
          const View& v = views_[i];
          if (!alive(i, now) && live_.ever_heard(i) && !v.final_step && !v.absent) {
            losses_.push_back(loss(i, k, "silent"));
          }
        }
        any_absent_ = true;
        return Outcome::lost;
      }
      return std::nullopt;
    }
    take(k, k == ticks_.end(), now, out);
  }
}

}  // namespace bsw

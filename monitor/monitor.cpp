// bsw_monitor: watches the swarm over DDS, shows a live status in the terminal, publishes a
// summary topic, and writes the same run folder as the in-process simulator. It only reads the
// swarm's topics: nothing it does reaches a controller.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bsw/agent_runtime.hpp"
#include "bsw/reference.hpp"
#include "bsw/run_folder.hpp"
#include "convert.hpp"
#include "dds.hpp"
#include "process.hpp"

namespace {

using namespace bsw;
using namespace bsw::dds;
using Clock = std::chrono::steady_clock;

struct Options : ProcessOptions {
  std::string out;
  double log_hz = 0.0;
  double timeout = 60.0;
  bool quiet = false;
};

struct AgentView {
  std::optional<v1::AgentStatus> status;
  Clock::time_point status_rx{}, truth_rx{};
  std::int64_t latest_step = -1;
  std::map<std::int64_t, RigidBodyState> recent;  // real time: the last truths, by step
  bool stopped = false;
};

class MonitorNode {
 public:
  MonitorNode(const Options& opt, const Scenario& s)
      : opt_(opt), s_(s), n_(s.agents.size()), lockstep_(opt.clock == "sim"),
        dds_(ParticipantOptions{opt.domain, opt.qos_file, "bsw_monitor"}) {
    const double hz = s.rates.control_hz;
    k_end_ = std::llround((opt.duration > 0 ? opt.duration : s.duration_s) * hz);
    const double log_hz = opt.log_hz > 0 ? opt.log_hz : s.rates.log_hz;
    log_every_ = std::max<std::int64_t>(1, std::llround(hz / log_hz));
    // Real time: 10 s of each agent's truths, enough to align agents started apart (without a
    // common start) by step.
    recent_steps_ = static_cast<size_t>(std::max(64.0, 10.0 * hz));
    summary_ = make_summary(s, "dds", tick_time(k_end_, hz), log_hz);
    for (const auto& p : summary_.phases) end_ticks_.insert(std::llround(p.t_end * hz));
    end_ticks_.insert(k_end_);
    views_.resize(n_);
    const std::string prof = lockstep_ ? "bsw.monitor.lockstep" : "bsw.monitor.realtime";
    for (size_t i = 0; i < n_; ++i) {
      const int id = s.agents[i].id;
      truth_r_.push_back(dds_.reader<v1::SimTruth>(truth_topic(id), prof, [this, i](const Reader<v1::SimTruth>& r) {
        std::lock_guard<std::mutex> lock(m_);
        r.take_each([&](const v1::SimTruth& t) { on_truth(i, t); });
        cv_.notify_all();
      }));
      status_r_.push_back(dds_.reader<v1::AgentStatus>(status_topic(id), "bsw.status", [this, i](const Reader<v1::AgentStatus>& r) {
        std::lock_guard<std::mutex> lock(m_);
        r.take_each([&](const v1::AgentStatus& st) {
          views_[i].status = st;
          views_[i].status_rx = Clock::now();
          if (st.health() == v1::HEALTH_STOPPED) views_[i].stopped = true;
        });
        cv_.notify_all();
      }));
    }
    const int anchor_id = s.agents[static_cast<size_t>(s.anchor)].id;
    ref_r_ = dds_.reader<v1::LeaderReference>(reference_topic(anchor_id), lockstep_ ? "bsw.monitor.lockstep" : "bsw.reference",
                                              [this](const Reader<v1::LeaderReference>& r) {
                                                std::lock_guard<std::mutex> lock(m_);
                                                r.take_each([&](const v1::LeaderReference& ref) { on_reference(ref); });
                                                cv_.notify_all();
                                              });
    summary_w_ = dds_.writer<v1::MonitorSummary>(summary_topic(), "bsw.command");
    if (!opt.out.empty()) writer_.emplace(opt.out, s);
  }

  int run() {
    const auto wall0 = Clock::now();
    spdlog::info("monitor: {} agents, {} edges, {} clock, run folder {}", n_, s_.graph.edges().size(), opt_.clock,
                 opt_.out.empty() ? "(none)" : opt_.out);
    const bool done = lockstep_ ? run_lockstep() : run_realtime();
    summary_.wall_time_s = std::chrono::duration<double>(Clock::now() - wall0).count();
    summary_.interrupted = !done;
    publish_summary();
    if (!opt_.quiet) std::fputc('\n', stderr);
    if (writer_) writer_->finish(summary_);
    std::fputs(summary_table(summary_).c_str(), stdout);
    if (writer_) std::printf("run folder: %s\n", opt_.out.c_str());
    std::fflush(stdout);
    if (!done) return shutdown_requested() ? 130 : 4;
    return summary_.pass() ? 0 : 1;
  }

 private:
  bool needed(std::int64_t k) const { return k <= k_end_ && (k % log_every_ == 0 || end_ticks_.count(k) > 0); }

  struct Pending {
    std::vector<std::optional<RigidBodyState>> x;
    size_t count = 0;
    std::optional<Quat> q_WD;
  };

  void on_truth(size_t i, const v1::SimTruth& t) {
    const auto k = static_cast<std::int64_t>(t.step());
    AgentView& v = views_[i];
    v.truth_rx = Clock::now();
    if (!lockstep_ && k < v.latest_step) {
      // Steps only go forward for one agent process: this is a restarted one.
      v.recent.clear();
      v.latest_step = -1;
      v.stopped = false;
    }
    v.latest_step = std::max(v.latest_step, k);
    if (!lockstep_) {
      remember(v.recent, k, from_truth(t));
    } else if (needed(k) && k >= next_tick_) {
      Pending& p = pending_[k];
      if (p.x.empty()) p.x.resize(n_);
      if (!p.x[i]) {
        p.x[i] = from_truth(t);
        ++p.count;
      }
    }
  }

  void on_reference(const v1::LeaderReference& r) {
    const auto k = static_cast<std::int64_t>(r.step());
    phase_ = r.phase_index();
    if (!lockstep_) {
      remember(recent_q_WD_, k, from_idl(r.attitude_WD()));
    } else if (needed(k) && k >= next_tick_) {
      Pending& p = pending_[k];
      if (p.x.empty()) p.x.resize(n_);
      p.q_WD = from_idl(r.attitude_WD());
    }
  }

  /// Real time: keeps the newest recent_steps_ entries of a history by step.
  template <class T> void remember(std::map<std::int64_t, T>& history, std::int64_t k, T value) const {
    history[k] = std::move(value);
    while (history.size() > recent_steps_) history.erase(history.begin());
  }

  /// Every agent stopped early (LAND): the run ends at the last sample logged.
  void end_at_last_sample() {
    if (!recorded_) return;
    summary_.final.t_end = t_;
    record_phase_ends(summary_, t_, judged_, 0.5 / s_.rates.control_hz);
  }

  /// Logs one sample and records the phase ends it closes.
  void record(double t, const std::vector<RigidBodyState>& x, const Quat& q_WD, const std::vector<bool>* present,
              bool log, bool end, std::int64_t steps) {
    edge_errors(s_, x, q_WD, &errors_);
    double mb = 0.0, ma = 0.0;
    for (size_t e = 0; e < errors_.size(); ++e) {
      const auto& ed = s_.graph.edges()[e];
      if (present && (!(*present)[static_cast<size_t>(ed.i)] || !(*present)[static_cast<size_t>(ed.j)])) continue;
      mb = max_keep_nan(mb, errors_[e].bearing);
      ma = max_keep_nan(ma, errors_[e].attitude);
    }
    max_bearing_ = mb;
    max_attitude_ = ma;
    t_ = t;
    recorded_ = true;
    if (log && writer_) writer_->log(t, x, q_WD, errors_, present);
    // An edge whose agent is missing cannot be judged: it makes a phase fail, not pass.
    judged_ = errors_;
    for (size_t e = 0; present && e < judged_.size(); ++e) {
      const auto& ed = s_.graph.edges()[e];
      if (!(*present)[static_cast<size_t>(ed.i)] || !(*present)[static_cast<size_t>(ed.j)]) {
        judged_[e].bearing = judged_[e].attitude = std::numeric_limits<double>::infinity();
      }
    }
    if (end) record_phase_ends(summary_, t, judged_, 0.5 / s_.rates.control_hz);
    summary_.t_end = t;
    summary_.control_steps = steps;
  }

  bool run_lockstep() {
    const double hz = s_.rates.control_hz;
    auto last_show = Clock::now(), last_progress = Clock::now();
    std::vector<RigidBodyState> x(n_);
    std::unique_lock<std::mutex> lock(m_);
    while (next_tick_ <= k_end_) {
      if (shutdown_requested()) return false;
      // Process complete ticks in order.
      bool progressed = false;
      while (!pending_.empty()) {
        auto it = pending_.begin();
        if (it->first != next_needed() || it->second.count < n_ || !it->second.q_WD) break;
        for (size_t i = 0; i < n_; ++i) x[i] = *it->second.x[i];
        const std::int64_t k = it->first;
        const Quat q = *it->second.q_WD;
        pending_.erase(it);
        record(tick_time(k, hz), x, q, nullptr, k % log_every_ == 0, end_ticks_.count(k) > 0, k);
        next_tick_ = k + 1;
        progressed = true;
      }
      if (progressed) last_progress = Clock::now();
      if (next_tick_ > k_end_) break;
      // Every agent stopped early (LAND): the run ends at the last complete sample. A stopped
      // agent says so on its status topic; silence on every truth topic says it too.
      const auto newest = newest_truth_rx();
      const bool silent = newest != Clock::time_point{} && Clock::now() - newest > std::chrono::seconds(3);
      if ((all_stopped() || silent) && Clock::now() - last_progress > std::chrono::milliseconds(500)) {
        end_at_last_sample();
        return true;
      }
      if (Clock::now() - last_show > std::chrono::milliseconds(500)) {
        lock.unlock();
        show();
        publish_summary();
        lock.lock();
        last_show = Clock::now();
      }
      if (Clock::now() - last_progress > std::chrono::duration<double>(opt_.timeout)) {
        spdlog::error("monitor: no progress for {} s at step {}", opt_.timeout, next_needed());
        return false;
      }
      cv_.wait_for(lock, std::chrono::milliseconds(100));
    }
    return true;
  }

  /// When the newest truth sample of any agent arrived. Call with m_ held.
  Clock::time_point newest_truth_rx() const {
    Clock::time_point newest{};
    for (const auto& v : views_) newest = std::max(newest, v.truth_rx);
    return newest;
  }

  bool all_stopped() const {
    for (const auto& v : views_) {
      if (!v.stopped) return false;
    }
    return true;
  }

  std::int64_t next_needed() const {
    std::int64_t k = next_tick_;
    const std::int64_t l = ((k + log_every_ - 1) / log_every_) * log_every_;
    const auto e = end_ticks_.lower_bound(k);
    return std::min(l, e == end_ticks_.end() ? l : *e);
  }

  /// Real time: the monitor takes snapshots at steps, not at wall-clock instants. Agents started
  /// together (--start-at) run step k at the same instant, so a step is the swarm's common time;
  /// sampling each agent's newest truth instead would mix steps (a neighbour one period ahead
  /// reads as a bearing error of speed / (rate x spacing)). A tick is processed once every agent
  /// still flying and heard within the last second has reached it (one that stopped early, or
  /// fell silent, no longer holds the others back); an agent's truth at the tick, or its newest
  /// one up to kStaleSteps before, extrapolated to it, stands for it, and an agent with none is
  /// absent from the sample (a gap in agents.csv; its edges fail the phase).
  bool run_realtime() {
    const double hz = s_.rates.control_hz;
    auto last_show = Clock::now(), last_progress = Clock::now();
    if (opt_.start_at > 0.0) {
      // A monitor started late logs from the current step: what came before is "not reached".
      const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
      next_tick_ = join_common_start("monitor", steady_at(opt_.start_at), period).k;
    }
    struct Sample {
      std::int64_t k;
      std::vector<RigidBodyState> x;
      std::vector<bool> present;
      Quat q_WD;
    };
    std::vector<Sample> todo;
    while (next_tick_ <= k_end_) {
      if (shutdown_requested()) return false;
      bool all_stopped = true, any_alive = false;
      {
        // Under the lock only what the listeners share; the samples are recorded after it, so
        // that writing never holds up a DDS listener thread.
        std::lock_guard<std::mutex> lock(m_);
        std::int64_t ready = std::numeric_limits<std::int64_t>::max(), stopped_at = -1;
        // Lost: not heard for a second while others were. Relative to the newest arrival, so
        // that the monitor's own stalls (its threads are not real-time) lose nobody.
        const auto newest = newest_truth_rx();
        for (const auto& v : views_) {
          const bool alive = v.truth_rx != Clock::time_point{} && newest - v.truth_rx < std::chrono::seconds(1);
          if (v.stopped) {
            stopped_at = std::max(stopped_at, v.latest_step);  // an early stop leaves a gap
          } else if (alive) {
            ready = std::min(ready, v.latest_step);
            any_alive = true;
          }
          all_stopped = all_stopped && v.stopped;
        }
        if (!any_alive) ready = all_stopped ? stopped_at : -1;
        for (std::int64_t k = next_needed(); k <= std::min(ready, k_end_); k = next_needed()) {
          Sample& smp = todo.emplace_back(Sample{k, std::vector<RigidBodyState>(n_), std::vector<bool>(n_), Quat::Identity()});
          snapshot(k, &smp.x, &smp.present);
          smp.q_WD = q_WD_at(k);
          next_tick_ = k + 1;
        }
      }
      for (const Sample& smp : todo) {
        record(tick_time(smp.k, hz), smp.x, smp.q_WD, &smp.present, smp.k % log_every_ == 0, end_ticks_.count(smp.k) > 0, smp.k);
        last_progress = Clock::now();
      }
      todo.clear();
      if (next_needed() > k_end_) break;
      if (all_stopped && recorded_ && Clock::now() - last_progress > std::chrono::milliseconds(500)) {
        end_at_last_sample();
        return true;
      }
      // A silent swarm (every agent crashed, or the network is down) ends the run, interrupted.
      if (Clock::now() - last_progress > std::chrono::duration<double>(opt_.timeout)) {
        spdlog::error("monitor: no agent reached step {} within {} s", next_needed(), opt_.timeout);
        return false;
      }
      if (Clock::now() - last_show > std::chrono::milliseconds(500)) {
        show();
        publish_summary();
        last_show = Clock::now();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
  }

  /// Every agent's truth at step k (see run_realtime). Call with m_ held.
  void snapshot(std::int64_t k, std::vector<RigidBodyState>* x, std::vector<bool>* present) const {
    const double h = 1.0 / s_.rates.control_hz;
    for (size_t i = 0; i < n_; ++i) {
      const auto& recent = views_[i].recent;
      auto it = recent.upper_bound(k);
      (*present)[i] = it != recent.begin() && std::prev(it)->first >= k - kStaleSteps;
      if ((*present)[i]) {
        --it;
        (*x)[i] = it->first == k ? it->second : extrapolate(it->second, static_cast<double>(k - it->first) * h);
      }
    }
  }

  /// The leader process's desired orientation at step k (or the schedule's). Call with m_ held.
  Quat q_WD_at(std::int64_t k) const {
    auto it = recent_q_WD_.upper_bound(k);
    if (it != recent_q_WD_.begin()) return std::prev(it)->second;
    return evaluate(s_.schedule, tick_time(k, s_.rates.control_hz)).orientation();
  }

  void show() {
    if (opt_.quiet) return;
    std::string rates;
    size_t alive = 0;
    {
      std::lock_guard<std::mutex> lock(m_);
      for (const auto& v : views_) {
        const bool up = v.truth_rx != Clock::time_point{} && Clock::now() - v.truth_rx < std::chrono::seconds(2) && !v.stopped;
        alive += up ? 1 : 0;
        if (rates.size() < 60) rates += (rates.empty() ? "" : " ") + (v.status ? std::to_string(std::lround(v.status->loop_rate_hz())) : std::string("-"));
      }
    }
    const auto& ph = s_.schedule.phases[std::min<size_t>(phase_, s_.schedule.phases.size() - 1)];
    const bool tty = isatty(fileno(stderr)) != 0;
    std::fprintf(stderr, "%st=%8.2f s  alive %zu/%zu  loop Hz [%s]  max bearing %.2e  max attitude %.2e  phase %s%s",
                 tty ? "\r" : "", t_, alive, n_, rates.c_str(), max_bearing_, max_attitude_, ph.name.c_str(), tty ? "   " : "\n");
  }

  void publish_summary() {
    v1::MonitorSummary& m = summary_msg_;
    m.step(static_cast<std::uint64_t>(std::max<std::int64_t>(0, summary_.control_steps)));
    m.stamp_s(t_);
    m.agents_expected(static_cast<std::uint32_t>(n_));
    std::uint32_t alive = 0;
    {
      std::lock_guard<std::mutex> lock(m_);
      for (const auto& v : views_) alive += v.truth_rx != Clock::time_point{} && Clock::now() - v.truth_rx < std::chrono::seconds(2) ? 1 : 0;
    }
    m.agents_alive(alive);
    m.max_bearing_error(max_bearing_);
    m.max_attitude_error(max_attitude_);
    m.phase_index(phase_);
    m.formation_ok(summary_.pass());
    summary_w_.write(m);
  }

  Options opt_;
  const Scenario& s_;
  size_t n_;
  bool lockstep_;
  std::vector<Reader<v1::SimTruth>> truth_r_;
  std::vector<Reader<v1::AgentStatus>> status_r_;
  Reader<v1::LeaderReference> ref_r_;
  Writer<v1::MonitorSummary> summary_w_;
  std::optional<RunFolderWriter> writer_;
  RunSummary summary_;
  v1::MonitorSummary summary_msg_;
  std::int64_t k_end_ = 0, log_every_ = 1, next_tick_ = 0;
  std::set<std::int64_t> end_ticks_;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<AgentView> views_;
  std::map<std::int64_t, Pending> pending_;
  std::uint32_t phase_ = 0;
  std::vector<EdgeError> errors_;
  std::vector<EdgeError> judged_;  // errors_ with the edges of absent agents at +infinity
  double max_bearing_ = 0.0, max_attitude_ = 0.0, t_ = 0.0;  // of the last sample logged
  bool recorded_ = false;
  std::map<std::int64_t, Quat> recent_q_WD_;  // real time: the anchor leader's references, by step
  size_t recent_steps_ = 0;  // real time: history per agent, in steps
  static constexpr std::int64_t kStaleSteps = 5;
  // Last member: destroyed first, so that no DDS listener thread outlives the state it uses.
  Participant dds_;
};

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  CLI::App app{"The monitor: subscribes to the swarm, shows a live status, publishes a summary topic and writes the run folder (agents.csv, edges.csv, summary.json, scenario.yaml). It never influences the control."};
  add_process_options(app, opt, "sim: log every agent at exactly the logged steps; real: log each logged step once every live agent has reached it",
                      "Expected run length [s] instead of the scenario's duration");
  app.add_option("--out", opt.out, "Run folder to write (created if missing); none when omitted");
  app.add_option("--log-hz", opt.log_hz, "Logging rate [Hz] (default: the scenario's)")->check(CLI::PositiveNumber);
  app.add_option("--timeout", opt.timeout, "Give up after this long without progress [s]")->check(CLI::PositiveNumber);
  app.add_flag("--quiet,-q", opt.quiet, "No live status line");
  CLI11_PARSE(app, argc, argv);
  bsw::Scenario s;
  if (!start_process(opt, &s)) return 2;
  if (const double per = s.rates.control_hz / opt.log_hz; opt.log_hz > 0 && (std::abs(per - std::round(per)) > 1e-9 || per < 1.0)) {
    std::fprintf(stderr, "error: --log-hz %g must divide the control rate %g Hz\n", opt.log_hz, s.rates.control_hz);
    return 2;
  }
  return run_guarded("monitor", [&] { return MonitorNode(opt, s).run(); });
}

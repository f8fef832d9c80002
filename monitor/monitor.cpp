// bsw_monitor: watches the swarm over DDS, shows a live status in the terminal, publishes a
// summary topic, and writes the same run folder as the in-process simulator. It only reads the
// swarm's topics: nothing it does reaches a controller. It collects data; which agents are
// present in a sample, when a sample can be taken and how the run ends are the core's run policy
// (bsw::SwarmTracker, bsw::RunRecorder), the same rules as the in-process simulator's.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bsw/agent_runtime.hpp"
#include "bsw/reference.hpp"
#include "bsw/run_folder.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/sample_check.hpp"
#include "bsw/realtime.hpp"
#include "dds/convert.hpp"
#include "dds/node.hpp"

namespace {

using namespace bsw;
using namespace bsw::dds;
using Clock = std::chrono::steady_clock;

struct Options : NodeOptions {
  std::string out;
  double log_hz = 0.0;
  double timeout = 60.0;
  bool quiet = false;
};

/// Real time: more than this fraction of an agent's control deadlines missed is an overload.
constexpr double kOverloaded = 0.01;

SwarmTracker::Report to_report(v1::LoopHealth h) {
  return h == v1::HEALTH_STOPPED ? SwarmTracker::Report::stopped
         : h == v1::HEALTH_LANDED ? SwarmTracker::Report::landed
                                  : SwarmTracker::Report::running;
}

class MonitorNode {
 public:
  MonitorNode(const Options& opt, const Scenario& s)
      : opt_(opt), s_(s), n_(s.agents.size()), lockstep_(opt.timing() == Timing::lockstep),
        ticks_(s, opt.duration > 0 ? opt.duration : s.duration_s, opt.log_hz > 0 ? opt.log_hz : s.rates.log_hz),
        tracker_(s, ticks_, lockstep_), loop_rate_(n_, -1.0),
        dds_(std::make_unique<Participant>(opt.participant("bsw_monitor"))) {
    if (!opt.out.empty()) writer_.emplace(opt.out, s);
    recorder_.emplace(s, ticks_, "dds", writer_ ? &*writer_ : nullptr);
    // A quadrotor's actuators.csv: a tick waits for every agent's sample up to 1 s of steps.
    if (writer_ && s.dynamics == Dynamics::quadrotor) actuator_rows_.emplace(ticks_, n_, std::llround(s.rates.control_hz));
    created_ = Clock::now();
    open_endpoints();
  }

  int run() {
    const auto wall0 = Clock::now();
    spdlog::info("monitor: {} agents, {} edges, {} clock, run folder {}", n_, s_.graph.edges().size(), opt_.clock,
                 opt_.out.empty() ? "(none)" : opt_.out);
    if (!lockstep_ && opt_.start_at > 0.0) {
      // A monitor started late samples from the current step: what came before is "not reached".
      const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / s_.rates.control_hz));
      const auto t_start = steady_at(opt_.start_at);
      while (!shutdown_requested() && Clock::now() < t_start - std::chrono::milliseconds(100)) {
        note_discovery();  // the common start may be seconds away
        if (Clock::now() + std::chrono::duration<double>(kReopenLead_s) < t_start) mend_silent_pair();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      const std::int64_t k0 = join_common_start("monitor", t_start, period).k;
      {
        std::lock_guard<std::mutex> lock(m_);
        tracker_.start_at(k0);
      }
      if (const std::string missing = undiscovered(); !missing.empty()) {
        spdlog::warn("monitor: at the common start, {:.2f} s after its participant's creation, discovery has not matched the "
                     "truth writer of agent(s) {}: each is missing from the run until it does",
                     std::chrono::duration<double>(Clock::now() - created_).count(), missing);
      }
    }
    const Outcome outcome = collect();
    if (outcome != Outcome::interrupted) await_final_status();
    if (actuator_rows_ && recorder_->recorded()) {
      {
        std::lock_guard<std::mutex> lock(m_);
        actuator_rows_->take_all(recorder_->last_tick(), &actuators_todo_);
      }
      log_actuators();
    }
    RunSummary& summary = recorder_->finish(outcome, std::chrono::duration<double>(Clock::now() - wall0).count());
    {
      std::lock_guard<std::mutex> lock(m_);
      summary.losses = tracker_.losses();
      summary.rejected = gate_.rejected();
    }
    publish_summary();
    if (!opt_.quiet) std::fputc('\n', stderr);
    if (writer_) writer_->finish(summary);
    std::fputs(summary_table(summary).c_str(), stdout);
    if (!lockstep_) report_deadlines();
    if (writer_) std::printf("run folder: %s\n", opt_.out.c_str());
    if (write_failures_ > 0) std::printf("summary topic: %llu failed writes\n", static_cast<unsigned long long>(write_failures_));
    {
      std::lock_guard<std::mutex> lock(m_);
      std::printf("rejected %s\n", gate_.rejected().describe().c_str());  // samples the check refused (sample_check.hpp)
    }
    std::fflush(stdout);
    return exit_status(summary);
  }

 private:
  /// The monitor's readers and its summary writer on its participant dds_ (made anew by
  /// mend_silent_pair()). The listeners feed the tracker, which outlives the participant.
  void open_endpoints() {
    opened_ = Clock::now();
    truth_r_.clear();
    status_r_.clear();
    actuators_r_.clear();
    for (size_t i = 0; i < n_; ++i) {
      const int id = s_.agents[i].id;
      truth_r_.push_back(dds_->reader<Topic::truth>(id, [this, i, id](const Reader<v1::SimTruth>& r) {
        const double now = steady_s();
        std::lock_guard<std::mutex> lock(m_);
        r.take_each([&](const v1::SimTruth& t) {
          const RigidBodyState x = from_truth(t);
          if (!gate_.accept(Topic::truth, id, header(t.agent_id(), t.step(), t.stamp_s(), id, newest_truth_[i]), check_value(x))) return;
          newest_truth_[i] = std::max(newest_truth_[i], static_cast<std::int64_t>(t.step()));
          tracker_.on_truth(i, static_cast<std::int64_t>(t.step()), x, now);
        });
      }, Endpoint::monitor));
      status_r_.push_back(dds_->reader<Topic::status>(id, [this, i, id](const Reader<v1::AgentStatus>& r) {
        const double now = steady_s();
        std::lock_guard<std::mutex> lock(m_);
        r.take_each([&](const v1::AgentStatus& st) {
          if (!gate_.accept(Topic::status, id, header(st.agent_id(), st.step(), st.stamp_s(), id, newest_status_[i]), check_status(st))) return;
          newest_status_[i] = std::max(newest_status_[i], static_cast<std::int64_t>(st.step()));
          tracker_.on_status(i, static_cast<std::int64_t>(st.step()), to_report(st.health()), now);
          loop_rate_[i] = st.loop_rate_hz();
          missed_[i] = std::max(missed_[i], st.missed_deadlines());
          status_step_[i] = std::max(status_step_[i], st.step());
          if (st.health() == v1::HEALTH_STOPPED || st.health() == v1::HEALTH_LANDED) final_seen_[i] = true;
        });
      }));
      if (!actuator_rows_) continue;
      actuators_r_.push_back(dds_->reader<Topic::actuators>(id, [this, i, id](const Reader<v1::ActuatorReport>& r) {
        std::lock_guard<std::mutex> lock(m_);
        r.take_each([&](const v1::ActuatorReport& a) {
          const ActuatorSample sample = from_actuators(a);
          if (!gate_.accept(Topic::actuators, id, header(a.agent_id(), a.step(), a.stamp_s(), id, newest_actuators_[i]), check_value(sample))) return;
          newest_actuators_[i] = std::max(newest_actuators_[i], static_cast<std::int64_t>(a.step()));
          actuator_rows_->add(i, static_cast<std::int64_t>(a.step()), sample);
        });
      }, Endpoint::monitor));
    }
    const int anchor_id = s_.agents[static_cast<size_t>(s_.anchor)].id;
    ref_r_ = dds_->reader<Topic::reference>(anchor_id, [this, anchor_id](const Reader<v1::LeaderReference>& r) {
      std::lock_guard<std::mutex> lock(m_);
      r.take_each([&](const v1::LeaderReference& ref) {
        if (!gate_.accept(Topic::reference, anchor_id, header(ref.leader_id(), ref.step(), ref.stamp_s(), anchor_id, newest_ref_),
                    check_value(from_reference(ref), ref.scale()))) {
          return;
        }
        newest_ref_ = std::max(newest_ref_, static_cast<std::int64_t>(ref.step()));
        tracker_.on_reference(static_cast<std::int64_t>(ref.step()), from_idl(ref.attitude_WD()), steady_s());
        phase_ = ref.phase_index();
      });
    }, Endpoint::monitor);
    summary_w_ = dds_->writer<Topic::summary>(kSwarmWide);
  }

  /// DDS-Security, before the first sample: an agent whose participant has been known for long
  /// with neither its truth nor its status writer matched is a silent pair (participant.hpp,
  /// silent_pair_to_mend; the monitor's rank comes after every agent's), which the monitor mends
  /// by making its participant anew (at most kMaxReopen times; the agents mend their pairs with
  /// each other and with the leader process). Returns whether it did. Call without m_ held.
  bool mend_silent_pair() {
    if (opt_.secure.empty() || reopened_ >= kMaxReopen) return false;
    watched_.clear();
    for (size_t i = 0; i < n_; ++i) {
      const std::string name = "bsw_agent_" + std::to_string(s_.agents[i].id);
      watched_.push_back({"agent " + std::to_string(s_.agents[i].id), dds_->peers_named(name),
                          truth_r_[i].matched() + status_r_[i].matched() > 0});
    }
    double waited = 0.0;
    const WatchedPeer* w = silent_pair_to_mend(watched_, static_cast<int>(n_), opened_, Clock::now(), &waited);
    if (w == nullptr) return false;
    ++reopened_;
    spdlog::warn("monitor: {}'s participant has been known for {:.2f} s and none of its writers matched the monitor's readers (a "
                 "DDS-Security handshake that never completed: a Fast DDS 2.9 defect); making the monitor's participant anew ({} "
                 "of at most {})",
                 w->what, waited, reopened_, kMaxReopen);
    dds_.reset();
    dds_ = std::make_unique<Participant>(opt_.participant("bsw_monitor"));
    open_endpoints();
    return true;
  }

  /// The header check of a sample (an agent's truth or status, the leader process's reference) on
  /// a stream whose newest accepted step is `newest` (gate_). In lockstep a process that replaced
  /// a lost one (bsw_agent --rejoin, bsw_leader --restart) comes back far ahead of its stream's
  /// newest step, since the swarm flew on without it: a step outside that window is accepted when
  /// it lies in the window of the median of every agent's newest truth step (so that one
  /// stranger's well-formed sample far ahead cannot move the window of everyone). Call with m_ held.
  std::optional<Reject> header(std::uint64_t sender, std::uint64_t step, double stamp, int owner, std::int64_t newest) {
    std::optional<Reject> r = gate_.header(sender, step, stamp, owner, newest);
    if (r != Reject::step_outside_window || !lockstep_ || newest < 0) return r;
    median_buf_.clear();
    for (const std::int64_t k : newest_truth_) {
      if (k >= 0) median_buf_.push_back(k);
    }
    if (median_buf_.empty()) return r;
    const auto mid = median_buf_.begin() + static_cast<std::ptrdiff_t>(median_buf_.size() / 2);
    std::nth_element(median_buf_.begin(), mid, median_buf_.end());
    return gate_.header(sender, step, stamp, owner, *mid);
  }

  /// Feeds the tracker's samples to the recorder until the run policy ends the run, a signal
  /// interrupts it, or nothing happens for --timeout.
  Outcome collect() {
    auto last_show = Clock::now(), last_progress = Clock::now();
    std::vector<SwarmTracker::Sample> todo;
    std::int64_t taken = -1;
    for (;;) {
      std::optional<Outcome> ended;
      {
        // Under the lock only what the listeners share; the samples are recorded after it, so
        // that writing never holds up a DDS listener thread.
        std::lock_guard<std::mutex> lock(m_);
        if (shutdown_requested()) return Outcome::interrupted;
        ended = tracker_.poll(steady_s(), &todo);
        // (References that reached the run's last step have simply ended.)
        const bool ref_lost = tracker_.reference_lost(steady_s()) && newest_ref_ < ticks_.end();
        if (ref_lost != reference_lost_) {
          reference_lost_ = ref_lost;
          if (ref_lost) {
            spdlog::warn("monitor: no reference for {:.0f} s (the newest of step {}): the leader process is lost; the leader "
                         "agents decelerate to hover on their last one",
                         kLivenessTimeout_s, newest_ref_);
          } else {
            spdlog::info("monitor: references again (step {})", newest_ref_);
          }
        }
      }
      for (const auto& smp : todo) {
        recorder_->record(smp.k, smp.x, smp.q_WD, &smp.present, smp.last);
        taken = smp.k;
        last_progress = Clock::now();
      }
      todo.clear();
      if (actuator_rows_ && taken >= 0) {
        {
          std::lock_guard<std::mutex> lock(m_);
          actuator_rows_->take(taken, &actuators_todo_);
        }
        log_actuators();
      }
      if (ended) return *ended;
      note_discovery();
      if (lockstep_ && taken < 0) mend_silent_pair();  // a lockstep's first sample waits for every agent
      if (Clock::now() - last_progress > std::chrono::duration<double>(opt_.timeout)) {
        std::lock_guard<std::mutex> lock(m_);
        spdlog::error("monitor: no sample for {} s (next tick {}, last {})", opt_.timeout, tracker_.next_tick(), taken);
        return tracker_.stop_now();
      }
      if (Clock::now() - last_show > std::chrono::milliseconds(500)) {
        show();
        publish_summary();
        if (writer_) writer_->flush();  // what was recorded is in the CSVs within 0.5 s
        last_show = Clock::now();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(lockstep_ ? 5 : 10));
    }
  }

  /// The agents whose truth writer has not matched this monitor's reader yet, as "2 5".
  std::string undiscovered() const {
    std::string ids;
    for (size_t i = 0; i < n_; ++i) {
      if (truth_r_[i].matched() == 0) ids += (ids.empty() ? "" : " ") + std::to_string(s_.agents[i].id);
    }
    return ids;
  }

  /// Logs, once, how long discovery took: from the participant's creation until every agent's
  /// truth writer had matched (bench_lan.sh and the lossy LAN read it).
  void note_discovery() {
    if (discovered_ || !undiscovered().empty()) return;
    discovered_ = true;
    spdlog::info("monitor: every agent's truth writer matched: discovery took {:.3f} s from the participant's creation",
                 std::chrono::duration<double>(Clock::now() - created_).count());
  }

  /// The run has ended on the agents' last truth; their final status (how many steps each flew,
  /// how many deadlines it missed) comes just after it. Waits for it from every agent alive,
  /// 1 s at most, so that the counts at the end are the whole run's.
  void await_final_status() {
    const auto t0 = Clock::now();
    while (!shutdown_requested() && Clock::now() - t0 < std::chrono::seconds(1)) {
      {
        std::lock_guard<std::mutex> lock(m_);
        bool all = true;
        for (size_t i = 0; i < n_; ++i) all = all && (final_seen_[i] || !tracker_.alive(i, steady_s()));
        // ... and every agent's actuators of the ticks logged (quadrotor scenarios).
        if (actuator_rows_ && recorder_->recorded()) all = all && actuator_rows_->complete_before(recorder_->last_tick());
        if (all) return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  /// Writes the actuator rows taken (actuators_todo_) to actuators.csv, in tick order.
  void log_actuators() {
    for (const ActuatorRows::Row& row : actuators_todo_) {
      actuator_ptrs_.assign(n_, nullptr);
      for (size_t i = 0; i < n_; ++i) {
        if (row.a[i]) actuator_ptrs_[i] = &*row.a[i];
      }
      writer_->log_actuators(ticks_.time(row.k), actuator_ptrs_);
    }
    actuators_todo_.clear();
  }

  /// Real time: the agents' missed control deadlines over the run, from their status, and a clear
  /// warning when more than kOverloaded of them were missed: the machine did not hold the
  /// control rate.
  void report_deadlines() {
    std::uint64_t missed = 0, steps = 0;
    double worst = 0.0;
    int worst_id = 0;
    {
      std::lock_guard<std::mutex> lock(m_);
      for (size_t i = 0; i < n_; ++i) {
        missed += missed_[i];
        steps += status_step_[i];
        const double f = status_step_[i] > 0 ? static_cast<double>(missed_[i]) / static_cast<double>(status_step_[i]) : 0.0;
        if (f > worst) worst = f, worst_id = s_.agents[i].id;
      }
    }
    const double fraction = steps > 0 ? static_cast<double>(missed) / static_cast<double>(steps) : 0.0;
    std::printf("missed deadlines %llu of %llu agent steps (%.2f %%)\n", static_cast<unsigned long long>(missed),
                static_cast<unsigned long long>(steps), 100.0 * fraction);
    if (worst > kOverloaded) {
      std::printf("WARNING: OVERLOADED: agent %d missed %.1f %% of its %.0f Hz deadlines (more than %.0f %%): this machine did "
                  "not hold the control rate for these processes, and the errors above are worse for it. Lower "
                  "rates.control_hz, run fewer processes per host, or use --rt-priority (SCHED_FIFO; README, \"Clocks\")\n",
                  worst_id, 100.0 * worst, s_.rates.control_hz, 100.0 * kOverloaded);
    }
  }

  void show() {
    if (opt_.quiet) return;
    std::string rates;
    size_t alive = 0;
    std::uint32_t phase = 0;
    double worst = 0.0;  // the largest fraction of deadlines an agent missed so far (real time)
    {
      std::lock_guard<std::mutex> lock(m_);
      alive = tracker_.alive_count(steady_s());
      phase = phase_;
      for (size_t i = 0; i < n_; ++i) {
        if (status_step_[i] > 0) worst = std::max(worst, static_cast<double>(missed_[i]) / static_cast<double>(status_step_[i]));
      }
      for (size_t i = 0; i < n_ && rates.size() < 60; ++i) {
        rates += (rates.empty() ? "" : " ") + (loop_rate_[i] >= 0 ? std::to_string(std::lround(loop_rate_[i])) : std::string("-"));
      }
    }
    const auto& ph = s_.schedule.phases[std::min<size_t>(phase, s_.schedule.phases.size() - 1)];
    const bool tty = isatty(fileno(stderr)) != 0;
    const double t = recorder_->recorded() ? ticks_.time(recorder_->last_tick()) : 0.0;
    const std::string overload = worst > kOverloaded ? fmt::format("  OVERLOADED: {:.1f} % deadlines missed", 100.0 * worst) : "";
    std::fprintf(stderr, "%st=%8.2f s  alive %zu/%zu  loop Hz [%s]  max bearing %.2e  max attitude %.2e  phase %s%s%s",
                 tty ? "\r" : "", t, alive, n_, rates.c_str(), recorder_->last_max_bearing(), recorder_->last_max_attitude(),
                 ph.name.c_str(), overload.c_str(), tty ? "   " : "\n");
  }

  void publish_summary() {
    v1::MonitorSummary& m = summary_msg_;
    const std::int64_t k = std::max<std::int64_t>(0, recorder_->last_tick());
    m.step(static_cast<std::uint64_t>(k));
    m.stamp_s(ticks_.time(k));
    m.agents_expected(static_cast<std::uint32_t>(n_));
    {
      std::lock_guard<std::mutex> lock(m_);
      m.agents_alive(static_cast<std::uint32_t>(tracker_.alive_count(steady_s())));
      m.phase_index(phase_);
    }
    m.max_bearing_error(recorder_->last_max_bearing());
    m.max_attitude_error(recorder_->last_max_attitude());
    m.formation_ok(recorder_->summary().pass());
    if (!summary_w_.write(m)) ++write_failures_;
  }

  Options opt_;
  const Scenario& s_;
  size_t n_;
  bool lockstep_;
  TickSchedule ticks_;
  std::mutex m_;          // guards tracker_, loop_rate_, phase_, gate_, newest_* (shared with the listeners)
  // The header check's window is around the newest step accepted on the sample's own stream
  // (newest_*; -1: none yet, any step of the run): the monitor never gates anyone, so agents may
  // be far ahead of its sampling, and every honest stream comes in order, step after step. In
  // real time it is the common grid's (bsw/sample_check.hpp).
  SampleGate gate_{"monitor", opt_, s_};
  std::vector<std::int64_t> newest_truth_ = std::vector<std::int64_t>(n_, -1);  // newest accepted step per agent
  std::vector<std::int64_t> newest_status_ = std::vector<std::int64_t>(n_, -1);
  std::vector<std::int64_t> newest_actuators_ = std::vector<std::int64_t>(n_, -1);
  std::int64_t newest_ref_ = -1;
  std::vector<std::int64_t> median_buf_;  // header()'s
  SwarmTracker tracker_;
  std::vector<double> loop_rate_;
  std::vector<std::uint64_t> missed_ = std::vector<std::uint64_t>(n_, 0);       // from each agent's status
  std::vector<std::uint64_t> status_step_ = std::vector<std::uint64_t>(n_, 0);
  std::vector<bool> final_seen_ = std::vector<bool>(n_, false);                 // its stopped or landed status
  std::uint32_t phase_ = 0;
  bool reference_lost_ = false;  // collect()'s: the warning said
  Clock::time_point created_;    // when the participant and its endpoints were made
  bool discovered_ = false;      // note_discovery() has logged
  std::optional<RunFolderWriter> writer_;
  std::optional<RunRecorder> recorder_;  // the monitor's thread only
  std::optional<ActuatorRows> actuator_rows_;  // quadrotor scenarios with a run folder; under m_
  std::vector<ActuatorRows::Row> actuators_todo_;  // the monitor's thread only
  std::vector<const ActuatorSample*> actuator_ptrs_;
  std::uint64_t write_failures_ = 0;
  v1::MonitorSummary summary_msg_;
  std::vector<Reader<v1::SimTruth>> truth_r_;
  std::vector<Reader<v1::AgentStatus>> status_r_;
  std::vector<Reader<v1::ActuatorReport>> actuators_r_;
  Reader<v1::LeaderReference> ref_r_;
  Writer<v1::MonitorSummary> summary_w_;
  Clock::time_point opened_;     // when the participant in use was made
  int reopened_ = 0;             // participants made anew (mend_silent_pair)
  std::vector<WatchedPeer> watched_;  // mend_silent_pair()'s
  // Last member: destroyed first, so that no DDS listener thread outlives the state it uses.
  std::unique_ptr<Participant> dds_;
};

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  CLI::App app{"The monitor: subscribes to the swarm, shows a live status, publishes a summary topic and writes the run folder (agents.csv, edges.csv, summary.json, scenario.yaml). It never influences the control."};
  add_node_options(app, opt, "sim: log every agent at exactly the logged steps; real: log each logged step once every live agent has reached it",
                      "Expected run length [s] instead of the scenario's duration");
  app.add_option("--out", opt.out, "Run folder to write (created if missing); none when omitted");
  app.add_option("--log-hz", opt.log_hz, "Logging rate [Hz] (default: the scenario's)")->check(CLI::PositiveNumber);
  app.add_option("--timeout", opt.timeout, "Give up after this long without progress [s]")->check(CLI::PositiveNumber);
  app.add_flag("--quiet,-q", opt.quiet, "No live status line");
  BSW_CLI_PARSE(app, argc, argv);
  opt.identity = kMonitorIdentity;
  bsw::Scenario s;
  if (!start_node(opt, &s)) return kExitRefused;
  if (opt.log_hz > 0) {
    try {
      bsw::check_log_rate(s.rates.control_hz, opt.log_hz);
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "error: --log-hz: %s\n", e.what());
      return kExitRefused;
    }
  }
  return run_guarded("monitor", [&] { return MonitorNode(opt, s).run(); });
}

// bsw_leader: issues the scenario's time-varying references (velocity, orientation, scale) to
// the leader agents, one topic per leader, and applies the operator's HOLD / RESUME / LAND to
// the schedule. Followers never see these topics.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <limits>
#include <set>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bsw/agent_runtime.hpp"
#include "bsw/airframe_record.hpp"
#include "bsw/reference.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/sample_check.hpp"
#include "bsw/realtime.hpp"
#include "dds/convert.hpp"
#include "dds/node.hpp"

namespace {

using namespace bsw;
using namespace bsw::dds;
using Clock = std::chrono::steady_clock;

/// --restart, lockstep: how far ahead of the leader agents' newest step a restarted leader
/// process starts (inside their step window; they reach it a fraction of a second later).
constexpr std::int64_t kRestartAhead = 128;

struct Options : NodeOptions {
  int window = 4;
  std::string schedule_file;               ///< the schedule record (bsw/reference.hpp), kept while running
  std::optional<ScheduleRecord> restart;   ///< --restart: the record to continue from
};

/// A restarted leader process (--restart) does not take the first free participant id: that is
/// the dead one's, and the leader agents, which still held its shared-memory ports, did not match
/// the restarted one (dds.leader_restarted, 1 run in 2). Ids 60-79: the first one nobody left.
ParticipantOptions participant_options(const Options& opt) {
  ParticipantOptions p = opt.participant("bsw_leader");
  if (opt.restart) p.participant_id = unpinned_participant_id(opt.domain, 60, 79);
  return p;
}

class LeaderNode {
 public:
  LeaderNode(const Options& opt, const Scenario& s)
      : opt_(opt), s_(s), lockstep_(opt.timing() == Timing::lockstep), dds_(participant_options(opt)) {
    for (size_t i = 0; i < s.agents.size(); ++i) {
      if (s.agents[i].role != Role::leader) continue;
      const int id = s.agents[i].id;
      leaders_.push_back({id, leader_offset_F(s, static_cast<int>(i)),
                          dds_.writer<Topic::reference>(id)});
      progress_.push_back(-1);
    }
    agents_ = PeerWatch(leaders_.size(), lockstep_);
    // The leader agents' own states tell how far they got (sim clock) and when they stop; their
    // status, that they are alive while they wait (a lockstep waiting for a lost neighbour).
    // A restarted process (--restart) takes none of their history: its newest step is live.
    const bool history = !opt.restart;
    for (size_t k = 0; k < leaders_.size(); ++k) {
      const int id = leaders_[k].id;
      status_r_.push_back(dds_.reader<Topic::status>(id, [this, k, id](const Reader<v1::AgentStatus>& r) {
        std::lock_guard<std::mutex> lock(m_);
        r.take_each([&](const v1::AgentStatus& st) {
          if (gate_.accept(Topic::status, id, header(st.agent_id(), st.step(), st.stamp_s(), id), check_status(st)) &&
              st.health() != v1::HEALTH_STOPPED) {
            agents_.heard(k, steady_s());
          }
        });
      }));
      state_r_.push_back(dds_.reader<Topic::state>(id,
                                                     [this, k, id](const Reader<v1::AgentState>& r) {
                                                       std::lock_guard<std::mutex> lock(m_);
                                                       r.take_each([&](const v1::AgentState& st) {
                                                         if (!gate_.accept(Topic::state, id, header(st.agent_id(), st.step(), st.stamp_s(), id),
                                                                     check_state(st, from_state(st)))) {
                                                           return;
                                                         }
                                                         const auto step = static_cast<std::int64_t>(st.step());
                                                         progress_[k] = std::max(progress_[k], step);
                                                         // Stopped at the run's end, or landed: finished. Stopped before: lost.
                                                         const bool ended = st.health() == v1::HEALTH_LANDED || step >= gate_.k_end();
                                                         const bool early = st.health() == v1::HEALTH_STOPPED && !ended;
                                                         if (st.health() == v1::HEALTH_STOPPED) stopped_.insert(k);
                                                         agents_.status(k, early, ended && st.health() != v1::HEALTH_OK);
                                                         if (!early) agents_.heard(k, steady_s());
                                                       });
                                                       cv_.notify_all();
                                                     },
                                                     Endpoint::reader, history));
    }
    cmd_r_ = dds_.reader<Topic::command>(kSwarmWide, [this](const Reader<v1::SwarmCommand>& r) {
      std::lock_guard<std::mutex> lock(m_);
      r.take_each([&](const v1::SwarmCommand& c) {
        if (gate_.accept(Topic::command, kSwarmWide, std::nullopt, check_command(c))) pending_.push_back(c);
      });
    });
  }

  int run() {
    const int rc = fly();
    std::lock_guard<std::mutex> lock(m_);
    std::printf("rejected %s\n", gate_.rejected().describe().c_str());  // samples the check refused (sample_check.hpp)
    std::fflush(stdout);
    return rc;
  }

 private:
  int fly() {
    const double hz = s_.rates.control_hz;
    const std::int64_t k_end = gate_.k_end();
    spdlog::info("leader process: {} leader agents, {} clock, {} steps at {} Hz", leaders_.size(), opt_.clock, k_end, hz);
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
    auto next = Clock::now();
    std::int64_t k0 = 0;
    std::optional<LoopScheduling> scheduling;  // this function's life: normal again before the teardown
    if (opt_.restart) {
      const auto k = restart_step(period, &next);
      if (!k) return shutdown_requested() ? 130 : kExitRefused;
      k0 = *k;
      if (!lockstep_) scheduling.emplace(opt_.rt_priority, "leader process");
    } else if (!lockstep_) {
      const bool common_start = opt_.start_at > 0.0;
      const auto t_start = common_start ? steady_at(opt_.start_at) : Clock::time_point{};
      wait_for_leaders(common_start ? t_start : Clock::now() + std::chrono::seconds(30));
      scheduling.emplace(opt_.rt_priority, "leader process");
      if (common_start) {
        // Step 0's references ahead of the start, so that the leaders have them at their step 0.
        publish(ReferenceGenerator(s_.schedule, hz).next(0));
        const GridStart g = join_common_start("leader process", t_start, period);
        k0 = g.k;
        next = g.at;
      }
    }
    // A restart continues the schedule from its record, held (or landed) until the operator
    // resumes it, where the leader agents' decelerated references came to rest
    // (restart_schedule_step; README, "A lost leader process").
    const auto& rec = opt_.restart;
    ReferenceGenerator gen(s_.schedule, hz, rec ? restart_schedule_step(*rec, hz) : k0);
    if (rec) gen.command({rec->landed ? OperatorCommand::land : OperatorCommand::hold, k0});
    auto next_record = Clock::now();
    for (std::int64_t k = k0; k <= k_end; ++k) {
      k_now_.store(k, std::memory_order_relaxed);
      if (lockstep_) {
        if (const auto rc = await_leader_agents(k)) return *rc;
      } else {
        if (shutdown_requested()) return 130;
        sleep_until(next);
        next += period;
        if (k % 64 == 0) {
          std::lock_guard<std::mutex> lock(m_);
          watch_leader_agents(k);
        }
      }
      // A command taken is in the record at once: a restart must not take it a second time.
      const bool took = take_commands(gen);
      publish(gen.next(k));
      if (!opt_.schedule_file.empty() && (took || Clock::now() >= next_record)) {
        keep_record(ScheduleRecord{k, gen.schedule_step(), gen.held(), gen.landed_at() >= 0, newest_command_seq_});
        next_record = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kScheduleRecordPeriod_s));
      }
    }
    linger(k_end);
    return shutdown_requested() ? 130 : 0;
  }

  /// Waits (bounded) until the leader agents are done with the last reference, and lets reliable
  /// readers take it before the writers go away.
  void linger(std::int64_t k_end) {
    const auto t0 = Clock::now();
    while (!shutdown_requested() && Clock::now() - t0 < std::chrono::seconds(lockstep_ ? 30 : 2)) {
      {
        std::lock_guard<std::mutex> lock(m_);
        if (stopped_.size() == leaders_.size() || slowest() >= k_end) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (auto& l : leaders_) l.writer.flush(2.0);
  }

  /// Lockstep: stays at most `window` steps ahead of the slowest leader agent that is not lost.
  /// An exit status when the process is to stop instead (a signal, or every leader agent stopped).
  std::optional<int> await_leader_agents(std::int64_t k) {
    std::unique_lock<std::mutex> lock(m_);
    watch_leader_agents(k);
    while (slowest() < k - opt_.window) {
      if (shutdown_requested()) return 130;
      if (stopped_.size() == leaders_.size()) return 0;
      cv_.wait_for(lock, std::chrono::milliseconds(50));
      watch_leader_agents(k);
    }
    return std::nullopt;
  }

  /// --restart: waits (30 s at most) until every leader agent's state has been heard, and a little
  /// longer, then returns the step to start at: in lockstep kRestartAhead beyond the newest step
  /// heard, in real time the common grid's step (`next`: when it starts). Nothing when no leader
  /// agent was heard: there is no swarm in flight to restart for.
  std::optional<std::int64_t> restart_step(Clock::duration period, Clock::time_point* next) {
    k_now_.store(-1, std::memory_order_relaxed);  // every step of the run is in the window meanwhile
    const auto t0 = Clock::now();
    std::optional<Clock::time_point> all_heard;
    std::int64_t newest = -1;
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(m_);
        newest = *std::max_element(progress_.begin(), progress_.end());
        if (!all_heard && *std::min_element(progress_.begin(), progress_.end()) >= 0) all_heard = Clock::now();
      }
      const auto now = Clock::now();
      if (all_heard && now - *all_heard > std::chrono::milliseconds(300)) break;
      if (shutdown_requested()) return std::nullopt;
      if (now - t0 > std::chrono::seconds(30)) {
        if (newest >= 0) break;  // some leader agent is lost: restart for the others
        spdlog::error("leader process: --restart: no leader agent heard within 30 s: there is no swarm in flight");
        return std::nullopt;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::int64_t k = std::min(gate_.k_end(), newest + kRestartAhead);
    if (!lockstep_) {
      const GridStart g = join_common_start("leader process", opt_.start_at > 0.0 ? steady_at(opt_.start_at) : Clock::now(), period);
      k = opt_.start_at > 0.0 ? g.k : newest;
      *next = g.at;
    }
    k_now_.store(k, std::memory_order_relaxed);
    const ScheduleRecord& r = *opt_.restart;
    spdlog::info("leader process: restarting at step {} (the leader agents' newest step {}) from the schedule record of step {}: "
                 "schedule step {}{}, {} until an operator resumes",
                 k, newest, r.step, r.schedule_step, r.held ? " (held)" : fmt::format(" + {:.0f} s of deceleration", kReferenceRest_s),
                 r.landed ? "landed" : "holding");
    return k;
  }

  /// The schedule record (--schedule-file). A failure is said once and the run goes on: the record
  /// only matters if this process dies.
  void keep_record(const ScheduleRecord& r) {
    try {
      write_line_file(opt_.schedule_file, format_schedule_record(r), "schedule record");
    } catch (const std::exception& e) {
      if (!record_failed_) spdlog::warn("leader process: {} (the run goes on)", e.what());
      record_failed_ = true;
    }
  }

  /// The step of the slowest leader agent that is waited for (PeerWatch: neither lost nor
  /// finished); -1 when none is: with nobody to pace it, the lockstep waits for one to be back.
  /// Call with m_ held.
  std::int64_t slowest() const {
    std::int64_t k = std::numeric_limits<std::int64_t>::max();
    for (size_t i = 0; i < leaders_.size(); ++i) {
      if (agents_.waited_for(i)) k = std::min(k, progress_[i]);
    }
    return k == std::numeric_limits<std::int64_t>::max() ? -1 : k;
  }

  /// The leader agents' liveness, by the run policy's one rule (PeerWatch, run_policy.hpp): a lost
  /// one no longer paces the lockstep; it is back once its state is within `window` steps of the
  /// step `k` to publish (a replacement, bsw_agent --rejoin, joins ahead). Call with m_ held.
  void watch_leader_agents(std::int64_t k) {
    const double now = steady_s();
    agents_.poll(now);
    for (size_t i = 0; i < leaders_.size(); ++i) {
      const int id = leaders_[i].id;
      switch (agents_.judge(i, now, progress_[i] >= k - opt_.window)) {
        case PeerWatch::Event::none:
          break;
        case PeerWatch::Event::stopped:
          spdlog::warn("leader process: leader agent {} stopped (its state) at step {}: publishing on for the others", id, k);
          break;
        case PeerWatch::Event::lost:
          spdlog::warn("leader process: leader agent {} lost at step {}: nothing heard for {:.1f} s; publishing on for the others", id,
                       k, now - agents_.liveness().last_heard(i));
          break;
        case PeerWatch::Event::back:
          spdlog::info("leader process: leader agent {} is back at step {} (its step {}), {:.2f} s after it was found lost", id, k,
                       progress_[i], now - agents_.lost_at(i));
          break;
      }
    }
  }

  /// The header check of a leader agent's state: in lockstep around the step this process is
  /// publishing (its leader agents are at most a few steps behind it), in real time the common
  /// grid's window (bsw/sample_check.hpp).
  std::optional<Reject> header(std::uint64_t sender, std::uint64_t step, double stamp, int owner) const {
    return gate_.header(sender, step, stamp, owner, k_now_.load(std::memory_order_relaxed));
  }

  struct Leader {
    int id;
    Vec3 offset_F;
    Writer<v1::LeaderReference> writer;
  };

  void wait_for_leaders(Clock::time_point give_up) {
    const auto t0 = Clock::now();
    for (;;) {
      bool all = true;
      for (const auto& l : leaders_) all = all && l.writer.matched() > 0;
      if (all || shutdown_requested() || Clock::now() >= give_up) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    spdlog::info("leader process: leader agents matched after {:.2f} s",
                 std::chrono::duration<double>(Clock::now() - t0).count());
  }

  /// The operator's commands go to the core's reference generator (HOLD, RESUME, LAND; see
  /// ReferenceGenerator). A command with an effective step applies there (deterministic on the
  /// simulated clock); without one (step 0), at the next step. A restarted process ignores the
  /// ones its record says the lost process took (an operator's lingering writer sends its last
  /// one to every new reader). True when a command was taken.
  bool take_commands(ReferenceGenerator& gen) {
    std::lock_guard<std::mutex> lock(m_);
    bool took = false;
    for (const auto& c : pending_) {
      const TimedCommand tc{from_idl(c.kind()), static_cast<std::int64_t>(c.effective_step())};
      if (opt_.restart && c.sequence_number() <= opt_.restart->command_seq) {
        spdlog::info("leader process: command {} (sequence {}) ignored: the lost leader process took it (its record: "
                     "sequence {})", to_string(tc.kind), c.sequence_number(), opt_.restart->command_seq);
        continue;
      }
      spdlog::info("leader process: command {} (sequence {}) for step {}", to_string(tc.kind), c.sequence_number(), tc.step);
      gen.command(tc);
      newest_command_seq_ = std::max(newest_command_seq_, c.sequence_number());
      took = true;
    }
    pending_.clear();
    return took;
  }

  void publish(const ReferenceGenerator::Step& st) {
    const double hz = s_.rates.control_hz;
    const double stamp = lockstep_ ? tick_time(st.k, hz) : unix_now_s();
    for (auto& l : leaders_) {
      fill_reference(msg_, l.id, static_cast<std::uint64_t>(st.k), stamp, st.leader(l.offset_F), st.f.scale, st.phase);
      if (!l.writer.write(msg_)) ++write_failures_;
    }
  }

  Options opt_;
  const Scenario& s_;
  bool lockstep_;
  std::vector<Leader> leaders_;
  std::vector<Reader<v1::AgentState>> state_r_;
  std::vector<Reader<v1::AgentStatus>> status_r_;
  Reader<v1::SwarmCommand> cmd_r_;
  std::atomic<std::int64_t> k_now_{0};  // the step being published, for the listeners' window
  std::mutex m_;                        // guards progress_, stopped_, pending_, gate_
  SampleGate gate_{"leader process", opt_, s_};
  std::condition_variable cv_;
  std::vector<std::int64_t> progress_;
  PeerWatch agents_{0, false};  // the leader agents, by the run policy's rule
  std::set<size_t> stopped_;
  std::vector<v1::SwarmCommand> pending_;
  std::uint32_t newest_command_seq_ = opt_.restart ? opt_.restart->command_seq : 0;  // the record's command_seq
  v1::LeaderReference msg_;  // reused every step
  std::uint64_t write_failures_ = 0;
  bool record_failed_ = false;
  // Last member: destroyed first, so that no DDS listener thread outlives the state it uses.
  Participant dds_;
};

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  CLI::App app{"The leader process: publishes each leader agent's time-varying reference (position, velocity, acceleration, orientation, angular velocity, scale) from the scenario's schedule, and applies HOLD / RESUME / LAND."};
  add_node_options(app, opt, "sim: paced by the leader agents (lockstep); real: the wall clock",
                      "Run for this long [s] instead of the scenario's duration");
  add_rt_priority_option(app, opt.rt_priority);
  app.add_option("--window", opt.window, "Simulated clock: how many steps ahead of the slowest leader agent to publish")->check(CLI::Range(1, 8));
  app.add_option("--schedule-file", opt.schedule_file,
                 "Keep where the schedule is in FILE (one line, rewritten every 0.1 s), so that a leader process restarted "
                 "after this one is lost (--restart) continues from there");
  bool restart = false;
  app.add_flag("--restart", restart,
               "Replace a lost leader process in a swarm in flight: continue the schedule from --schedule-file, held until "
               "an operator resumes it (bsw_command resume)")
      ->needs("--schedule-file");
  BSW_CLI_PARSE(app, argc, argv);
  opt.identity = kLeaderIdentity;
  bsw::Scenario s;
  if (!start_node(opt, &s)) return kExitRefused;
  if (restart) {
    std::string why;
    const auto line = read_line_file(opt.schedule_file);
    opt.restart = line ? parse_schedule_record(*line, &why) : std::nullopt;
    if (!opt.restart) {
      std::fprintf(stderr, "error: --restart: %s: %s\n", opt.schedule_file.c_str(), line ? why.c_str() : "cannot read it (no such file?)");
      return kExitRefused;
    }
  }
  return run_guarded("leader", [&] { return LeaderNode(opt, s).run(); });
}

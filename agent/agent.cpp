// bsw_agent: one UAV of the swarm as its own process. It runs the core's dynamics for its own
// airframe (the simulated plant), a simulated sensor of each neighbour, and exactly the core's
// agent loop (bsw::AgentLoop, the same code as the in-process simulator), exchanging data with
// its neighbours only, over DDS (agent_io.hpp). This file keeps the clock: the lockstep on the
// simulated clock, the fixed-rate loop in real time, and the process.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "agent_io.hpp"
#include "bsw/airframe_record.hpp"
#include "bsw/realtime.hpp"
#include "dds/convert.hpp"

namespace {

using namespace bsw;
using namespace bsw::agent;

/// Lockstep: how long a process that was stopped (SIGSTOP) or starved listens for its neighbours
/// before it rejoins ahead of them (their statuses come every kStatusPeriod_s).
constexpr double kStalledListen_s = 3.0;
/// ... silently for this long first: a neighbour that flew on says its step within one status
/// period (and one whose status was sent before the stall says it at once). Until then this
/// process sends nothing of a step its neighbours may have left behind their step window.
constexpr double kStalledQuiet_s = 1.5 * kStatusPeriod_s;

class AgentNode : public AgentIo {
 public:
  using AgentIo::AgentIo;

  int run() {
    if (!claim()) return kExitRefused;
    const double hz = s_.rates.control_hz;
    const std::int64_t k_end = gate_.k_end();
    spdlog::info("agent {} ({}), {} neighbours, {} clock, {} steps at {} Hz", opt_.id,
                 rt_.role() == Role::leader ? "leader" : "follower", rt_.neighbors().size(), opt_.clock, k_end, hz);
    const int rc = lockstep_ ? run_lockstep(k_end) : run_realtime();
    if (rc == kExitRefused) return rc;  // it never flew (--rejoin with nothing to rejoin)
    // The last status says how the loop ended: at rest after a LAND, or stopped.
    publish(last_health_ = to_idl(loop_.final_health()), true);
    keep_record();
    linger();
    report();
    return rc;
  }
 private:

  /// One process per agent: a second one started with an id already alive refuses to fly,
  /// before it publishes anything. A replacement (--rejoin) is started while discovery still
  /// remembers the dead participant (its lease is 20 s): it refuses only if the one it would
  /// replace is heard, its status (published every 0.5 s) arriving during the claim wait.
  bool claim() {
    std::optional<Peer> older = claimant(true);
    if (older && opt_.rejoin && own_status_heard_.load() == 0) {
      spdlog::warn("agent {}: participant {} still claims agent {} but nothing of it was heard for {:.1f} s: replacing it",
                   opt_.id, older->guid, opt_.id, kClaimWait_ms / 1000.0);
      older.reset();
    }
    if (older) {
      spdlog::error("agent {}: refusing to run: agent {} is already alive (participant {} on domain {}, {}). If that "
                    "process has died, start this one with --rejoin once its neighbours have found it lost (2 s), "
                    "or without it once discovery forgets it (20 s after its last announcement)",
                    opt_.id, opt_.id, older->guid, opt_.domain, older->user_data.empty() ? "no start time" : older->user_data);
      return false;
    }
    return true;
  }

  /// Hands the newest operator command to the loop, and asks it whether it has ended.
  bool done() {
    std::optional<v1::SwarmCommand> c;
    {
      std::lock_guard<std::mutex> lock(inbox_.m);
      c = inbox_.command;
    }
    if (c) loop_.command(from_idl(c->kind()), c->effective_step() > 0 ? static_cast<std::int64_t>(c->effective_step()) : -1);
    const bool was_landed = loop_.landed();
    const bool end = loop_.done();
    if (loop_.landed() && !was_landed) spdlog::info("agent {}: LAND, stopping at step {}", opt_.id, loop_.stop_step());
    return end;
  }

  void do_step() {
    const std::int64_t k = loop_.k();
    loop_.step();
    publish_measurements(k);
    publish_actuators(k);
    last_health_ = to_idl(loop_.health());
    k_now_.store(loop_.k(), std::memory_order_relaxed);
  }

  /// Lockstep, --rejoin: the swarm flies on without the process this one replaces. Listens until
  /// a neighbour's status is heard (30 s at most: it comes every 0.5 s, and says the step its
  /// sender is at, where the history its reliable writers replay first is behind), then joins
  /// ahead of the newest step heard, so that the neighbours reach that step after its data has
  /// arrived and wait for it from there on (watch_neighbours). A neighbour not heard by then
  /// counts as lost. False when nobody was heard: there is nothing to rejoin.
  bool join_lockstep(std::int64_t k_end) {
    const auto t0 = Clock::now();
    std::optional<Clock::time_point> first;
    std::unique_lock<std::mutex> lock(inbox_.m);
    for (;;) {
      std::int64_t newest = -1;
      bool status = false;
      for (const auto& slot : inbox_.slots) {
        newest = std::max(newest, slot.newest);
        status = status || slot.status_heard;
      }
      const auto now = Clock::now();
      if (status && !first) first = now;
      // Once one is heard, a little longer: the others' histories are on their way too.
      if (first && now - *first > std::chrono::milliseconds(300)) {
        for (size_t n = 0; n < inbox_.slots.size(); ++n) {
          if (inbox_.slots[n].newest < 0) inbox_.peers.mark_lost(n, steady_s());
        }
        jump_ahead_of(newest, k_end);
        return true;
      }
      // Nothing is published before it joins: a step-0 sample would be outside every receiver's
      // window.
      if (shutdown_requested() || now - t0 > std::chrono::seconds(30)) return false;
      inbox_.cv.wait_for(lock, std::chrono::milliseconds(20));
    }
  }

  /// Lockstep, --rejoin: joins kRejoinAhead steps ahead of `newest`, the newest step heard from a
  /// neighbour (inside the neighbours' window). The airframe has not flown since it took off again
  /// (at rest), so the steps skipped change nothing of it. Call with inbox_.m held.
  void jump_ahead_of(std::int64_t newest, std::int64_t k_end) {
    const std::int64_t from = k();
    jump_to(rejoin_step(newest, k_end, s_.rates.control_hz), false);
    for (auto& slot : inbox_.slots) {
      slot.truth.erase(slot.truth.begin(), slot.truth.lower_bound(static_cast<std::uint64_t>(k())));
      slot.msg.erase(slot.msg.begin(), slot.msg.lower_bound(static_cast<std::uint64_t>(k())));
    }
    spdlog::info("agent {}: rejoining the lockstep at step {} (from step {}; the newest step heard from its neighbours: {})",
                 opt_.id, k(), from, newest);
  }

  /// Lockstep, --rejoin (or rejoined after a stall): the neighbours flew on while this process
  /// joined (they wait for it only from the first step whose data of it they hold in time). One
  /// more than kRejoinBehind steps ahead of it means it is not waited for: it jumps ahead again. A
  /// neighbour that waits for it is never more than one step ahead, so this never fires once it
  /// has rejoined.
  void rejoin_if_left_behind(std::int64_t k_end) {
    if (!opt_.rejoin && loop_.counters().left_behind == 0) return;
    std::int64_t newest = -1;
    for (size_t n = 0; n < inbox_.slots.size(); ++n) {
      if (!inbox_.peers.lost(n)) newest = std::max(newest, inbox_.slots[n].newest);
    }
    if (left_behind(k(), newest)) jump_ahead_of(newest, k_end);
  }

  /// Lockstep: this process did not run for `stalled_s_` (stopped with SIGSTOP, or starved) of at
  /// least kLivenessTimeout_s, so its neighbours have found it lost and flown on: they are ahead
  /// by more than its step window, which rejects what they send (sample_check.hpp). It opens the
  /// window and listens (kStalledListen_s at most); if they are ahead, its airframe takes off
  /// again at rest where it is (the replacement's rule, AgentRuntime::take_off_again: nothing flew
  /// it meanwhile) and it rejoins ahead of them, as a replacement does. If they are not (the whole
  /// host was stopped), it flies on. Call with inbox_.m held (`lock`).
  void rejoin_after_stall(std::unique_lock<std::mutex>& lock, std::int64_t k_end) {
    const double stalled = stalled_s_;
    stalled_s_ = 0.0;
    open_window_.store(true, std::memory_order_relaxed);
    // A status says the step its sender is at; the truths and states that arrive first are the
    // history its reliable writers replay, behind it (as for join_lockstep).
    for (auto& slot : inbox_.slots) slot.status_heard = false;
    const auto t0 = Clock::now();
    std::optional<Clock::time_point> first;
    std::int64_t newest = -1;
    while (!shutdown_requested() && Clock::now() - t0 < std::chrono::duration<double>(kStalledListen_s)) {
      newest = -1;
      bool status = false;
      for (const auto& slot : inbox_.slots) {
        newest = std::max(newest, slot.newest);
        status = status || slot.status_heard;
      }
      const auto now = Clock::now();
      if (status && !first) first = now;
      // Once one is heard, a little longer: the others' statuses are on their way too.
      if (first && now - *first > std::chrono::milliseconds(300)) break;
      // Nothing heard for kStalledQuiet_s: the neighbours stalled with this process (the whole
      // host stopped) and listen too. It says it is alive, as a waiting lockstep does, so that
      // they hear it, and nobody (neighbours, leader process, monitor) finds the others silent.
      if (now - t0 > std::chrono::duration<double>(kStalledQuiet_s)) {
        lock.unlock();
        maybe_status();
        lock.lock();
      }
      inbox_.cv.wait_for(lock, std::chrono::milliseconds(20));
      watch_neighbours();  // time passes for the neighbours' silence while it listens
    }
    open_window_.store(false, std::memory_order_relaxed);
    if (!left_behind(k(), newest)) {
      spdlog::warn("agent {}: this process did not run for {:.1f} s at step {}; its neighbours are not ahead (newest step {}): "
                   "flying on", opt_.id, stalled, k(), newest);
      return;
    }
    const RigidBodyState& x = rt_.truth();
    spdlog::warn("agent {}: left behind at step {}: this process did not run for {:.1f} s and its neighbours flew on to step {}; "
                 "its airframe takes off again at rest at ({:.3f}, {:.3f}, {:.3f}) m",
                 opt_.id, k(), stalled, newest, x.p_W.x(), x.p_W.y(), x.p_W.z());
    jump_to(k(), true);
    jump_ahead_of(newest, k_end);
  }

  /// Lockstep: rejoins after a stall of this process, or when a replacement is left behind.
  void catch_up(std::unique_lock<std::mutex>& lock, std::int64_t k_end) {
    if (stalled_s_ > 0.0) {
      rejoin_after_stall(lock, k_end);
    } else {
      rejoin_if_left_behind(k_end);
    }
  }

  int run_lockstep(std::int64_t k_end) {
    if (opt_.rejoin && !join_lockstep(k_end)) {
      if (shutdown_requested()) return 130;
      spdlog::error("agent {}: --rejoin: no neighbour heard within 30 s: there is no running swarm to rejoin", opt_.id);
      return kExitRefused;
    }
    for (;;) {
      publish(last_health_);
      if (done()) break;
      // Wait for every neighbour's step-k truth and state (and the leader's reference k).
      const auto step = static_cast<std::uint64_t>(k());
      std::unique_lock<std::mutex> lock(inbox_.m);
      {
        const std::int64_t before = k();
        catch_up(lock, k_end);
        if (k() != before) continue;  // publish the new step first
      }
      waiting_for_.store(step, std::memory_order_relaxed);
      auto waited = Clock::now();
      watch_neighbours();
      bool jumped = false;
      while (!ready(step) && !jumped) {
        if (shutdown_requested()) return 130;
        inbox_.cv.wait_for(lock, std::chrono::milliseconds(50));
        watch_neighbours();
        {  // a step its neighbours have passed never comes (to a replacement, whose readers take no history)
          const std::int64_t before = k();
          catch_up(lock, k_end);
          jumped = k() != before;
        }
        // Waiting is not silence: the status topic keeps saying this process is alive.
        lock.unlock();
        maybe_status();
        // Before step 0 is flown, a silent pair is mended; the new writers publish step 0 again.
        if (k() == 0 && !opt_.rejoin && mend_silent_pair(std::nullopt)) jumped = true;
        lock.lock();
        if (!jumped && Clock::now() - waited > std::chrono::seconds(5)) {
          spdlog::warn("agent {}: still waiting for step {} data from its neighbours{}", opt_.id, k(),
                       rt_.role() == Role::leader ? " or the leader process" : "");
          waited = Clock::now();
        }
      }
      if (jumped) continue;  // publish the new step first
      take_step(step);
      lock.unlock();
      do_step();
      maybe_status();
      if (shutdown_requested()) return 130;
    }
    return 0;
  }

  /// Lockstep: step `step`'s data through the links (ready() saw all of it arrive, but a lost
  /// neighbour's), and its reference through the reference link (without it the leader process is
  /// lost, ready() found: the link's stale rule). Call with inbox_.m held.
  void take_step(std::uint64_t step) {
    for (size_t n = 0; n < inbox_.slots.size(); ++n) {
      auto& slot = inbox_.slots[n];
      if (const auto t = slot.truth.find(step); t != slot.truth.end()) rt_.link(n).deliver_truth(k(), t->second);
      if (const auto m = slot.msg.find(step); m != slot.msg.end()) rt_.link(n).deliver_broadcast(k(), m->second);
      slot.truth.erase(slot.truth.begin(), slot.truth.upper_bound(step));
      slot.msg.erase(slot.msg.begin(), slot.msg.upper_bound(step));
    }
    if (const auto r = inbox_.ref.find(step); r != inbox_.ref.end()) loop_.reference().deliver(k(), r->second);
    inbox_.ref.erase(inbox_.ref.begin(), inbox_.ref.upper_bound(step));
  }

  /// Real time, before the loop: waits until the neighbours are discovered (and, for a leader
  /// without a common start, its reference has arrived), so that the first steps are not flown
  /// blind, giving up after 30 s; with a common start time (--start-at) until that instant, which
  /// every process of the run starts its loop at. Meanwhile it mends silent pairs and keeps
  /// saying it is alive.
  void await_start(bool common_start, Clock::time_point t_start) {
    const auto t_wait = Clock::now();
    bool discovered = false;
    for (;;) {
      discovered = true;
      for (size_t k = 0; k < truth_r_.size(); ++k) discovered = discovered && truth_r_[k].matched() > 0 && state_r_[k].matched() > 0;
      if (rt_.role() == Role::leader && !common_start) {
        std::lock_guard<std::mutex> lock(inbox_.m);
        discovered = discovered && !inbox_.ref.empty();
      }
      const auto now = Clock::now();
      note_discovery();
      if (discovered || shutdown_requested() || (common_start ? now >= t_start : now - t_wait > std::chrono::seconds(30))) break;
      note_slow_pairs();
      if (common_start) mend_silent_pair(t_start);
      maybe_status();  // waiting is not silence (run policy: alive)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const double waited_s = std::chrono::duration<double>(Clock::now() - t_wait).count();
    if (discovered) {
      spdlog::info("agent {}: neighbours discovered after {:.2f} s", opt_.id, waited_s);
      // Discovery's own time (scripts/bench_lan.sh): from this participant's creation until every
      // neighbour's truth and state writers (and a leader's reference) matched.
      if (discovered_at_ != Clock::time_point{}) {
        spdlog::info("agent {}: discovery took {:.3f} s from the participant's creation", opt_.id,
                     std::chrono::duration<double>(discovered_at_ - created_).count());
      }
    } else {
      spdlog::warn("agent {}: starting after {:.2f} s without every neighbour discovered", opt_.id, waited_s);
    }
    if (!common_start) return;
    // Announce step 0 ahead of the start: the first write to a newly matched reader is the slow
    // one (it maps the reader's shared-memory port), and it should not fall in the loop. (A
    // process that joins a swarm in flight, --rejoin, does not: step 0 is long past.)
    if (Clock::now() < t_start) publish(last_health_);
    while (!shutdown_requested() && Clock::now() < t_start - std::chrono::milliseconds(100)) {
      // (A leader agent's pair with the leader process may still be silent.)
      note_slow_pairs();
      if (mend_silent_pair(t_start)) publish(last_health_);  // step 0 ahead of the start, again
      maybe_status();  // the common start may be seconds away: keep saying this process is alive
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  int run_realtime() {
    const double hz = s_.rates.control_hz;
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
    const auto sync_wait = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt_.sync_wait / hz));
    const bool common_start = opt_.start_at > 0.0;
    const auto t_start = common_start ? steady_at(opt_.start_at) : Clock::time_point{};
    await_start(common_start, t_start);
    // (After the waiting: a participant made anew must not be torn down or made at real-time
    // priority, LoopScheduling.)
    const LoopScheduling scheduling(opt_.rt_priority, "agent " + std::to_string(opt_.id));  // until this returns
    auto next = Clock::now();
    if (common_start) {
      const GridStart g = join_common_start("agent " + std::to_string(opt_.id), t_start, period);
      jump_to(g.k, false);
      next = g.at;
    }
    status_t0_ = next;
    status_k0_ = k();
    while (!shutdown_requested()) {
      const auto start = Clock::now();
      pace(start, period, &next);
      publish(last_health_);
      if (done()) break;
      if (discovered_at_ == Clock::time_point{} && k() % static_cast<std::int64_t>(std::max(1.0, hz / 10)) == 0) {
        // Started without every neighbour (DDS-Security's handshake can take seconds): say when
        // the last one matched, ten times a second at most.
        note_discovery();
        if (discovered_at_ != Clock::time_point{}) {
          spdlog::info("agent {}: every neighbour discovered in flight, at step {}: discovery took {:.3f} s from the participant's creation",
                       opt_.id, k(), std::chrono::duration<double>(discovered_at_ - created_).count());
        }
      }
      {
        // Neighbours publish their step k at the same instant: give their messages up to
        // sync_wait of a period to arrive, so that the controller runs on step-k data, as in
        // lockstep, rather than on step k-1's whenever they are a little behind.
        std::unique_lock<std::mutex> lock(inbox_.m);
        inbox_.cv.wait_until(lock, start + sync_wait, [&] { return has_step(static_cast<std::uint64_t>(k())) || shutdown_requested(); });
        watch_neighbours();
        take_in(start, common_start);
      }
      say_reference_age();
      do_step();
      maybe_status();
      next += period;
      sleep_until(next);
    }
    return shutdown_requested() ? 130 : 0;
  }

  /// Real time: the step at hand starts at `start`, due at *next. The loop decides what lateness
  /// does (AgentLoop::on_late_start): a missed deadline, or, after a stall of this process that
  /// its neighbours saw as a loss, the missed steps skipped and the airframe taken off again.
  void pace(Clock::time_point start, Clock::duration period, Clock::time_point* next) {
    const std::int64_t from = k();
    const std::int64_t missed_before = loop_.counters().missed;
    const double late_s = std::chrono::duration<double>(start - *next).count();
    if (const std::int64_t skipped = loop_.on_late_start(late_s); skipped > 0) {
      *next += period * skipped;
      k_now_.store(k(), std::memory_order_relaxed);
      const RigidBodyState& x = rt_.truth();
      spdlog::warn("agent {}: this process did not run for {:.1f} s at step {}: its neighbours have found it lost; it goes on at "
                   "step {} of the grid, its airframe taken off again at rest at ({:.3f}, {:.3f}, {:.3f}) m",
                   opt_.id, late_s, from, k(), x.p_W.x(), x.p_W.y(), x.p_W.z());
      return;
    }
    lateness_.add(late_s);
    if (loop_.counters().missed == missed_before) return;
    worst_late_s_ = std::max(worst_late_s_, late_s);
    if (start - last_miss_report_ > std::chrono::seconds(5)) {
      const std::int64_t missed = loop_.counters().missed;
      spdlog::warn("agent {}: {} missed deadlines since the last report, step {} started {:.1f} ms late (worst {:.1f} ms)",
                   opt_.id, missed - missed_reported_, k(), late_s * 1e3, worst_late_s_ * 1e3);
      last_miss_report_ = start;
      missed_reported_ = missed;
      worst_late_s_ = 0.0;
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  CLI::App app{"One UAV of the swarm: its simulated airframe and sensor and the core's controller, talking to its neighbours over DDS."};
  app.add_option("--id", opt.id, "This agent's id in the scenario")->required();
  add_node_options(app, opt, "sim: lockstep on a simulated clock (deterministic); real: fixed-rate loop on the wall clock",
                      "Run for this long [s of simulated time] instead of the scenario's duration");
  add_rt_priority_option(app, opt.rt_priority);
  app.add_option("--land-settle", opt.land_settle_s, "After LAND, keep controlling this long [s] before stopping")->check(CLI::NonNegativeNumber);
  app.add_option("--airframe-file", opt.airframe_file,
                 "Keep this agent's simulated airframe in FILE (one line, rewritten every 0.5 s and at the end), so that a "
                 "process that replaces this one (--rejoin) flies it on");
  app.add_flag("--rejoin", opt.rejoin,
               "Replace a lost process of this id in a running swarm: the airframe takes off again from --airframe-file, "
               "at rest and level where it was last seen; under the simulated clock the process joins the lockstep ahead "
               "of its neighbours")
      ->needs("--airframe-file");
  app.add_option("--sync-wait", opt.sync_wait,
                 "Real time: wait up to this fraction of a period for the neighbours' data of the same step (0: use what is there)")
      ->check(CLI::Range(0.0, 0.9));
  BSW_CLI_PARSE(app, argc, argv);
  opt.identity = agent_identity(opt.id);
  bsw::Scenario s;
  if (!start_node(opt, &s)) return kExitRefused;
  const int index = s.index_of(opt.id);
  if (index < 0) {
    std::fprintf(stderr, "error: %s: agents: no agent with id %d\n", opt.scenario.c_str(), opt.id);
    return kExitRefused;
  }
  RigidBodyState initial = bsw::initial_states(s)[static_cast<size_t>(index)];
  if (opt.rejoin) {
    std::string why;
    const auto rec = bsw::read_record_file(opt.airframe_file, &why);
    if (!rec || rec->id != opt.id) {
      std::fprintf(stderr, "error: --rejoin: %s: %s\n", opt.airframe_file.c_str(),
                   rec ? ("the record of agent " + std::to_string(rec->id) + ", not of agent " + std::to_string(opt.id)).c_str()
                       : why.c_str());
      return kExitRefused;
    }
    initial = bsw::replacement_state(rec->x);
    spdlog::info("agent {}: replacing a lost process: its airframe was last recorded at step {}, at ({:.3f}, {:.3f}, {:.3f}) m; it "
                 "takes off from there at rest",
                 opt.id, rec->step, rec->x.p_W.x(), rec->x.p_W.y(), rec->x.p_W.z());
  }
  const std::string who = "agent " + std::to_string(opt.id);
  return run_guarded(who.c_str(), [&] { return AgentNode(opt, s, index, initial).run(); });
}

// bsw_agent: one UAV of the swarm as its own process. It runs the core's dynamics for its own
// airframe (the simulated plant), a simulated sensor of each neighbour, and exactly the core's
// controller (bsw::AgentRuntime, the same code as the in-process simulator), exchanging data with
// its neighbours only, over DDS.
#include <algorithm>
#include <atomic>
#include <chrono>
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

#include "bsw/agent_loop.hpp"
#include "bsw/airframe_record.hpp"
#include "bsw/reference.hpp"
#include "bsw/rng.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/sample_check.hpp"
#include "bsw/realtime.hpp"
#include "dds/convert.hpp"
#include "dds/node.hpp"

namespace {

using namespace bsw;
using namespace bsw::dds;
using Clock = std::chrono::steady_clock;

/// How long a starting agent listens for another process that claims its id (one announcement
/// period of the participant profile, 1 s, and half of one more).
constexpr int kClaimWait_ms = 1500;

/// Lockstep: how long a process that was stopped (SIGSTOP) or starved listens for its neighbours
/// before it rejoins ahead of them (their statuses come every kStatusPeriod_s).
constexpr double kStalledListen_s = 3.0;
/// ... silently for this long first: a neighbour that flew on says its step within one status
/// period (and one whose status was sent before the stall says it at once). Until then this
/// process sends nothing of a step its neighbours may have left behind their step window.
constexpr double kStalledQuiet_s = 1.5 * kStatusPeriod_s;

struct Options : NodeOptions {
  int id = 0;
  std::string airframe_file;  ///< the airframe record (bsw/airframe_record.hpp), kept while flying
  bool rejoin = false;        ///< replace a lost process of this id (README, "Faults")
  double land_settle_s = kLandSettle_s;
  double sync_wait = 0.5;
};

/// What arrives from the neighbours and the leader process, filled by DDS listener threads.
struct Inbox {
  struct Slot {
    std::map<std::uint64_t, RigidBodyState> truth;   // by step
    std::map<std::uint64_t, NeighborBroadcast> msg;  // by step
    Clock::time_point truth_rx{}, msg_rx{};
    double msg_stamp = 0.0;    // sender's system clock at publish (real time)
    double truth_stamp = 0.0;  // the same for the newest truth
    std::int64_t newest = -1;  // the newest step of its truth, state or status that arrived
    bool status_heard = false; // a status of it has arrived
  };
  std::mutex m;
  std::condition_variable cv;
  std::vector<Slot> slots;                        // one per neighbour, in AgentRuntime order
  PeerWatch peers{0, false};                      // per neighbour: truth, state or status heard
  std::map<std::uint64_t, LeaderReference> ref;   // leaders only
  Clock::time_point ref_rx{};
  PeerWatch leader_process{1, true};              // leaders, lockstep: the references heard
  std::optional<v1::SwarmCommand> command;        // the newest
};

/// A replacement (--rejoin) does not take the first free participant id: that is the dead
/// process's, whose ports its peers still hold for the participant they have not yet forgotten
/// (its lease), and in real time some of them then never matched the replacement. It takes one
/// of the ids above those Fast DDS hands out first (100 + id % 20; ports stay within the domain's).
ParticipantOptions participant_options(const Options& opt, const std::string& name, long long started_ns) {
  ParticipantOptions p = opt.participant(name, "started_ns=" + std::to_string(started_ns));
  if (opt.rejoin) p.participant_id = 100 + opt.id % 20;
  return p;
}

class AgentNode {
 public:
  AgentNode(const Options& opt, const Scenario& s, int index, const RigidBodyState& initial)
      : opt_(opt), s_(s), loop_(s, index, initial, end_step(opt.duration > 0 ? opt.duration : s.duration_s, s.rates.control_hz),
                                 opt.land_settle_s),
        rt_(loop_.runtime()), index_(index),
        lockstep_(opt.timing() == Timing::lockstep), name_("bsw_agent_" + std::to_string(opt.id)),
        started_ns_(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count()),
        gate_("agent " + std::to_string(opt.id), opt, s),
        dds_(std::make_unique<Participant>(participant_options(opt, name_, started_ns_))) {
    created_ = Clock::now();
    inbox_.slots.resize(rt_.neighbors().size());
    inbox_.peers = PeerWatch(rt_.neighbors().size(), lockstep_);
    received_.assign(rt_.neighbors().size(), 0);
    last_used_stamp_.assign(rt_.neighbors().size(), 0.0);
    open_endpoints();
  }

 private:
  /// The step at hand.
  std::int64_t k() const { return loop_.k(); }

  /// This agent's writers and readers on its participant dds_ (made anew by reopen()). The
  /// listeners fill the inbox, which outlives the participant.
  void open_endpoints() {
    opened_ = Clock::now();
    state_w_ = dds_->writer<Topic::state>(opt_.id);
    truth_w_ = dds_->writer<Topic::truth>(opt_.id);
    meas_w_ = dds_->writer<Topic::measurements>(opt_.id);
    status_w_ = dds_->writer<Topic::status>(opt_.id);
    if (s_.dynamics == Dynamics::quadrotor) actuators_w_ = dds_->writer<Topic::actuators>(opt_.id);
    truth_r_.clear();
    state_r_.clear();
    status_r_.clear();
    // Agent i subscribes only to its neighbours' topics: traffic follows the graph's edges. A
    // replacement (--rejoin) joins ahead of its neighbours: it takes none of their history.
    const bool history = !opt_.rejoin;
    for (size_t k = 0; k < rt_.neighbors().size(); ++k) {
      const int jid = s_.agents[static_cast<size_t>(rt_.neighbors()[k])].id;
      truth_r_.push_back(dds_->reader<Topic::truth>(jid, [this, k, jid](const Reader<v1::SimTruth>& r) {
        std::lock_guard<std::mutex> lock(inbox_.m);
        r.take_each([&](const v1::SimTruth& t) {
          const RigidBodyState x = from_truth(t);
          if (!gate_.accept(Topic::truth, jid, header(t.agent_id(), t.step(), t.stamp_s(), jid), check_value(x))) return;
          ++received_[k];
          heard(k, static_cast<std::int64_t>(t.step()));
          inbox_.slots[k].truth[t.step()] = x;
          inbox_.slots[k].truth_stamp = t.stamp_s();
          inbox_.slots[k].truth_rx = Clock::now();
        });
        wake_if_ready();
      }, Endpoint::reader, history));
      state_r_.push_back(dds_->reader<Topic::state>(jid, [this, k, jid](const Reader<v1::AgentState>& r) {
        std::lock_guard<std::mutex> lock(inbox_.m);
        r.take_each([&](const v1::AgentState& st) {
          const NeighborBroadcast b = from_state(st);
          if (!gate_.accept(Topic::state, jid, header(st.agent_id(), st.step(), st.stamp_s(), jid), check_state(st, b))) return;
          ++received_[k];
          heard(k, static_cast<std::int64_t>(st.step()));
          if (!lockstep_) inbox_.slots[k].msg_stamp = st.stamp_s(), arrival_.add(unix_now_s() - st.stamp_s());
          inbox_.slots[k].msg[st.step()] = b;
          inbox_.slots[k].msg_rx = Clock::now();
        });
        wake_if_ready();
      }, Endpoint::reader, history));
      // Its status says it is alive while it waits (a lockstep) and sends nothing else.
      status_r_.push_back(dds_->reader<Topic::status>(jid, [this, k, jid](const Reader<v1::AgentStatus>& r) {
        std::lock_guard<std::mutex> lock(inbox_.m);
        r.take_each([&](const v1::AgentStatus& st) {
          if (!gate_.accept(Topic::status, jid, header(st.agent_id(), st.step(), st.stamp_s(), jid), check_status(st))) return;
          inbox_.slots[k].status_heard = true;
          // One that stopped at the run's end (or landed) has finished, not stopped early.
          const bool ended = st.health() == v1::HEALTH_LANDED || static_cast<std::int64_t>(st.step()) >= gate_.k_end();
          const bool early = st.health() == v1::HEALTH_STOPPED && !ended;
          inbox_.peers.status(k, early, ended && st.health() != v1::HEALTH_OK);
          if (!early) heard(k, static_cast<std::int64_t>(st.step()));
        });
      }));
    }
    if (rt_.role() == Role::leader) {
      ref_r_ = dds_->reader<Topic::reference>(opt_.id, [this](const Reader<v1::LeaderReference>& r) {
        std::lock_guard<std::mutex> lock(inbox_.m);
        r.take_each([&](const v1::LeaderReference& ref) {
          const LeaderReference x = from_reference(ref);
          if (!gate_.accept(Topic::reference, opt_.id, header(ref.leader_id(), ref.step(), ref.stamp_s(), opt_.id),
                      check_value(x, ref.scale()))) {
            return;
          }
          inbox_.ref[ref.step()] = x;
          inbox_.ref_rx = Clock::now();
          inbox_.leader_process.heard(0, steady_s());
        });
        wake_if_ready();
      });
    }
    cmd_r_ = dds_->reader<Topic::command>(kSwarmWide, [this](const Reader<v1::SwarmCommand>& r) {
      std::lock_guard<std::mutex> lock(inbox_.m);
      r.take_each([&](const v1::SwarmCommand& c) {
        if (!gate_.accept(Topic::command, kSwarmWide, std::nullopt, check_command(c))) return;
        if (!inbox_.command || c.sequence_number() > inbox_.command->sequence_number()) inbox_.command = c;
      });
      inbox_.cv.notify_all();
    });
    if (opt_.rejoin) {
      // The process it replaces, if it is alive after all, says so on its own status topic.
      own_status_r_ = dds_->reader<Topic::status>(opt_.id, [this](const Reader<v1::AgentStatus>& r) {
        r.take_each([&](const v1::AgentStatus&) { own_status_heard_.fetch_add(1, std::memory_order_relaxed); });
      });
    }
  }

  /// Makes this agent's participant anew (a new GUID, a fresh handshake with every peer) and its
  /// endpoints on it. Before the flight only, from the control thread: nothing else uses the
  /// endpoints meanwhile, and what the listeners had put in the inbox stays.
  void reopen() {
    dds_.reset();
    dds_ = std::make_unique<Participant>(participant_options(opt_, name_, started_ns_));
    peers_seen_ = 0;
    pair_matched_.clear();
    open_endpoints();
  }

  /// The silent pair (Participant, silent_peer) that this agent mends by making its participant
  /// anew, described, and how long it waited; empty when there is none. It watches its
  /// neighbours, and a leader agent the leader process (bsw_leader), whose reference it reads;
  /// the monitor mends its own pairs. The waits: participant.hpp (silent_pair_to_mend), this
  /// agent's rank its index.
  std::string silent_pair(double* wait_s) {
    if (opt_.secure.empty()) return {};
    watched_.clear();
    for (size_t k = 0; k < truth_r_.size(); ++k) {
      const int jid = s_.agents[static_cast<size_t>(rt_.neighbors()[k])].id;
      watched_.push_back({"neighbour " + std::to_string(jid), dds_->peers_named("bsw_agent_" + std::to_string(jid)),
                          truth_r_[k].matched() + state_r_[k].matched() + status_r_[k].matched() > 0});
    }
    if (rt_.role() == Role::leader) watched_.push_back({"the leader process", dds_->peers_named("bsw_leader"), ref_r_.matched() > 0});
    const WatchedPeer* w = silent_pair_to_mend(watched_, index_, opened_, Clock::now(), wait_s);
    return w ? w->what : std::string();
  }

  /// Before the flight: logs, once per participant, each neighbour whose endpoints first matched
  /// more than a second after its participant was discovered, and how long that took (under
  /// DDS-Security a pair's handshake comes first).
  void note_slow_pairs() {
    if (pair_matched_.size() != truth_r_.size()) pair_matched_.assign(truth_r_.size(), false);
    const auto now = Clock::now();
    for (size_t k = 0; k < truth_r_.size(); ++k) {
      if (pair_matched_[k] || truth_r_[k].matched() + state_r_[k].matched() + status_r_[k].matched() == 0) continue;
      pair_matched_[k] = true;
      const int jid = s_.agents[static_cast<size_t>(rt_.neighbors()[k])].id;
      const auto peers = dds_->peers_named("bsw_agent_" + std::to_string(jid));
      if (peers.empty()) continue;
      auto seen = peers.front().discovered;
      for (const Peer& p : peers) seen = std::max(seen, p.discovered);
      const double took = std::chrono::duration<double>(now - std::max(seen, opened_)).count();
      if (took > 1.0) spdlog::info("agent {}: neighbour {} matched {:.2f} s after its participant was discovered", opt_.id, jid, took);
    }
  }

  /// Before the flight (`flight`: its start, far enough ahead for a fresh handshake; none in
  /// lockstep before step 0): a silent pair found is mended by making the participant anew, at
  /// most kMaxReopen times. Returns whether it did.
  bool mend_silent_pair(std::optional<Clock::time_point> flight) {
    if (reopened_ >= kMaxReopen) return false;
    if (flight && Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kReopenLead_s)) > *flight) {
      return false;
    }
    double waited = 0.0;
    const std::string who = silent_pair(&waited);
    if (who.empty()) return false;
    ++reopened_;
    spdlog::warn("agent {}: {}'s participant has been known for {:.2f} s and none of its endpoints matched this agent's (a "
                 "DDS-Security handshake that never completed: a Fast DDS 2.9 defect); making this agent's participant anew "
                 "({} of at most {})",
                 opt_.id, who, waited, reopened_, kMaxReopen);
    reopen();
    return true;
  }

 public:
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

  void linger() {
    // Let reliable readers (the monitor) receive the last samples before the writers go away. A
    // lockstep never waits for the monitor, which may be thousands of steps behind on a loaded
    // host when the agents finish: it gets 30 s (a Ctrl-C ends the wait), real time 2 s.
    const double linger_s = lockstep_ ? 30.0 : 2.0;
    bool acked = false;
    for (const auto until = Clock::now() + std::chrono::duration<double>(linger_s); !acked && !shutdown_requested() && Clock::now() < until;) {
      acked = truth_w_.flush(0.1) && state_w_.flush(0.1) && (s_.dynamics != Dynamics::quadrotor || actuators_w_.flush(0.1));
    }
    if (!acked) spdlog::warn("agent {}: a reliable reader had not acknowledged the last samples within {:.0f} s", opt_.id, linger_s);
  }

  /// What the run was like, on stdout: what arrived from whom, what was refused, the
  /// neighbours lost and back, the loop's counters, latency and lateness (tests read them).
  void report() {
    const LoopCounters& n = loop_.counters();
    spdlog::info("agent {}: stopped at step {} ({} missed deadlines)", opt_.id, loop_.k(), n.missed);
    {
      // What arrived from whom (the listeners count it under the inbox lock): tests check that
      // only neighbours were heard from.
      std::lock_guard<std::mutex> lock(inbox_.m);
      std::string from;
      for (size_t k = 0; k < received_.size(); ++k) {
        from += (from.empty() ? "" : ", ") + std::to_string(s_.agents[static_cast<size_t>(rt_.neighbors()[k])].id) + ": " +
                std::to_string(received_[k]);
      }
      std::printf("received {%s} foreign %llu\n", from.c_str(),
                  static_cast<unsigned long long>(gate_.rejected().count(Reject::wrong_sender)));
      // Every sample the check refused, by cause (bsw/sample_check.hpp).
      std::printf("rejected %s\n", gate_.rejected().describe().c_str());
    }
    // Neighbours lost and back (watch_neighbours), in order.
    {
      std::lock_guard<std::mutex> lock(inbox_.m);
      std::printf("neighbours lost %s\n", neighbour_events_.empty() ? "none" : neighbour_events_.c_str());
      // Steps flown without every neighbour (degraded or held, StepStatus), and held.
      std::printf("steps degraded %lld held %lld\n", static_cast<long long>(n.degraded), static_cast<long long>(n.held));
      // How often it did not run for the liveness timeout and took off again (rejoin_after_stall,
      // pace).
      std::printf("left behind %lld\n", static_cast<long long>(n.left_behind));
      if (rt_.role() == Role::leader) {
        std::printf("steps on a decelerated reference %lld\n", static_cast<long long>(n.reference_stale));
      }
    }
    // A failed write is data lost at the source: counted, and said.
    std::printf("write failures %llu\n", static_cast<unsigned long long>(write_failures_));
    if (write_failures_ > 0) spdlog::warn("agent {}: {} DDS writes failed", opt_.id, write_failures_);
    if (!lockstep_) {
      std::lock_guard<std::mutex> lock(inbox_.m);  // listeners add arrival samples under it
      // One-way latency of the neighbours' state messages on this host's clock (same host: exact;
      // across hosts only as good as the clock synchronization).
      std::printf("latency publish->arrival p50 %.1f us p99 %.1f us, publish->use p50 %.1f us p99 %.1f us (%zu messages)\n",
                  arrival_.quantile(0.5) * 1e6, arrival_.quantile(0.99) * 1e6, use_.quantile(0.5) * 1e6,
                  use_.quantile(0.99) * 1e6, use_.count());
      std::printf("missed deadlines %lld of %lld steps\n", static_cast<long long>(n.missed), static_cast<long long>(loop_.k()));
      std::printf("step start lateness p50 %.1f us p99 %.1f us p99.9 %.1f us max %.1f us\n", lateness_.quantile(0.5) * 1e6,
                  lateness_.quantile(0.99) * 1e6, lateness_.quantile(0.999) * 1e6, lateness_.quantile(1.0) * 1e6);
    }
    std::fflush(stdout);
  }

  /// Another participant named like this agent's (bsw_agent_<id>) that started before it: its
  /// USER_DATA says when (started_ns=..., wall clock; an equal time goes to the smaller GUID; one
  /// that does not say counts as earlier). With `wait`, first gives discovery kClaimWait_ms to
  /// announce it: every participant of the project's profile announces itself each second
  /// (bearingswarm_qos.xml). Without, claimants found in flight are logged, once each.
  /// Records when every neighbour's truth and state writers, and a leader agent's reference
  /// writer, first matched this agent's readers (the time discovery took).
  void note_discovery() {
    if (discovered_at_ != Clock::time_point{}) return;
    for (size_t k = 0; k < truth_r_.size(); ++k) {
      if (truth_r_[k].matched() == 0 || state_r_[k].matched() == 0) return;
    }
    if (rt_.role() == Role::leader && ref_r_.matched() == 0) return;
    discovered_at_ = Clock::now();
  }

  std::optional<Peer> claimant(bool wait) {
    if (wait) {
      // Discovery goes on meanwhile: note when every neighbour has matched (bench_lan.sh's figure)
      // and how long each pair took.
      for (const auto until = Clock::now() + std::chrono::milliseconds(kClaimWait_ms); Clock::now() < until && !shutdown_requested();) {
        note_discovery();
        note_slow_pairs();
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    }
    const std::string me = dds_->guid();
    for (const Peer& p : dds_->peers_named(name_)) {
      long long theirs = 0;
      const bool dated = std::sscanf(p.user_data.c_str(), "started_ns=%lld", &theirs) == 1;
      if (!dated || theirs < started_ns_ || (theirs == started_ns_ && p.guid < me)) {
        if (!wait && warned_.insert(p.guid).second) {
          spdlog::error("agent {}: an earlier process claims agent {} too (participant {}): two processes fly this id",
                        opt_.id, opt_.id, p.guid);
        }
        return p;
      }
      if (warned_.insert(p.guid).second) {
        spdlog::warn("agent {}: another process claims agent {} (participant {}); it started later and refuses to fly",
                     opt_.id, opt_.id, p.guid);
      }
    }
    return std::nullopt;
  }

  /// The header check of a sample claimed by agent `owner`, against this agent's own step. A
  /// lockstep --rejoin process receives the neighbours' histories, thousands of honest steps
  /// behind, and one that stalled hears its neighbours thousands ahead (rejoin_after_stall): their
  /// window is the whole run ([0, k_end]).
  std::optional<Reject> header(std::uint64_t sender, std::uint64_t step, double stamp, int owner) const {
    const bool open = lockstep_ && (opt_.rejoin || open_window_.load(std::memory_order_relaxed));
    return gate_.header(sender, step, stamp, owner, open ? -1 : k_now_.load(std::memory_order_relaxed));
  }

  /// Something of neighbour n arrived: it is alive and has reached `step`. Call with inbox_.m held.
  void heard(size_t n, std::int64_t step) {
    inbox_.peers.heard(n, steady_s());
    inbox_.slots[n].newest = std::max(inbox_.slots[n].newest, step);
  }

  /// The neighbours' liveness, by the run policy's one rule (PeerWatch, run_policy.hpp): a lost
  /// neighbour's data stops reaching the links, which stop giving it to the controller
  /// max_age_periods later (link.hpp): (22) and (34) then run over the rest, or the follower
  /// holds (control.hpp). A lockstep no longer waits for it. A leader agent in lockstep judges
  /// its leader process by the same rule. Call with inbox_.m held, once a step and while waiting.
  void watch_neighbours() {
    const double now = steady_s();
    const auto step = static_cast<std::uint64_t>(k());
    if (rt_.role() == Role::leader && lockstep_) {
      inbox_.leader_process.poll(now);
      const auto ev = inbox_.leader_process.judge(0, now, inbox_.ref.count(step) > 0);
      if (ev == PeerWatch::Event::lost) {
        spdlog::warn("agent {}: no reference for {:.1f} s at step {}: the leader process is lost; decelerating to hover on "
                     "the last reference (step {})",
                     opt_.id, now - inbox_.leader_process.liveness().last_heard(0), k(), loop_.reference().newest());
      } else if (ev == PeerWatch::Event::back) {
        spdlog::info("agent {}: references again at step {}", opt_.id, k());
      }
    }
    // Liveness counts no silence for the time this process itself did not run: that stall is
    // returned, and in lockstep a long one means the neighbours have flown on (rejoin_after_stall).
    const double stalled = inbox_.peers.poll(now);
    if (lockstep_ && stalled >= kLivenessTimeout_s) stalled_s_ = std::max(stalled_s_, stalled);
    for (size_t n = 0; n < inbox_.slots.size(); ++n) {
      const Inbox::Slot& slot = inbox_.slots[n];
      const int jid = s_.agents[static_cast<size_t>(rt_.neighbors()[n])].id;
      switch (inbox_.peers.judge(n, now, slot.truth.count(step) > 0 && slot.msg.count(step) > 0)) {
        case PeerWatch::Event::none:
          break;
        case PeerWatch::Event::stopped:
          spdlog::warn("agent {}: neighbour {} stopped (its status) at step {} of this agent: flying on without it", opt_.id, jid, k());
          neighbour_events_ += fmt::format("{}{} stopped at step {}", neighbour_events_.empty() ? "" : ", ", jid, k());
          break;
        case PeerWatch::Event::lost:
          spdlog::warn("agent {}: neighbour {} lost at step {}: nothing heard for {:.1f} s; flying on without it", opt_.id, jid, k(),
                       now - inbox_.peers.liveness().last_heard(n));
          neighbour_events_ += fmt::format("{}{} lost at step {}", neighbour_events_.empty() ? "" : ", ", jid, k());
          break;
        case PeerWatch::Event::back:
          spdlog::info("agent {}: neighbour {} is back at step {} (its newest step {}), {:.2f} s after it was found lost",
                       opt_.id, jid, k(), slot.newest, now - inbox_.peers.lost_at(n));
          neighbour_events_ += fmt::format(", {} back at step {}", jid, k());
          break;
      }
    }
  }

  /// Lockstep: everything step `step` needs has arrived. Call with inbox_.m held.
  bool ready(std::uint64_t step) const {
    for (size_t n = 0; n < inbox_.slots.size(); ++n) {
      const auto& slot = inbox_.slots[n];
      if (!inbox_.peers.lost(n) && (!slot.truth.count(step) || !slot.msg.count(step))) return false;
    }
    return rt_.role() != Role::leader || inbox_.ref.count(step) > 0 || inbox_.leader_process.lost(0);
  }

  /// Real time: every neighbour's newest data (and a leader's reference) is of step `step` or
  /// later. Call with inbox_.m held.
  bool has_step(std::uint64_t step) const {
    for (size_t n = 0; n < inbox_.slots.size(); ++n) {
      const auto& slot = inbox_.slots[n];
      if (inbox_.peers.lost(n)) continue;  // not waited for
      if (slot.truth.empty() || slot.msg.empty() || slot.truth.rbegin()->first < step || slot.msg.rbegin()->first < step) return false;
    }
    return rt_.role() != Role::leader || (!inbox_.ref.empty() && inbox_.ref.rbegin()->first >= step);
  }

  /// Called by listeners with inbox_.m held: in lockstep the control thread is woken only once
  /// the step it waits for is complete (each wake-up is a context switch on a loaded machine).
  void wake_if_ready() {
    if (!lockstep_ || ready(waiting_for_.load(std::memory_order_relaxed))) inbox_.cv.notify_one();
  }

  /// Step k()'s messages: its truth for the neighbours' sensors, its state for their controllers.
  void publish(v1::LoopHealth health, bool final_status = false) {
    const double stamp = lockstep_ ? tick_time(k(), s_.rates.control_hz) : unix_now_s();
    const auto step = static_cast<std::uint64_t>(k());
    fill_truth(truth_msg_, opt_.id, step, stamp, rt_.truth());
    if (!truth_w_.write(truth_msg_)) ++write_failures_;
    fill_state(state_msg_, opt_.id, step, stamp, rt_.truth(), rt_.broadcast(), health);
    if (!state_w_.write(state_msg_)) ++write_failures_;
    if (final_status) publish_status(health, stamp);
  }

  /// What step k's controller measured (its inputs).
  void publish_measurements(std::int64_t k) {
    v1::Measurements& m = meas_msg_;
    m.agent_id(static_cast<std::uint32_t>(opt_.id));
    m.step(static_cast<std::uint64_t>(k));
    m.stamp_s(lockstep_ ? tick_time(k, s_.rates.control_hz) : unix_now_s());
    const auto& in = rt_.last_inputs();
    m.items().resize(in.size());  // constructs the items once; later steps refill them
    for (size_t n = 0; n < in.size(); ++n) {
      fill_measurement(m.items()[n], s_.agents[static_cast<size_t>(rt_.neighbors()[n])].id, in[n]);
    }
    if (!meas_w_.write(m)) ++write_failures_;
  }

  /// A quadrotor's demands and what its airframe applied over step k (actuators.csv).
  void publish_actuators(std::int64_t k) {
    const std::optional<ActuatorSample> a = rt_.actuators();
    if (!a) return;
    fill_actuators(actuators_msg_, opt_.id, static_cast<std::uint64_t>(k), lockstep_ ? tick_time(k, s_.rates.control_hz) : unix_now_s(), *a);
    if (!actuators_w_.write(actuators_msg_)) ++write_failures_;
  }

  void publish_status(v1::LoopHealth health, double stamp) {
    const auto now = Clock::now();
    const double dt = std::chrono::duration<double>(now - status_t0_).count();
    v1::AgentStatus& st = status_msg_;
    st.agent_id(static_cast<std::uint32_t>(opt_.id));
    st.step(static_cast<std::uint64_t>(k()));
    st.stamp_s(stamp);
    st.health(health);
    st.loop_rate_hz(dt > 0 ? static_cast<double>(k() - status_k0_) / dt : 0.0);
    st.missed_deadlines(static_cast<std::uint64_t>(loop_.counters().missed));
    st.steps_degraded(static_cast<std::uint64_t>(loop_.counters().degraded));
    st.max_data_age_s(max_age_);
    if (!status_w_.write(st)) ++write_failures_;
    status_t0_ = now;
    status_k0_ = k();
    max_age_ = 0.0;
  }

  /// The airframe record (--airframe-file), at the status period and at the end. A failure is
  /// said once and the flight goes on: the record only matters if this process dies.
  void keep_record() {
    if (opt_.airframe_file.empty()) return;
    try {
      write_record_file(opt_.airframe_file, AirframeRecord{opt_.id, k(), rt_.truth()});
    } catch (const std::exception& e) {
      if (!record_failed_) spdlog::warn("agent {}: {} (the flight goes on)", opt_.id, e.what());
      record_failed_ = true;
    }
  }

  void maybe_status() {
    if (Clock::now() - status_t0_ >= std::chrono::duration<double>(kStatusPeriod_s)) {
      keep_record();
      // A claimant of this id that discovery announced since is logged; the peer list is read
      // only when discovery changed it.
      if (const std::uint64_t c = dds_->peers_changes(); c != peers_seen_) {
        peers_seen_ = c;
        claimant(false);
      }
      publish_status(last_health_, lockstep_ ? tick_time(k(), s_.rates.control_hz) : unix_now_s());
    }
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

  /// The loop goes on at step k (jumping ahead, or skipping missed steps), its airframe taken off
  /// again or not.
  void jump_to(std::int64_t k, bool take_off_again) {
    loop_.jump_to(k, take_off_again);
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
      // Step k's data through the links (ready() saw all of it arrive, but a lost neighbour's).
      for (size_t n = 0; n < inbox_.slots.size(); ++n) {
        auto& slot = inbox_.slots[n];
        if (const auto t = slot.truth.find(step); t != slot.truth.end()) rt_.link(n).deliver_truth(k(), t->second);
        if (const auto m = slot.msg.find(step); m != slot.msg.end()) rt_.link(n).deliver_broadcast(k(), m->second);
        slot.truth.erase(slot.truth.begin(), slot.truth.upper_bound(step));
        slot.msg.erase(slot.msg.begin(), slot.msg.upper_bound(step));
      }
      // (Without it the leader process is lost, ready() found: the reference link's stale rule.)
      if (const auto r = inbox_.ref.find(step); r != inbox_.ref.end()) loop_.reference().deliver(k(), r->second);
      inbox_.ref.erase(inbox_.ref.begin(), inbox_.ref.upper_bound(step));
      lock.unlock();
      do_step();
      maybe_status();
      if (shutdown_requested()) return 130;
    }
    return 0;
  }

  int run_realtime() {
    const double hz = s_.rates.control_hz;
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
    const auto sync_wait = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt_.sync_wait / hz));
    // Start when the neighbours are discovered (and, for a leader, its reference has arrived),
    // so that the first steps are not flown blind; give up waiting after 30 s. With a common start
    // time (--start-at) every process of the run starts its loop at that instant instead.
    const bool common_start = opt_.start_at > 0.0;
    const auto t_start = common_start ? steady_at(opt_.start_at) : Clock::time_point{};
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
    if (common_start && Clock::now() < t_start) {
      // Announce step 0 ahead of the start: the first write to a newly matched reader is the slow
      // one (it maps the reader's shared-memory port), and it should not fall in the loop. (A
      // process that joins a swarm in flight, --rejoin, does not: step 0 is long past.)
      publish(last_health_);
    }
    if (common_start) {
      while (!shutdown_requested() && Clock::now() < t_start - std::chrono::milliseconds(100)) {
        // (A leader agent's pair with the leader process may still be silent.)
        note_slow_pairs();
        if (mend_silent_pair(t_start)) publish(last_health_);  // step 0 ahead of the start, again
        maybe_status();  // the common start may be seconds away: keep saying this process is alive
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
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

  /// Real time: everything that arrived goes through the links, which decide what step k may use
  /// (the one stale rule, link.hpp), and the newest reference through the reference link. Under
  /// a common start every airframe's step k is the same instant, so a sample keeps its sender's
  /// step; otherwise its sender's stamp is placed on this agent's grid (same host: exact; across
  /// hosts: as good as the clock synchronization), and a reference is dated by its arrival. The
  /// sensor carries a neighbour's truth forward by its age. Call with inbox_.m held.
  void take_in(Clock::time_point start, bool common_start) {
    const double hz = s_.rates.control_hz;
    const double now_wall = unix_now_s();
    const auto on_grid = [&](std::uint64_t sent, double stamp) {
      return common_start ? static_cast<std::int64_t>(sent) : k() - std::llround(std::max(0.0, now_wall - stamp) * hz);
    };
    for (size_t n = 0; n < inbox_.slots.size(); ++n) {
      auto& slot = inbox_.slots[n];
      for (const auto& [step, x] : slot.truth) rt_.link(n).deliver_truth(on_grid(step, slot.truth_stamp), x);
      for (const auto& [step, m] : slot.msg) rt_.link(n).deliver_broadcast(on_grid(step, slot.msg_stamp), m);
      if (!slot.msg.empty() && slot.msg_stamp > 0.0 && slot.msg_stamp != last_used_stamp_[n]) {
        use_.add(now_wall - slot.msg_stamp);  // each message once, when it reaches the link
        last_used_stamp_[n] = slot.msg_stamp;
      }
      if (!slot.truth.empty() || !slot.msg.empty()) {
        max_age_ = std::max(max_age_, std::chrono::duration<double>(start - std::min(slot.truth_rx, slot.msg_rx)).count());
      }
      slot.truth.clear();
      slot.msg.clear();
    }
    if (!inbox_.ref.empty()) {
      const auto& [step, ref] = *inbox_.ref.rbegin();
      loop_.reference().deliver(common_start ? static_cast<std::int64_t>(step) : k(), ref);
      inbox_.ref.clear();
    }
  }

  /// Real time, a leader: says once when its reference has been missing for the run policy's
  /// loss (kLivenessTimeout_s: the leader process is lost), and when references come again.
  void say_reference_age() {
    if (rt_.role() != Role::leader) return;
    const auto use = loop_.reference().use(k());
    const double age = use ? static_cast<double>(use->age) / s_.rates.control_hz : 0.0;
    if (const bool lost = age > kLivenessTimeout_s; lost != ref_hold_said_) {
      ref_hold_said_ = lost;
      if (lost) {
        spdlog::warn("agent {}: no reference for {:.1f} s at step {}: the leader process is lost; decelerating to hover "
                     "on the last reference",
                     opt_.id, age, k());
      } else {
        spdlog::info("agent {}: references again at step {}", opt_.id, k());
      }
    }
  }

  Options opt_;
  const Scenario& s_;
  AgentLoop loop_;    // every decision of a step (agent_loop.hpp)
  AgentRuntime& rt_;  // its airframe, links and controller
  int index_;                    // this agent's in the scenario
  bool lockstep_;
  std::string name_;             // the participant's: bsw_agent_<id>
  long long started_ns_;         // this process's start [ns since the Unix epoch], announced
  std::set<std::string> warned_;  // claimants of this id already logged
  std::uint64_t peers_seen_ = 0;  // dds_->peers_changes() when the peers were last read
  Writer<v1::AgentState> state_w_;
  Writer<v1::SimTruth> truth_w_;
  Writer<v1::Measurements> meas_w_;
  Writer<v1::AgentStatus> status_w_;
  Writer<v1::ActuatorReport> actuators_w_;  // quadrotor scenarios only
  std::vector<Reader<v1::SimTruth>> truth_r_;
  std::vector<Reader<v1::AgentState>> state_r_;
  std::vector<Reader<v1::AgentStatus>> status_r_;
  Reader<v1::LeaderReference> ref_r_;
  Reader<v1::SwarmCommand> cmd_r_;
  Reader<v1::AgentStatus> own_status_r_;         // --rejoin: the status of the process it replaces
  std::atomic<std::uint64_t> own_status_heard_{0};
  Inbox inbox_;
  SampleGate gate_;         // under inbox_.m
  v1::SimTruth truth_msg_;  // samples reused every step
  v1::AgentState state_msg_;
  v1::Measurements meas_msg_;
  v1::AgentStatus status_msg_;
  v1::ActuatorReport actuators_msg_;
  Clock::time_point created_{}, discovered_at_{};  // the participant's creation; every neighbour matched
  std::int64_t missed_reported_ = 0;  // rate-limited warnings about missed deadlines
  double worst_late_s_ = 0.0;
  Clock::time_point last_miss_report_{};
  double max_age_ = 0.0;
  Clock::time_point status_t0_ = Clock::now();
  std::int64_t status_k0_ = 0;
  v1::LoopHealth last_health_ = v1::HEALTH_OK;
  bool ref_hold_said_ = false;        // real time: the leader process's loss was logged
  bool record_failed_ = false;
  std::atomic<std::uint64_t> waiting_for_{0};
  std::atomic<std::int64_t> k_now_{0};   // loop_.k(), for the listeners' step window
  std::vector<std::uint64_t> received_;  // accepted truth + state samples per neighbour
  std::string neighbour_events_;         // "3 lost at step 2040, 3 back at step 5100", under inbox_.m
  double stalled_s_ = 0.0;               // a stall of this process not yet handled (watch_neighbours), under inbox_.m
  std::atomic<bool> open_window_{false}; // rejoin_after_stall listens to every step
  std::uint64_t write_failures_ = 0;
  /// Latency and lateness samples [s], for quantiles.
  struct Samples {
    static constexpr std::size_t kKeep = 200000;
    std::vector<double> v;  // a uniform sample of everything added (reservoir sampling)
    std::size_t seen = 0;
    double max = 0.0;       // exact
    SplitMix64 rng{1};
    void add(double x) {
      max = seen == 0 ? x : std::max(max, x);
      ++seen;
      if (v.size() < kKeep) {
        v.push_back(x);
      } else if (const auto j = rng.next() % seen; j < kKeep) {
        v[j] = x;
      }
    }
    std::size_t count() const { return seen; }
    double quantile(double q) {
      if (v.empty()) return 0.0;
      if (q >= 1.0) return max;
      const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return v[static_cast<std::size_t>(k)];
    }
  };
  Samples arrival_, use_, lateness_;
  std::vector<double> last_used_stamp_;
  Clock::time_point opened_{};  // when the participant in use was made
  int reopened_ = 0;            // participants made anew (mend_silent_pair)
  std::vector<WatchedPeer> watched_;  // silent_pair()'s
  std::vector<bool> pair_matched_;  // note_slow_pairs(): per neighbour, an endpoint of it matched
  // Last member: destroyed first, so that no DDS listener thread outlives the state it uses.
  std::unique_ptr<Participant> dds_;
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

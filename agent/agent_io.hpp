// bsw_agent's DDS input and output (agent.cpp holds its loops and the process): the
// participant, the neighbours' and the leader process's readers feeding an inbox, this agent's
// writers, the id claim, discovery's bookkeeping and the mend of silent pairs, and what the run
// reports at its end. Every decision of a step is the core's (bsw::AgentLoop, agent_loop.hpp),
// which this class owns and the loops drive.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "bsw/agent_loop.hpp"
#include "bsw/rng.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/sample_check.hpp"
#include "dds/node.hpp"

namespace bsw::agent {

using namespace bsw::dds;
using Clock = std::chrono::steady_clock;

/// How long a starting agent listens for another process that claims its id (one announcement
/// period of the participant profile, 1 s, and half of one more).
constexpr int kClaimWait_ms = 1500;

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

class AgentIo {
 public:
  AgentIo(const Options& opt, const Scenario& s, int index, const RigidBodyState& initial);

 protected:
  /// The step at hand.
  std::int64_t k() const;

  /// This agent's writers and readers on its participant dds_ (made anew by reopen()). The
  /// listeners fill the inbox, which outlives the participant.
  void open_endpoints();
  /// ... a leader's reader of its reference, the command reader, and a replacement's reader of
  /// its own status.
  void open_leader_and_command_readers();

  /// Makes this agent's participant anew (a new GUID, a fresh handshake with every peer) and its
  /// endpoints on it. Before the flight only, from the control thread: nothing else uses the
  /// endpoints meanwhile, and what the listeners had put in the inbox stays.
  void reopen();

  /// The silent pair (Participant, silent_peer) that this agent mends by making its participant
  /// anew, described, and how long it waited; empty when there is none. It watches its
  /// neighbours, and a leader agent the leader process (bsw_leader), whose reference it reads;
  /// the monitor mends its own pairs. The waits: participant.hpp (silent_pair_to_mend), this
  /// agent's rank its index.
  std::string silent_pair(double* wait_s);

  /// Before the flight: logs, once per participant, each neighbour whose endpoints first matched
  /// more than a second after its participant was discovered, and how long that took (under
  /// DDS-Security a pair's handshake comes first).
  void note_slow_pairs();

  /// Before the flight (`flight`: its start, far enough ahead for a fresh handshake; none in
  /// lockstep before step 0): a silent pair found is mended by making the participant anew, at
  /// most kMaxReopen times. Returns whether it did.
  bool mend_silent_pair(std::optional<Clock::time_point> flight);

  void linger();

  /// What the run was like, on stdout: what arrived from whom, what was refused, the
  /// neighbours lost and back, the loop's counters, latency and lateness (tests read them).
  void report();

  /// Another participant named like this agent's (bsw_agent_<id>) that started before it: its
  /// USER_DATA says when (started_ns=..., wall clock; an equal time goes to the smaller GUID; one
  /// that does not say counts as earlier). With `wait`, first gives discovery kClaimWait_ms to
  /// announce it: every participant of the project's profile announces itself each second
  /// (bearingswarm_qos.xml). Without, claimants found in flight are logged, once each.
  /// Records when every neighbour's truth and state writers, and a leader agent's reference
  /// writer, first matched this agent's readers (the time discovery took).
  void note_discovery();

  std::optional<Peer> claimant(bool wait);

  /// The header check of a sample claimed by agent `owner`, against this agent's own step. A
  /// lockstep --rejoin process receives the neighbours' histories, thousands of honest steps
  /// behind, and one that stalled hears its neighbours thousands ahead (rejoin_after_stall): their
  /// window is the whole run ([0, k_end]).
  std::optional<Reject> header(std::uint64_t sender, std::uint64_t step, double stamp, int owner) const;

  /// Something of neighbour n arrived: it is alive and has reached `step`. Call with inbox_.m held.
  void heard(size_t n, std::int64_t step);

  /// The neighbours' liveness, by the run policy's one rule (PeerWatch, run_policy.hpp): a lost
  /// neighbour's data stops reaching the links, which stop giving it to the controller
  /// max_age_periods later (link.hpp): (22) and (34) then run over the rest, or the follower
  /// holds (control.hpp). A lockstep no longer waits for it. A leader agent in lockstep judges
  /// its leader process by the same rule. Call with inbox_.m held, once a step and while waiting.
  void watch_neighbours();

  /// Lockstep: everything step `step` needs has arrived. Call with inbox_.m held.
  bool ready(std::uint64_t step) const;

  /// Real time: every neighbour's newest data (and a leader's reference) is of step `step` or
  /// later. Call with inbox_.m held.
  bool has_step(std::uint64_t step) const;

  /// Called by listeners with inbox_.m held: in lockstep the control thread is woken only once
  /// the step it waits for is complete (each wake-up is a context switch on a loaded machine).
  void wake_if_ready();

  /// Step k()'s messages: its truth for the neighbours' sensors, its state for their controllers.
  void publish(v1::LoopHealth health, bool final_status = false);

  /// What step k's controller measured (its inputs).
  void publish_measurements(std::int64_t k);

  /// A quadrotor's demands and what its airframe applied over step k (actuators.csv).
  void publish_actuators(std::int64_t k);

  void publish_status(v1::LoopHealth health, double stamp);

  /// The airframe record (--airframe-file), at the status period and at the end. A failure is
  /// said once and the flight goes on: the record only matters if this process dies.
  void keep_record();

  void maybe_status();

  /// The loop goes on at step k (jumping ahead, or skipping missed steps), its airframe taken off
  /// again or not.
  void jump_to(std::int64_t k, bool take_off_again);

  /// Real time: everything that arrived goes through the links, which decide what step k may use
  /// (the one stale rule, link.hpp), and the newest reference through the reference link. Under
  /// a common start every airframe's step k is the same instant, so a sample keeps its sender's
  /// step; otherwise its sender's stamp is placed on this agent's grid (same host: exact; across
  /// hosts: as good as the clock synchronization), and a reference is dated by its arrival. The
  /// sensor carries a neighbour's truth forward by its age. Call with inbox_.m held.
  void take_in(Clock::time_point start, bool common_start);

  /// Real time, a leader: says once when its reference has been missing for the run policy's
  /// loss (kLivenessTimeout_s: the leader process is lost), and when references come again.
  void say_reference_age();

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

}  // namespace bsw::agent

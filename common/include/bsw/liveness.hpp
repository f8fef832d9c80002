// Who is alive: the one definition of liveness (run_policy.hpp states it in full), used by the
// monitor's SwarmTracker for every agent, by each agent for its neighbours and its leader process,
// and by the leader process for its leader agents. DDS-free; times are seconds on the caller's
// steady clock.
#pragma once

#include <cstddef>
#include <vector>

namespace bsw {

constexpr double kLivenessTimeout_s = 2.0;
constexpr double kStatusPeriod_s = 0.5;
/// Who is alive, by the definition above: the one implementation, used by the monitor's
/// SwarmTracker for every agent and by each agent for its neighbours. Times are seconds on the
/// caller's steady clock. Not thread-safe.
class Liveness {
 public:
  explicit Liveness(size_t sources) : heard_(sources, -1.0), silent_s_(sources, 0.0) {}
  /// Something of source i arrived at `now`.
  void heard(size_t i, double now) {
    heard_[i] = now;
    silent_s_[i] = 0.0;
  }
  /// The judge polls: silence is counted up to now. Returns the part of the wall time since the
  /// last poll that does not count (beyond kStatusPeriod_s: the judge's own stall).
  double poll(double now);
  bool ever_heard(size_t i) const { return heard_[i] >= 0.0; }
  /// When source i was last heard (-1: never).
  double last_heard(size_t i) const { return heard_[i]; }
  /// Source i's silence at `now`, as the next poll will count it.
  double silence(size_t i, double now) const;
  bool alive(size_t i, double now) const { return ever_heard(i) && silence(i, now) < kLivenessTimeout_s; }
  /// The part of the time since the last poll that counts (at most kStatusPeriod_s).
  double counted_since_poll(double now) const;

 private:
  std::vector<double> heard_;
  std::vector<double> silent_s_;  // silence up to the last poll, counted over polls
  double last_poll_ = -1.0;
};

/// The peers a process waits for, judged by the rule above: an agent's neighbours, a leader
/// agent's leader process, the leader process's leader agents. A peer is lost once it was heard
/// and then stayed silent for kLivenessTimeout_s, or said it stopped before the run's end, unless
/// (lockstep) it gave the step at hand; the process flies on without it. It is back once it is
/// alive again and, in lockstep, what the step at hand needs of it has arrived: a lockstep waits
/// for it again only from a step it can still make (a replacement, bsw_agent --rejoin, joins
/// ahead of the swarm for that). A peer that
/// finished (stopped at the run's end, or landed) is neither waited for nor lost. Data older than
/// the link's max age is a different matter, judged per sample (link.hpp). Not thread-safe.
class PeerWatch {
 public:
  enum class Event { none, lost, stopped, back };
  PeerWatch(size_t peers, bool lockstep) : live_(peers), peers_(peers), lockstep_(lockstep) {}
  size_t size() const { return peers_.size(); }
  /// Something of peer i arrived at `now`.
  void heard(size_t i, double now) { live_.heard(i, now); }
  /// Peer i's status: it stopped before the run's end (`early`; cleared by a later status that
  /// does not say so), or it is done flying (`finished`, for good).
  void status(size_t i, bool early, bool finished);
  /// Counts silence up to `now`: once per round of judge() calls.
  double poll(double now) { return live_.poll(now); }
  /// Judges peer i at `now`. `step_here`: (lockstep) what the step at hand needs of peer i has
  /// arrived; in real time it is not asked for.
  Event judge(size_t i, double now, bool step_here);
  bool lost(size_t i) const { return peers_[i].lost; }
  bool finished(size_t i) const { return peers_[i].finished; }
  /// Waited for: neither lost nor finished.
  bool waited_for(size_t i) const { return !peers_[i].lost && !peers_[i].finished; }
  /// Counts peer i as lost from `now` without a judgement (a replacement that heard nothing of it).
  void mark_lost(size_t i, double now);
  /// When peer i was last found lost [s].
  double lost_at(size_t i) const { return peers_[i].lost_at; }
  const Liveness& liveness() const { return live_; }

 private:
  struct Peer {
    bool early = false, finished = false, lost = false;
    double lost_at = 0.0;
  };
  Liveness live_;
  std::vector<Peer> peers_;
  bool lockstep_;
};

}  // namespace bsw

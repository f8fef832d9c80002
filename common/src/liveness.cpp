#include "bsw/liveness.hpp"

#include <algorithm>

namespace bsw {

double Liveness::counted_since_poll(double now) const {
  return last_poll_ >= 0.0 && now > last_poll_ ? std::min(now - last_poll_, kStatusPeriod_s) : 0.0;
}

double Liveness::silence(size_t i, double now) const {
  // Counted up to the last poll, then as the next poll will count it; never more than the wall
  // time since it was heard.
  return std::min(silent_s_[i] + counted_since_poll(now), now - heard_[i]);
}

double Liveness::poll(double now) {
  double stalled = 0.0;
  if (last_poll_ >= 0.0 && now > last_poll_) {
    stalled = (now - last_poll_) - counted_since_poll(now);
    for (size_t i = 0; i < heard_.size(); ++i) {
      if (heard_[i] >= 0.0) silent_s_[i] = silence(i, now);
    }
  }
  last_poll_ = std::max(last_poll_, now);
  return stalled;
}


void PeerWatch::status(size_t i, bool early, bool finished) {
  peers_[i].early = early && !finished;
  peers_[i].finished = peers_[i].finished || finished;
}

void PeerWatch::mark_lost(size_t i, double now) {
  peers_[i].lost = true;
  peers_[i].lost_at = now;
}

PeerWatch::Event PeerWatch::judge(size_t i, double now, bool step_here) {
  Peer& p = peers_[i];
  if (p.finished) return Event::none;  // done flying: nothing to wait for, nothing lost
  const bool alive = live_.alive(i, now) && !p.early;
  // In lockstep a peer that gave the step at hand is not lost, silent or not: the leader process
  // sends nothing while it waits for its leader agents.
  if (!p.lost && live_.ever_heard(i) && !alive && !(lockstep_ && step_here)) {
    mark_lost(i, now);
    return p.early ? Event::stopped : Event::lost;
  }
  if (p.lost && alive && (!lockstep_ || step_here)) {
    p.lost = false;
    return Event::back;
  }
  return Event::none;
}

}  // namespace bsw

// The link: what a neighbour's broadcast and its truth (for the simulated sensor) go through on
// their way to one agent, and the one rule that decides whether that data is usable. Composed
// into AgentRuntime (one link per neighbour), the same object in the in-process simulator and in
// the agent process, so that missing and stale data are decided identically in both.
//
// Steps are control ticks on the receiver's grid. In-process, in lockstep and in real time under
// a common start, every agent's step k is the same instant, so a sample carries its sender's
// step. A real-time agent without a common start converts the sender's stamp to its own grid
// (agent.cpp).
//
// Today the link is perfect: it delivers everything it is given. Seeded drop, delay and bursts
// belong here.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "bsw/airframe.hpp"
#include "bsw/control.hpp"

namespace bsw {

/// Neighbour data older than this many control periods is never used, by a controller or by the
/// monitor (an agent whose newest truth is older is absent from a sample). The scenario's
/// `link: {max_age_periods}` overrides it.
constexpr int kDefaultMaxAgePeriods = 5;

struct LinkParams {
  int max_age_periods = kDefaultMaxAgePeriods;
};

/// The one stale rule: data sent at step `sent` is usable at step k.
inline bool usable_at(std::int64_t sent, std::int64_t k, int max_age_periods) {
  return sent <= k && k - sent <= max_age_periods;
}

template <class T> struct Stamped {
  std::int64_t step = 0;  ///< the control step the sender published it at
  T value{};
};

/// A small ring of samples in ascending steps: what a link holds of one stream. In order, as a
/// perfect link delivers, a delivery is one copy and a use moves an index.
template <class T> class StampedRing {
 public:
  static constexpr size_t kCapacity = 16;  // more than max_age + the steps a sender can run ahead
  size_t size() const { return count_; }
  const Stamped<T>& at(size_t i) const { return buf_[(head_ + i) & (kCapacity - 1)]; }
  /// Adds a sample (a repeated step replaces; out of order is sorted in; when full the oldest goes).
  void put(std::int64_t step, const T& v);
  bool contains(std::int64_t step) const;
  /// The newest sample at or before k; drops everything older. Null when there is none.
  const Stamped<T>* newest_until(std::int64_t k);

 private:
  Stamped<T>& slot(size_t i) { return buf_[(head_ + i) & (kCapacity - 1)]; }
  std::array<Stamped<T>, kCapacity> buf_{};
  size_t head_ = 0, count_ = 0;
};

class Link {
 public:
  explicit Link(const LinkParams& p = {}) : p_(p) {}
  const LinkParams& params() const { return p_; }

  /// The neighbour's truth and broadcast of step `step` arrive (any order; a repeat replaces).
  void deliver_truth(std::int64_t step, const RigidBodyState& x);
  void deliver_broadcast(std::int64_t step, const NeighborBroadcast& m);

  /// Both samples of step k have arrived (what a lockstep agent waits for).
  bool complete(std::int64_t k) const;
  /// The newest step of which both samples have arrived, or -1.
  std::int64_t newest() const;

  struct Use {
    const Stamped<RigidBodyState>* truth;
    const Stamped<NeighborBroadcast>* msg;
  };
  /// What step k may use: the newest truth and the newest broadcast sent at or before k, each
  /// usable_at k; nothing when either is missing or too old. Forgets what no step >= k can use.
  /// The pointers stay valid until the next delivery.
  std::optional<Use> use(std::int64_t k);

 private:
  LinkParams p_;
  StampedRing<RigidBodyState> truth_;
  StampedRing<NeighborBroadcast> msg_;
};

}  // namespace bsw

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

#include <cstdint>
#include <limits>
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

/// The samples of one stream that a link holds, each in the slot of its step modulo the number
/// of slots. There are enough for every step that can still be usable (max_age_periods + 1) and
/// for kAheadPeriods steps that a sender may run ahead of its receiver; a sample further ahead
/// takes the slot of an older one. A delivery is one copy, in any order; finding the newest
/// usable sample looks at max_age_periods + 1 slots at most, and at one when data come in time.
template <class T> class StepSlots {
 public:
  static constexpr int kAheadPeriods = 2;
  explicit StepSlots(int max_age_periods);
  /// Adds a sample; a repeated step replaces, a sample older than its slot's holder is dropped.
  void put(std::int64_t step, const T& v);
  /// The newest sample sent at or before k that is usable_at k, or null.
  const Stamped<T>* newest_usable(std::int64_t k) const;

 private:
  const Stamped<T>& slot(std::int64_t step) const { return slots_[static_cast<std::uint64_t>(step) & mask_]; }
  std::vector<Stamped<T>> slots_;
  std::uint64_t mask_;
  int max_age_;
};

class Link {
 public:
  explicit Link(const LinkParams& p = {}) : p_(p), truth_(p.max_age_periods), msg_(p.max_age_periods) {}
  const LinkParams& params() const { return p_; }

  /// The neighbour's truth and broadcast of step `step` arrive (any order; a repeat replaces).
  void deliver_truth(std::int64_t step, const RigidBodyState& x);
  void deliver_broadcast(std::int64_t step, const NeighborBroadcast& m);

  struct Use {
    const Stamped<RigidBodyState>* truth;
    const Stamped<NeighborBroadcast>* msg;
  };
  /// What step k may use: the newest truth and the newest broadcast sent at or before k, each
  /// usable_at k; nothing when either is missing or too old. The pointers stay valid until the
  /// next delivery.
  std::optional<Use> use(std::int64_t k) const;

 private:
  LinkParams p_;
  StepSlots<RigidBodyState> truth_;
  StepSlots<NeighborBroadcast> msg_;
};

}  // namespace bsw

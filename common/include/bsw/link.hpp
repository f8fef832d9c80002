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
// A link is perfect unless the scenario (`link:`) or the command line give it faults: a seeded
// loss of samples, independent or in bursts, and a delay of whole control periods. Each stream
// (the broadcast, and the truth that stands for the sensor's measurement) has its own draws.
// Which samples are lost is a function of the seed and the step alone, whatever order they come
// in: an agent process loses exactly those the in-process simulator loses, so the lockstep run
// stays equal to the in-process one, faults included.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "bsw/airframe.hpp"
#include "bsw/control.hpp"

namespace bsw {

/// Neighbour data older than this many control periods is never used, by a controller or by the
/// monitor (an agent whose newest truth is older is absent from a sample). The scenario's
/// `link: {max_age_periods}` overrides it.
constexpr int kDefaultMaxAgePeriods = 5;

/// Faults of a link, the same for both of its streams (each with its own draws).
struct LinkFaults {
  /// The long-run fraction of samples lost, in [0, 1).
  double drop = 0.0;
  /// 0: each sample is lost independently with probability `drop`. Otherwise the mean length of a
  /// burst of losses, in samples (a Gilbert channel: a bad state that loses every sample, left
  /// with probability 1/burst_length per step and entered so that `drop` of the steps are bad).
  double burst_length = 0.0;
  /// Every sample becomes usable this many control periods after it was sent.
  int delay_periods = 0;
  bool perfect() const { return drop == 0.0 && delay_periods == 0; }
};

struct LinkParams {
  int max_age_periods = kDefaultMaxAgePeriods;
  LinkFaults faults;
};

/// A window in which a stream loses everything sent: from at_s for for_s [s of the run's clock,
/// t_k = k / control_hz]. The scenario's `link.reference_outages` put them on the leaders'
/// reference (agent_loop.hpp, ReferenceLink): a leader process silent for a while, in the
/// simulator and in the agent process alike.
struct Outage {
  double at_s = 0.0;
  double for_s = 0.0;
  bool covers(std::int64_t step, double control_hz) const {
    const double t = static_cast<double>(step) / control_hz;
    return t >= at_s && t < at_s + for_s;
  }
};

/// A directed link whose faults are its own (the scenario's `link.edges`): agent `from`'s data,
/// its broadcast and its truth, on the way to agent `to` (agent ids, not indices).
struct EdgeLinkFaults {
  int from = 0;
  int to = 0;
  LinkFaults faults;
};

/// Why a link is not valid, and the field it is about (nothing when it is valid): drop in
/// [0, 1), burst_length 0 or at least max(1, drop / (1 - drop)), 0 <= delay_periods <=
/// max_age_periods.
struct LinkProblem {
  std::string field;
  std::string reason;
};
std::optional<LinkProblem> link_problem(const LinkParams& p);

/// The seed of the link that carries agent `sender_id`'s data to agent `receiver_id`.
std::uint64_t link_seed(std::uint64_t scenario_seed, int receiver_id, int sender_id);

/// Which samples of one stream a faulty link loses. lost(step) depends only on the seed and the
/// step: independent losses are a hash of both; the burst chain starts at step 0 and is advanced
/// over steps, not over calls (a step more than 64 behind the newest one asked for counts as
/// lost).
class LossProcess {
 public:
  LossProcess(const LinkFaults& f, std::uint64_t seed);
  bool lost(std::int64_t step);

 private:
  double uniform(std::int64_t step) const;
  std::uint64_t seed_;
  double drop_;
  double enter_bad_ = 0.0, leave_bad_ = 0.0;  // per step, bursts only
  bool bursts_;
  std::int64_t next_ = 0;     // the first step whose state is not yet drawn
  std::uint64_t history_ = 0; // bit i: step next_ - 1 - i was lost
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
  /// Samples are usable from delay_periods after they were sent to max_age_periods after.
  StepSlots(int max_age_periods, int delay_periods);
  /// Adds a sample; a repeated step replaces, a sample older than its slot's holder is dropped.
  void put(std::int64_t step, const T& v);
  /// The newest sample sent at or before k - delay_periods that is usable_at k, or null.
  const Stamped<T>* newest_usable(std::int64_t k) const;

 private:
  const Stamped<T>& slot(std::int64_t step) const { return slots_[static_cast<std::uint64_t>(step) & mask_]; }
  std::vector<Stamped<T>> slots_;
  std::uint64_t mask_;
  int max_age_;
  int delay_;
};

class Link {
 public:
  /// `seed`: link_seed() of the two agents, which the faults' draws come from.
  explicit Link(const LinkParams& p = {}, std::uint64_t seed = 0);
  const LinkParams& params() const { return p_; }

  /// The neighbour's truth and broadcast of step `step` arrive (any order; a repeat replaces),
  /// unless the link's faults lose them.
  void deliver_truth(std::int64_t step, const RigidBodyState& x) {
    snap_truth_ = nullptr;
    if (!faulty_ || !truth_loss_.lost(step)) truth_.put(step, x);
  }
  void deliver_broadcast(std::int64_t step, const NeighborBroadcast& m) {
    snap_truth_ = nullptr;
    if (!faulty_ || !msg_loss_.lost(step)) msg_.put(step, m);
  }

  /// In-process delivery of the sender's step-`step` snapshot: the caller guarantees that x and m
  /// stay valid and unchanged until this link's next delivery (the in-process simulator's arrays of
  /// step k, which it rewrites only after every agent has stepped). A perfect link keeps the
  /// pointers, so that a swarm of thousands copies nothing per step; a faulty one copies, as
  /// deliver_truth and deliver_broadcast do. Feed a link one way or the other.
  void deliver_snapshot(std::int64_t step, const RigidBodyState& x, const NeighborBroadcast& m) {
    if (faulty_) {
      deliver_truth(step, x);
      deliver_broadcast(step, m);
      return;
    }
    snap_step_ = step;
    snap_truth_ = &x;
    snap_msg_ = &m;
  }

  template <class T> struct Sample {
    std::int64_t step;  ///< the control step it was sent at
    const T* value;
  };
  struct Use {
    Sample<RigidBodyState> truth;
    Sample<NeighborBroadcast> msg;
  };
  /// What step k may use: the newest truth and the newest broadcast sent at or before
  /// k - delay_periods, each usable_at k; nothing when either is missing or too old. The pointers
  /// stay valid until the next delivery.
  std::optional<Use> use(std::int64_t k) const;

 private:
  LinkParams p_;
  bool faulty_;
  std::int64_t snap_step_ = 0;  // deliver_snapshot's, when snap_truth_ is set
  const RigidBodyState* snap_truth_ = nullptr;
  const NeighborBroadcast* snap_msg_ = nullptr;
  LossProcess truth_loss_, msg_loss_;
  StepSlots<RigidBodyState> truth_;
  StepSlots<NeighborBroadcast> msg_;
};

}  // namespace bsw

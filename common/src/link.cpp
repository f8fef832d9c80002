#include "bsw/link.hpp"

#include "bsw/rng.hpp"

#include <algorithm>

namespace bsw {

namespace {
constexpr std::int64_t kEmpty = std::numeric_limits<std::int64_t>::min();

std::uint64_t slot_count(int max_age_periods) {
  std::uint64_t n = 1;
  while (n < static_cast<std::uint64_t>(std::max(0, max_age_periods)) + 1 + StepSlots<int>::kAheadPeriods) n <<= 1;
  return n;
}
}  // namespace

template <class T>
StepSlots<T>::StepSlots(int max_age_periods, int delay_periods)
    : slots_(slot_count(max_age_periods), Stamped<T>{kEmpty, T{}}),
      mask_(slots_.size() - 1),
      max_age_(max_age_periods),
      delay_(delay_periods) {}

template <class T> void StepSlots<T>::put(std::int64_t step, const T& v) {
  Stamped<T>& s = slots_[static_cast<std::uint64_t>(step) & mask_];
  if (s.step > step) return;  // a newer sample holds the slot
  s.step = step;
  s.value = v;
}

template <class T> const Stamped<T>* StepSlots<T>::newest_usable(std::int64_t k) const {
  for (std::int64_t sent = k - delay_; usable_at(sent, k, max_age_); --sent) {
    const Stamped<T>& s = slot(sent);
    if (s.step == sent) return &s;
  }
  return nullptr;
}

template class StepSlots<RigidBodyState>;
template class StepSlots<NeighborBroadcast>;

std::optional<LinkProblem> link_problem(const LinkParams& p) {
  const LinkFaults& f = p.faults;
  if (p.max_age_periods < 0) return LinkProblem{"link.max_age_periods", "must be 0 or more"};
  if (!(f.drop >= 0.0 && f.drop < 1.0)) return LinkProblem{"link.drop", "must be in [0, 1)"};
  if (!(f.burst_length == 0.0 || f.burst_length >= 1.0)) {
    return LinkProblem{"link.burst_length", "must be 0 (independent losses) or a mean burst of at least 1 sample"};
  }
  if (f.burst_length > 0.0 && f.burst_length < f.drop / (1.0 - f.drop)) {
    return LinkProblem{"link.burst_length", "too short for this drop rate: bursts must last at least drop / (1 - drop) = " +
                                                std::to_string(f.drop / (1.0 - f.drop)) + " samples on average"};
  }
  if (f.delay_periods < 0) return LinkProblem{"link.delay_periods", "must be 0 or more"};
  if (f.delay_periods > p.max_age_periods) {
    return LinkProblem{"link.delay_periods", "exceeds link.max_age_periods (" + std::to_string(p.max_age_periods) +
                                                 "): every sample would be too old to use"};
  }
  return std::nullopt;
}

std::uint64_t link_seed(std::uint64_t scenario_seed, int receiver_id, int sender_id) {
  SplitMix64 g(scenario_seed, 0x4C494E4B00000000ULL ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(receiver_id)) << 32) ^
                                  static_cast<std::uint32_t>(sender_id));
  return g.next();
}

LossProcess::LossProcess(const LinkFaults& f, std::uint64_t seed)
    : seed_(seed), drop_(f.drop), bursts_(f.burst_length > 0.0 && f.drop > 0.0) {
  if (bursts_) {
    leave_bad_ = 1.0 / f.burst_length;
    enter_bad_ = leave_bad_ * f.drop / (1.0 - f.drop);  // the chain spends `drop` of its steps bad
  }
}

double LossProcess::uniform(std::int64_t step) const {
  return SplitMix64(seed_, static_cast<std::uint64_t>(step)).uniform01();
}

bool LossProcess::lost(std::int64_t step) {
  if (drop_ == 0.0) return false;
  if (!bursts_) return step < 0 || uniform(step) < drop_;
  if (step < 0) return true;
  // The chain starts good at step 0 and is drawn step by step up to `step`.
  while (next_ <= step) {
    const bool was_bad = (history_ & 1U) != 0 && next_ > 0;
    const double u = uniform(next_);
    const bool bad = was_bad ? u >= leave_bad_ : u < enter_bad_;
    history_ = (history_ << 1) | (bad ? 1U : 0U);
    ++next_;
  }
  const std::int64_t back = next_ - 1 - step;
  return back >= 64 || ((history_ >> back) & 1U) != 0;
}

Link::Link(const LinkParams& p, std::uint64_t seed)
    : p_(p),
      faulty_(!p.faults.perfect()),
      truth_loss_(p.faults, SplitMix64(seed, 1).next()),
      msg_loss_(p.faults, SplitMix64(seed, 2).next()),
      truth_(p.max_age_periods, p.faults.delay_periods),
      msg_(p.max_age_periods, p.faults.delay_periods) {}


std::optional<Link::Use> Link::use(std::int64_t k) const {
  if (snap_truth_ != nullptr) {
    if (!usable_at(snap_step_, k, p_.max_age_periods)) return std::nullopt;
    return Use{{snap_step_, snap_truth_}, {snap_step_, snap_msg_}};
  }
  const Stamped<RigidBodyState>* t = truth_.newest_usable(k);
  const Stamped<NeighborBroadcast>* m = msg_.newest_usable(k);
  if (t == nullptr || m == nullptr) return std::nullopt;
  return Use{{t->step, &t->value}, {m->step, &m->value}};
}

}  // namespace bsw

#include "bsw/link.hpp"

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
StepSlots<T>::StepSlots(int max_age_periods)
    : slots_(slot_count(max_age_periods), Stamped<T>{kEmpty, T{}}),
      mask_(slots_.size() - 1),
      max_age_(max_age_periods) {}

template <class T> void StepSlots<T>::put(std::int64_t step, const T& v) {
  Stamped<T>& s = slots_[static_cast<std::uint64_t>(step) & mask_];
  if (s.step > step) return;  // a newer sample holds the slot
  s.step = step;
  s.value = v;
}

template <class T> const Stamped<T>* StepSlots<T>::newest_usable(std::int64_t k) const {
  for (std::int64_t sent = k; usable_at(sent, k, max_age_); --sent) {
    const Stamped<T>& s = slot(sent);
    if (s.step == sent) return &s;
  }
  return nullptr;
}

template class StepSlots<RigidBodyState>;
template class StepSlots<NeighborBroadcast>;

void Link::deliver_truth(std::int64_t step, const RigidBodyState& x) { truth_.put(step, x); }
void Link::deliver_broadcast(std::int64_t step, const NeighborBroadcast& m) { msg_.put(step, m); }

std::optional<Link::Use> Link::use(std::int64_t k) const {
  const Stamped<RigidBodyState>* t = truth_.newest_usable(k);
  const Stamped<NeighborBroadcast>* m = msg_.newest_usable(k);
  if (t == nullptr || m == nullptr) return std::nullopt;
  return Use{t, m};
}

}  // namespace bsw

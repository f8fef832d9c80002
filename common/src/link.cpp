#include "bsw/link.hpp"

namespace bsw {

template <class T> void StampedRing<T>::put(std::int64_t step, const T& v) {
  if (count_ == 0 || at(count_ - 1).step < step) {  // the usual case: steps arrive in order
    if (count_ == kCapacity) head_ = (head_ + 1) & (kCapacity - 1), --count_;
    slot(count_) = {step, v};
    ++count_;
    return;
  }
  size_t i = count_;
  while (i > 0 && at(i - 1).step > step) --i;
  if (i > 0 && at(i - 1).step == step) {
    slot(i - 1).value = v;
    return;
  }
  if (i == 0 && count_ == kCapacity) return;  // older than everything kept, and no room
  if (count_ == kCapacity) head_ = (head_ + 1) & (kCapacity - 1), --count_, --i;
  for (size_t j = count_; j > i; --j) slot(j) = slot(j - 1);
  slot(i) = {step, v};
  ++count_;
}

template <class T> bool StampedRing<T>::contains(std::int64_t step) const {
  for (size_t i = count_; i > 0; --i) {
    if (at(i - 1).step == step) return true;
    if (at(i - 1).step < step) return false;
  }
  return false;
}

template <class T> const Stamped<T>* StampedRing<T>::newest_until(std::int64_t k) {
  size_t i = count_;
  while (i > 0 && at(i - 1).step > k) --i;
  if (i == 0) return nullptr;
  head_ = (head_ + i - 1) & (kCapacity - 1);  // everything older can never be used again
  count_ -= i - 1;
  return &at(0);
}

template class StampedRing<RigidBodyState>;
template class StampedRing<NeighborBroadcast>;

void Link::deliver_truth(std::int64_t step, const RigidBodyState& x) { truth_.put(step, x); }
void Link::deliver_broadcast(std::int64_t step, const NeighborBroadcast& m) { msg_.put(step, m); }
bool Link::complete(std::int64_t k) const { return truth_.contains(k) && msg_.contains(k); }

std::int64_t Link::newest() const {
  for (size_t i = truth_.size(); i > 0; --i) {
    if (msg_.contains(truth_.at(i - 1).step)) return truth_.at(i - 1).step;
  }
  return -1;
}

std::optional<Link::Use> Link::use(std::int64_t k) {
  const Stamped<RigidBodyState>* t = truth_.newest_until(k);
  const Stamped<NeighborBroadcast>* m = msg_.newest_until(k);
  if (t == nullptr || m == nullptr || !usable_at(t->step, k, p_.max_age_periods) || !usable_at(m->step, k, p_.max_age_periods)) {
    return std::nullopt;
  }
  return Use{t, m};
}

}  // namespace bsw

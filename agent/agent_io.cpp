#include "agent_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include <spdlog/spdlog.h>

#include "bsw/airframe_record.hpp"
#include "bsw/realtime.hpp"
#include "dds/convert.hpp"

namespace bsw::agent {

namespace {

/// A replacement (--rejoin) does not take the first free participant id: that is the dead
/// process's, whose ports its peers still hold for the participant they have not yet forgotten
/// (its lease), and in real time some of them then never matched the replacement. It takes one
/// of the ids above those Fast DDS hands out first (100 + id % 20; ports stay within the domain's).
ParticipantOptions participant_options(const Options& opt, const std::string& name, long long started_ns) {
  ParticipantOptions p = opt.participant(name, "started_ns=" + std::to_string(started_ns));
  if (opt.rejoin) p.participant_id = 100 + opt.id % 20;
  return p;
}

}  // namespace

AgentIo::AgentIo(const Options& opt, const Scenario& s, int index, const RigidBodyState& initial)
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

std::int64_t AgentIo::k() const { return loop_.k(); }

void AgentIo::open_endpoints() {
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
  open_leader_and_command_readers();
}

void AgentIo::open_leader_and_command_readers() {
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

void AgentIo::reopen() {
  dds_.reset();
  dds_ = std::make_unique<Participant>(participant_options(opt_, name_, started_ns_));
  peers_seen_ = 0;
  pair_matched_.clear();
  open_endpoints();
}

std::string AgentIo::silent_pair(double* wait_s) {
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

void AgentIo::note_slow_pairs() {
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

bool AgentIo::mend_silent_pair(std::optional<Clock::time_point> flight) {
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

void AgentIo::linger() {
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

void AgentIo::report() {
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

void AgentIo::note_discovery() {
  if (discovered_at_ != Clock::time_point{}) return;
  for (size_t k = 0; k < truth_r_.size(); ++k) {
    if (truth_r_[k].matched() == 0 || state_r_[k].matched() == 0) return;
  }
  if (rt_.role() == Role::leader && ref_r_.matched() == 0) return;
  discovered_at_ = Clock::now();
}

std::optional<Peer> AgentIo::claimant(bool wait) {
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

std::optional<Reject> AgentIo::header(std::uint64_t sender, std::uint64_t step, double stamp, int owner) const {
  const bool open = lockstep_ && (opt_.rejoin || open_window_.load(std::memory_order_relaxed));
  return gate_.header(sender, step, stamp, owner, open ? -1 : k_now_.load(std::memory_order_relaxed));
}

void AgentIo::heard(size_t n, std::int64_t step) {
  inbox_.peers.heard(n, steady_s());
  inbox_.slots[n].newest = std::max(inbox_.slots[n].newest, step);
}

void AgentIo::watch_neighbours() {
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

bool AgentIo::ready(std::uint64_t step) const {
  for (size_t n = 0; n < inbox_.slots.size(); ++n) {
    const auto& slot = inbox_.slots[n];
    if (!inbox_.peers.lost(n) && (!slot.truth.count(step) || !slot.msg.count(step))) return false;
  }
  return rt_.role() != Role::leader || inbox_.ref.count(step) > 0 || inbox_.leader_process.lost(0);
}

bool AgentIo::has_step(std::uint64_t step) const {
  for (size_t n = 0; n < inbox_.slots.size(); ++n) {
    const auto& slot = inbox_.slots[n];
    if (inbox_.peers.lost(n)) continue;  // not waited for
    if (slot.truth.empty() || slot.msg.empty() || slot.truth.rbegin()->first < step || slot.msg.rbegin()->first < step) return false;
  }
  return rt_.role() != Role::leader || (!inbox_.ref.empty() && inbox_.ref.rbegin()->first >= step);
}

void AgentIo::wake_if_ready() {
  if (!lockstep_ || ready(waiting_for_.load(std::memory_order_relaxed))) inbox_.cv.notify_one();
}

void AgentIo::publish(v1::LoopHealth health, bool final_status) {
  const double stamp = lockstep_ ? tick_time(k(), s_.rates.control_hz) : unix_now_s();
  const auto step = static_cast<std::uint64_t>(k());
  fill_truth(truth_msg_, opt_.id, step, stamp, rt_.truth());
  if (!truth_w_.write(truth_msg_)) ++write_failures_;
  fill_state(state_msg_, opt_.id, step, stamp, rt_.truth(), rt_.broadcast(), health);
  if (!state_w_.write(state_msg_)) ++write_failures_;
  if (final_status) publish_status(health, stamp);
}

void AgentIo::publish_measurements(std::int64_t k) {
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

void AgentIo::publish_actuators(std::int64_t k) {
  const std::optional<ActuatorSample> a = rt_.actuators();
  if (!a) return;
  fill_actuators(actuators_msg_, opt_.id, static_cast<std::uint64_t>(k), lockstep_ ? tick_time(k, s_.rates.control_hz) : unix_now_s(), *a);
  if (!actuators_w_.write(actuators_msg_)) ++write_failures_;
}

void AgentIo::publish_status(v1::LoopHealth health, double stamp) {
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

void AgentIo::keep_record() {
  if (opt_.airframe_file.empty()) return;
  try {
    write_record_file(opt_.airframe_file, AirframeRecord{opt_.id, k(), rt_.truth()});
  } catch (const std::exception& e) {
    if (!record_failed_) spdlog::warn("agent {}: {} (the flight goes on)", opt_.id, e.what());
    record_failed_ = true;
  }
}

void AgentIo::maybe_status() {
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

void AgentIo::jump_to(std::int64_t k, bool take_off_again) {
  loop_.jump_to(k, take_off_again);
  k_now_.store(loop_.k(), std::memory_order_relaxed);
}

void AgentIo::take_in(Clock::time_point start, bool common_start) {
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

void AgentIo::say_reference_age() {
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

}  // namespace bsw::agent

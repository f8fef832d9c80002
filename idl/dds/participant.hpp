// Thin RAII layer over Fast DDS shared by the agent, leader and monitor processes: one
// participant with a publisher and a subscriber, QoS from the project's XML profiles, and typed
// writers and readers of the registry's topics (topics.hpp). Nothing here does control math.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "dds/security.hpp"
#include "dds/topics.hpp"

namespace bsw::dds {

/// The RTPS port rule (the DDSI-RTPS specification's well-known ports, Fast DDS's defaults, which
/// the project's QoS file keeps): a domain's ports are kPortBase + kDomainIdGain * domain +
/// [0, kDomainIdGain), and within them a participant's are offset by kParticipantIdGain * its id.
/// The one statement of the rule: the executables print it (--describe, node.hpp) for the
/// launcher and the tests.
struct PortRule {
  static constexpr int kPortBase = 7400;
  static constexpr int kDomainIdGain = 250;
  static constexpr int kParticipantIdGain = 2;
  static constexpr int kOffsetMetaMulticast = 0;   ///< d0: discovery, multicast
  static constexpr int kOffsetMetaUnicast = 10;    ///< d1: discovery, unicast
  static constexpr int kOffsetUserMulticast = 1;   ///< d2: user data, multicast
  static constexpr int kOffsetUserUnicast = 11;    ///< d3: user data, unicast
  /// The highest domain id Fast DDS accepts with this rule (its ports must fit in 16 bits).
  static constexpr int kMaxDomain = 232;

  static constexpr int domain_base(int domain) { return kPortBase + kDomainIdGain * domain; }
  /// A participant's discovery unicast port (d1); its user-data unicast port (d3) is the next one.
  /// Fast DDS's shared-memory transport names its segments after the same ports.
  static constexpr int meta_unicast(int domain, int participant_id) {
    return domain_base(domain) + kOffsetMetaUnicast + kParticipantIdGain * participant_id;
  }
};

/// Whether discovery announces the TypeObject of the registered type type_name. Not when the type
/// holds a sequence, array or map of a constructed type (a struct, an enum), at any depth, as
/// Measurements holds its sequence<NeighborMeasurement, 64>: a Fast DDS 2.9 participant that
/// receives such a TypeObject dereferences a null element identifier while it builds a dynamic
/// type from it (TypeObjectFactory::is_type_identifier_complete, called from
/// PDP::check_and_notify_type_discovery; eProsima/Fast-DDS#3296) and dies with SIGSEGV. Every
/// tool on the domain, a Discovery Server included, is such a participant. Not either for a type
/// without a complete TypeObject.
bool announces_type_object(const std::string& type_name);

struct ParticipantOptions {
  int domain = 0;
  std::string qos_file;   ///< the QoS profiles to load (node.hpp: default_qos_file())
  std::string name = "bearingswarm";
  Timing timing = Timing::realtime;  ///< picks each endpoint's profile from the registry
  std::string user_data;  ///< announced with the participant (USER_DATA), read by peers()
  int participant_id = -1;  ///< the RTPS participant id (its ports); -1: the first free one
  Credentials security;     ///< DDS-Security's credentials (security.hpp); none: security off
};

/// The first RTPS participant id in [first, last] whose shared-memory ports on `domain` have no
/// file in /dev/shm (PortRule::meta_unicast and the port after it), -1
/// when none is free. A participant killed with SIGKILL leaves its ports' files behind, pinned by
/// the peers that had opened them, and a new participant on the same id is not matched by all of
/// them until their lease of the dead one expires (20 s): a short-lived process (bsw_command)
/// takes an id nobody used since.
int unpinned_participant_id(int domain, int first, int last);

/// Another participant on the domain, as discovery announced it.
struct Peer {
  std::string name;       ///< its participant name
  std::string user_data;  ///< its USER_DATA, as text
  std::string guid;       ///< its GUID prefix, printed
  std::chrono::steady_clock::time_point discovered;  ///< when discovery first announced it
};

/// DDS-Security under Fast DDS 2.9.1: two secured participants created close together may never
/// complete their handshake. Neither logs an error; each keeps announcing itself (its SPDP
/// announcements are not protected), and no endpoint of one ever matches the other's: a "silent
/// pair" (docs/security.md; how often: BENCHMARKS.md, "DDS-Security"). A fresh participant (a
/// new GUID) starts a fresh handshake, so a process that finds a silent pair before its flight
/// makes its participant anew. Whether the newest of the peers `instances` (one process's
/// participants, as peers_named() lists them) has been known for `after` without any of its
/// endpoints matched to this participant's (`matched_any`).
bool silent_peer(const std::vector<Peer>& instances, bool matched_any, std::chrono::steady_clock::time_point now,
                 std::chrono::steady_clock::duration after);
/// A peer known this long with none of its endpoints matched is a silent pair. The wait must
/// exceed the slowest handshake that does complete, which grows when many participants
/// handshake at once: a participant made anew for a pair that was merely slow costs every one of
/// its pairs a handshake again and can set others off. 8 s is above every completed handshake
/// measured with 16 UAVs (BENCHMARKS.md, "Faults measured by the tests", "The silent-pair wait").
constexpr double kSilentPair_s = 8.0;
/// A participant can be silent with most of its peers at once; each peer then sees one silent
/// pair. If every peer made itself anew at the same moment, the new participants could pair
/// silently again. So the process that watches waits the longer, up to kSilentPairSpread_s more,
/// the fewer of the peers it watches are silent: the participant silent with most is made anew,
/// and first, and its new participant (discovered anew) restarts the others' count. Each process
/// also waits kSilentPairStep_s more per rank (agents by their index in the scenario, the monitor
/// after every agent), so that no two decide at the same instant.
constexpr double kSilentPairSpread_s = 6.0;
constexpr double kSilentPairStep_s = 0.25;
/// A silent pair is mended by making the participant anew at most this often per process, and in
/// real time only while the common start is at least kReopenLead_s away (a fresh participant
/// needs its handshakes, with every peer at once).
constexpr int kMaxReopen = 4;
constexpr double kReopenLead_s = 6.0;

/// One peer a process watches for a silent pair: what it is ("neighbour 3"), its participants
/// (peers_named) and whether any of its endpoints matched this process's.
struct WatchedPeer {
  std::string what;
  std::vector<Peer> instances;
  bool matched = false;
};
/// Which of the `watched` peers, if any, a process of rank `rank` whose participant was made at
/// `opened` mends now, by the waits above (its wait in *wait_s); nullptr when none.
const WatchedPeer* silent_pair_to_mend(const std::vector<WatchedPeer>& watched, int rank, std::chrono::steady_clock::time_point opened,
                                       std::chrono::steady_clock::time_point now, double* wait_s);

template <class T> class Writer;
template <class T> class Reader;

/// One DomainParticipant with one Publisher and one Subscriber. Throws std::runtime_error when an
/// entity cannot be created; deletes everything it created in its destructor.
class Participant {
 public:
  explicit Participant(const ParticipantOptions& opt);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// The writer of topic K for agent `id` (kSwarmWide for command and summary), with the
  /// registry's profile for this participant's clock.
  template <Topic K> Writer<WireType<K>> writer(int id) {
    return writer_named<K>(topic_name(K, id), profile(K, timing_, Endpoint::writer));
  }
  /// A reader of topic K for agent `id`; on_data(reader) is called from the middleware's thread
  /// whenever samples are available. `e`: Endpoint::monitor for the monitor's deep histories.
  /// `history`: false takes the profile with VOLATILE durability, so that a transient-local
  /// writer sends this reader only what it writes from now on (a process that joins a flying
  /// lockstep ahead of its peers, bsw_agent --rejoin, has no use for thousands of past steps,
  /// and their replay would hold up the new ones).
  template <Topic K>
  Reader<WireType<K>> reader(int id, std::function<void(const Reader<WireType<K>>&)> on_data = {},
                             Endpoint e = Endpoint::reader, bool history = true) {
    return reader_named<K>(topic_name(K, id), profile(K, timing_, e), std::move(on_data), history);
  }
  /// Endpoints of K's wire type on a topic outside the registry (benchmarks, tests).
  template <Topic K> Writer<WireType<K>> writer_named(const std::string& topic, const char* profile);
  template <Topic K>
  Reader<WireType<K>> reader_named(const std::string& topic, const char* profile,
                                   std::function<void(const Reader<WireType<K>>&)> on_data = {}, bool history = true);

  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }
  /// The other participants that discovery has announced and not yet seen leave (removed, or
  /// dropped when their lease expired: Fast DDS's default lease is 20 s), named `name`.
  std::vector<Peer> peers_named(const std::string& name) const;
  /// Counts discovery's changes to the peers (one atomic load: cheap enough for a control loop
  /// that asks peers_named() only when it has moved).
  std::uint64_t peers_changes() const;
  /// This participant's GUID prefix, printed as Peer::guid is.
  std::string guid() const;
  Timing timing() const { return timing_; }

 private:
  eprosima::fastdds::dds::Topic* topic(const std::string& name, eprosima::fastdds::dds::TypeSupport type);
  eprosima::fastdds::dds::DataWriter* make_writer(eprosima::fastdds::dds::Topic* t, const std::string& profile);
  eprosima::fastdds::dds::DataReader* make_reader(eprosima::fastdds::dds::Topic* t, const std::string& profile,
                                                  eprosima::fastdds::dds::DataReaderListener* listener, bool history);

  class Listener;
  class Discovery;
  Timing timing_;
  std::unique_ptr<Discovery> discovery_;  // outlives participant_, whose listener it is
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::vector<std::unique_ptr<Listener>> listeners_;
};

/// A typed writer; copies are handles to the same DataWriter, owned by the Participant.
template <class T> class Writer {
 public:
  Writer() = default;
  explicit Writer(eprosima::fastdds::dds::DataWriter* w) : w_(w) {}
  bool write(const T& sample) const { return w_->write(const_cast<T*>(&sample)); }
  int matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    w_->get_publication_matched_status(st);
    return st.current_count;
  }
  /// Blocks until every matched reliable reader acknowledged everything written, or timeout.
  bool flush(double timeout_s) const {
    return w_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(timeout_s)) == ReturnCode_t::RETCODE_OK;
  }
  explicit operator bool() const { return w_ != nullptr; }

 private:
  eprosima::fastdds::dds::DataWriter* w_ = nullptr;
};

/// A typed reader; copies are handles to the same DataReader, owned by the Participant.
template <class T> class Reader {
 public:
  Reader() = default;
  explicit Reader(eprosima::fastdds::dds::DataReader* r) : r_(r) {}
  /// Takes every available sample, calling f(sample) for each valid one; returns the count.
  /// Not reentrant per thread: the sample buffer is reused (constructing generated types is slow).
  template <class F> int take_each(F&& f) const {
    thread_local T sample;
    eprosima::fastdds::dds::SampleInfo info;
    int n = 0;
    while (r_->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) {
        f(static_cast<const T&>(sample));
        ++n;
      }
    }
    return n;
  }
  int matched() const {
    eprosima::fastdds::dds::SubscriptionMatchedStatus st;
    r_->get_subscription_matched_status(st);
    return st.current_count;
  }
  explicit operator bool() const { return r_ != nullptr; }

 private:
  eprosima::fastdds::dds::DataReader* r_ = nullptr;
};

class Participant::Listener : public eprosima::fastdds::dds::DataReaderListener {
 public:
  explicit Listener(std::function<void(eprosima::fastdds::dds::DataReader*)> f) : f_(std::move(f)) {
    made_.store(true, std::memory_order_release);
  }
  void on_data_available(eprosima::fastdds::dds::DataReader* r) override {
    // What the creating thread wrote before it made this listener happens before the callback.
    // Fast DDS hands the listener over to its threads under its own locks already; this makes the
    // order visible to a ThreadSanitizer build, which does not see those (tests/tsan.supp).
    (void)made_.load(std::memory_order_acquire);
    f_(r);
  }

 private:
  std::function<void(eprosima::fastdds::dds::DataReader*)> f_;
  std::atomic<bool> made_{false};
};

template <Topic K> Writer<WireType<K>> Participant::writer_named(const std::string& name, const char* profile) {
  using P = typename Wire<K>::pubsub;
  return Writer<WireType<K>>(make_writer(topic(name, eprosima::fastdds::dds::TypeSupport(new P())), profile));
}

template <Topic K>
Reader<WireType<K>> Participant::reader_named(const std::string& name, const char* profile,
                                              std::function<void(const Reader<WireType<K>>&)> on_data, bool history) {
  using T = WireType<K>;
  using P = typename Wire<K>::pubsub;
  Listener* l = nullptr;
  if (on_data) {
    listeners_.push_back(std::make_unique<Listener>(
        [f = std::move(on_data)](eprosima::fastdds::dds::DataReader* r) { f(Reader<T>(r)); }));
    l = listeners_.back().get();
  }
  return Reader<T>(make_reader(topic(name, eprosima::fastdds::dds::TypeSupport(new P())), profile, l, history));
}

}  // namespace bsw::dds

// bsw_probe_participant: a plain Fast DDS participant, as a third-party tool would create one
// (default QoS, no project profile), that joins a running swarm's domain and reports what
// discovery told it: the writers and readers of the swarm's topics (names beginning "bsw/"), and
// which of them announced a TypeObject, and the types its listener was told it discovered
// (on_type_discovery). With --register-types it first registers the project's generated types,
// as an application built on idl/bearingswarm.idl would. With --super-client it discovers through
// a Discovery Server instead of multicast.
//
// Its participant QoS is the default one, so FASTRTPS_DEFAULT_PROFILES_FILE can give it an
// identity of a secured swarm (DIR/<identity>/fastdds_profile.xml), as it would any Fast DDS
// application. With --read-all it subscribes to every bsw/ topic it discovers a writer of and
// counts the samples it reads; with --try-write TOPIC it tries to create a writer on TOPIC (it
// writes nothing) and reports whether the middleware refused it and how many readers matched it.
//
// It ends after --seconds, or 1 s after it has seen --expect-writers writers, and prints one line
//   probe: participants P writers W readers R typeobjects T types_discovered D topics_read K samples S
// (T: the writers' topics whose discovery data held a complete TypeObject; K, S: --read-all's
// topics with at least one sample, and the samples), then one line per discovered type, one per
// topic with a TypeObject, and
//   read <topic> <samples>                  for each topic --read-all subscribed to
//   write <topic> refused|matched <readers> for each --try-write (the most readers matched at once)
// Exit 0 when --expect-writers writers were seen (or none was asked for), 1 otherwise. A crash of
// Fast DDS in discovery shows as a signal exit status.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/types/DynamicType.h>

#include "bearingswarm.h"
#include "bearingswarmPubSubTypes.h"
#include "dds/topics.hpp"

using namespace eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
namespace v1 = bearingswarm::v1;

namespace {

bool ours(const std::string& topic) { return topic.rfind("bsw/", 0) == 0; }

std::string guid_text(const rtps::GUID_t& g) {
  std::string s;
  char b[4];
  for (auto o : g.guidPrefix.value) { std::snprintf(b, sizeof b, "%02x", o); s += b; }
  for (auto o : g.entityId.value) { std::snprintf(b, sizeof b, "%02x", o); s += b; }
  return s;
}

class Counter : public DomainParticipantListener {
 public:
  void on_participant_discovery(DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) return;
    std::lock_guard<std::mutex> lock(m_);
    participants_.insert(guid_text(info.info.m_guid));
  }
  void on_publisher_discovery(DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    if (info.status != rtps::WriterDiscoveryInfo::DISCOVERED_WRITER || !ours(info.info.topicName().to_string())) return;
    std::lock_guard<std::mutex> lock(m_);
    writers_.insert(guid_text(info.info.guid()));
    topics_[info.info.topicName().to_string()] = info.info.typeName().to_string();
    // has_type() only says the proxy holds a TypeObject member, which a reused proxy always does.
    if (info.info.has_type() && info.info.type().m_type_object._d() == eprosima::fastrtps::types::EK_COMPLETE)
      with_type_object_.insert(info.info.topicName().to_string());
    n_writers_ = writers_.size();
  }
  void on_subscriber_discovery(DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    if (info.status != rtps::ReaderDiscoveryInfo::DISCOVERED_READER || !ours(info.info.topicName().to_string())) return;
    std::lock_guard<std::mutex> lock(m_);
    readers_.insert(guid_text(info.info.guid()));
  }
  void on_type_discovery(DomainParticipant*, const rtps::SampleIdentity&, const eprosima::fastrtps::string_255& topic,
                         const eprosima::fastrtps::types::TypeIdentifier*, const eprosima::fastrtps::types::TypeObject* object,
                         eprosima::fastrtps::types::DynamicType_ptr dyn_type) override {
    std::lock_guard<std::mutex> lock(m_);
    // What the tool learns: the members the TypeObject lists, and those of the DynamicType Fast
    // DDS builds from it (a member whose type it has not been given is left out).
    std::size_t listed = 0;
    if (object != nullptr && object->_d() == eprosima::fastrtps::types::EK_COMPLETE &&
        object->complete()._d() == eprosima::fastrtps::types::TK_STRUCTURE) {
      listed = object->complete().struct_type().member_seq().size();
    }
    types_.insert(dyn_type ? dyn_type->get_name() + ": TypeObject " + std::to_string(listed) + " members, DynamicType " +
                                 std::to_string(dyn_type->get_members_count()) + " members"
                           : "? on " + topic.to_string());
  }
  std::size_t writers() const { return n_writers_.load(); }
  /// The topics of the bsw/ writers discovered so far, with their type names.
  std::map<std::string, std::string> topics() const {
    std::lock_guard<std::mutex> lock(m_);
    return topics_;
  }
  void print(std::size_t topics_read, std::size_t samples) const {
    std::lock_guard<std::mutex> lock(m_);
    std::printf("probe: participants %zu writers %zu readers %zu typeobjects %zu types_discovered %zu topics_read %zu samples %zu\n",
                participants_.size(), writers_.size(), readers_.size(), with_type_object_.size(), types_.size(), topics_read,
                samples);
    for (const auto& t : types_) std::printf("type %s\n", t.c_str());
    for (const auto& t : with_type_object_) std::printf("typeobject on %s\n", t.c_str());
  }

 private:
  mutable std::mutex m_;
  std::set<std::string> participants_, writers_, readers_, types_, with_type_object_;
  std::map<std::string, std::string> topics_;
  std::atomic<std::size_t> n_writers_{0};
};

template <class P> void register_type(DomainParticipant* p) {
  TypeSupport t(new P());
  if (t.register_type(p) != ReturnCode_t::RETCODE_OK) std::fprintf(stderr, "cannot register %s\n", t.get_type_name().c_str());
}

// The project's types by name, and by the last part of a swarm topic's name (".../state").
const std::map<std::string, std::function<TypeSupport()>>& types_by_name() {
  static const std::map<std::string, std::function<TypeSupport()>> m{
      {"bearingswarm::v1::AgentState", [] { return TypeSupport(new v1::AgentStatePubSubType()); }},
      {"bearingswarm::v1::Measurements", [] { return TypeSupport(new v1::MeasurementsPubSubType()); }},
      {"bearingswarm::v1::SimTruth", [] { return TypeSupport(new v1::SimTruthPubSubType()); }},
      {"bearingswarm::v1::AgentStatus", [] { return TypeSupport(new v1::AgentStatusPubSubType()); }},
      {"bearingswarm::v1::LeaderReference", [] { return TypeSupport(new v1::LeaderReferencePubSubType()); }},
      {"bearingswarm::v1::SwarmCommand", [] { return TypeSupport(new v1::SwarmCommandPubSubType()); }},
      {"bearingswarm::v1::MonitorSummary", [] { return TypeSupport(new v1::MonitorSummaryPubSubType()); }},
      {"bearingswarm::v1::ActuatorReport", [] { return TypeSupport(new v1::ActuatorReportPubSubType()); }},
  };
  return m;
}

/// The type of a swarm topic, from the project's topic registry (dds/topics.hpp): the spec whose
/// name, "{id}" standing for a number, is `topic`. Empty for any other topic.
std::string type_of_topic(const std::string& topic) {
  for (const auto& spec : bsw::dds::topic_registry()) {
    const std::string name = spec.name;
    const auto at = name.find("{id}");
    if (at == std::string::npos) {
      if (name == topic) return spec.type;
      continue;
    }
    const std::string head = name.substr(0, at), tail = name.substr(at + 4);
    if (topic.size() <= head.size() + tail.size() || topic.compare(0, head.size(), head) != 0 ||
        topic.compare(topic.size() - tail.size(), tail.size(), tail) != 0) {
      continue;
    }
    const std::string id = topic.substr(head.size(), topic.size() - head.size() - tail.size());
    if (id.find_first_not_of("0123456789") == std::string::npos) return spec.type;
  }
  return {};
}

/// The topic of `name` with type `type_name`, registering the type first.
eprosima::fastdds::dds::Topic* make_topic(DomainParticipant* p, const std::string& name, const std::string& type_name) {
  const auto t = types_by_name().find(type_name);
  if (t == types_by_name().end()) return nullptr;
  if (p->find_type(type_name).empty()) {
    TypeSupport ts = t->second();
    ts->auto_fill_type_object(false);
    ts->auto_fill_type_information(false);
    ts.register_type(p);
  }
  if (auto* found = dynamic_cast<eprosima::fastdds::dds::Topic*>(p->lookup_topicdescription(name))) return found;
  return p->create_topic(name, type_name, TOPIC_QOS_DEFAULT);
}

}  // namespace

int main(int argc, char** argv) {
  int domain = 0;
  double seconds = 20.0;
  std::size_t expect_writers = 0;
  bool register_types = false;
  std::string super_client;
  bool read_all = false;
  std::vector<std::string> try_write;
  CLI::App app{"A plain Fast DDS participant on a swarm's domain: what it discovers, and whether it survives."};
  app.add_option("--domain", domain, "DDS domain id")->required();
  app.add_option("--seconds", seconds, "Longest time to listen [s]");
  app.add_option("--expect-writers", expect_writers, "Stop 1 s after this many writers of bsw/ topics");
  app.add_flag("--register-types", register_types, "Register the project's generated types first");
  app.add_option("--super-client", super_client,
                 "Discover through these Discovery Servers (ROS_DISCOVERY_SERVER syntax, e.g. 127.0.0.1:11811) as a "
                 "SUPER_CLIENT, which is told of every endpoint (a CLIENT only of those it shares a topic with)");
  app.add_flag("--read-all", read_all, "Subscribe to every bsw/ topic a writer is discovered on, and count the samples read");
  app.add_option("--try-write", try_write, "Try to create a writer on this swarm topic (it writes nothing); repeatable");
  CLI11_PARSE(app, argc, argv);

  Counter listener;
  auto* factory = DomainParticipantFactory::get_instance();
  // The default QoS, with FASTRTPS_DEFAULT_PROFILES_FILE's default profile when there is one
  // (profiles load lazily: load them first).
  if (factory->load_profiles() != ReturnCode_t::RETCODE_OK) {
    std::fprintf(stderr, "FASTRTPS_DEFAULT_PROFILES_FILE: cannot load the profiles (Fast DDS's messages above say why)\n");
    return 2;
  }
  DomainParticipantQos qos;
  factory->get_default_participant_qos(qos);
  if (!super_client.empty()) {
    auto& d = qos.wire_protocol().builtin.discovery_config;
    if (!eprosima::fastdds::rtps::load_environment_server_info(super_client, d.m_DiscoveryServers)) {
      std::fprintf(stderr, "--super-client %s: not a list of servers\n", super_client.c_str());
      return 2;
    }
    d.discoveryProtocol = rtps::DiscoveryProtocol::SUPER_CLIENT;
  }
  DomainParticipant* p = factory->create_participant(domain, qos, &listener, StatusMask::all());
  if (p == nullptr) {
    std::fprintf(stderr, "cannot create a participant on domain %d\n", domain);
    return 2;
  }
  if (register_types) {
    register_type<v1::AgentStatePubSubType>(p);
    register_type<v1::MeasurementsPubSubType>(p);
    register_type<v1::SimTruthPubSubType>(p);
    register_type<v1::AgentStatusPubSubType>(p);
    register_type<v1::LeaderReferencePubSubType>(p);
    register_type<v1::SwarmCommandPubSubType>(p);
    register_type<v1::MonitorSummaryPubSubType>(p);
  }
  Publisher* publisher = p->create_publisher(PUBLISHER_QOS_DEFAULT);
  Subscriber* subscriber = p->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  struct Tried { std::string topic; DataWriter* w = nullptr; int matched = 0; };
  std::vector<Tried> tried;
  for (const auto& name : try_write) {
    if (type_of_topic(name).empty()) {
      std::fprintf(stderr, "--try-write %s: not a topic of the swarm's registry\n", name.c_str());
      return 2;
    }
    eprosima::fastdds::dds::Topic* t = make_topic(p, name, type_of_topic(name));
    // RELIABLE and TRANSIENT_LOCAL (the default): it would match every reader of the topic.
    tried.push_back({name, t ? publisher->create_datawriter(t, DATAWRITER_QOS_DEFAULT) : nullptr, 0});
  }
  struct Read { DataReader* r; TypeSupport type; std::size_t samples = 0; };
  std::map<std::string, Read> reads;
  auto poll = [&] {
    for (auto& t : tried) {
      if (t.w == nullptr) continue;
      PublicationMatchedStatus st;
      t.w->get_publication_matched_status(st);
      t.matched = std::max(t.matched, st.current_count);
    }
    if (!read_all) return;
    for (const auto& [topic, type] : listener.topics()) {
      if (reads.count(topic) != 0 || types_by_name().count(type) == 0) continue;
      eprosima::fastdds::dds::Topic* t = make_topic(p, topic, type);
      DataReaderQos rq = DATAREADER_QOS_DEFAULT;  // BEST_EFFORT, VOLATILE: matches every writer
      DataReader* r = t ? subscriber->create_datareader(t, rq) : nullptr;
      if (r != nullptr) reads.emplace(topic, Read{r, types_by_name().at(type)(), 0});
    }
    for (auto& [topic, rd] : reads) {
      void* data = rd.type->createData();
      SampleInfo info;
      while (rd.r->take_next_sample(data, &info) == ReturnCode_t::RETCODE_OK) rd.samples += info.valid_data ? 1 : 0;
      rd.type->deleteData(data);
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  while (elapsed() < seconds && (expect_writers == 0 || listener.writers() < expect_writers)) {
    poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (expect_writers > 0 && listener.writers() >= expect_writers) {
    for (int i = 0; i < 50; ++i) poll(), std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  poll();
  std::size_t topics_read = 0, samples = 0;
  for (const auto& [topic, rd] : reads) topics_read += rd.samples > 0 ? 1 : 0, samples += rd.samples;
  listener.print(topics_read, samples);
  for (const auto& [topic, rd] : reads) std::printf("read %s %zu\n", topic.c_str(), rd.samples);
  for (const auto& t : tried) {
    if (t.w == nullptr) std::printf("write %s refused\n", t.topic.c_str());
    else std::printf("write %s matched %d\n", t.topic.c_str(), t.matched);
  }
  p->delete_contained_entities();
  factory->delete_participant(p);
  return (expect_writers == 0 || listener.writers() >= expect_writers) ? 0 : 1;
}

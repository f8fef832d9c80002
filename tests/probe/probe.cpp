// bsw_probe_participant: a plain Fast DDS participant, as a third-party tool would create one
// (default QoS, no project profile), that joins a running swarm's domain and reports what
// discovery told it: the writers and readers of the swarm's topics (names beginning "bsw/"), and
// which of them announced a TypeObject, and the types its listener was told it discovered
// (on_type_discovery). With --register-types it first registers the project's generated types,
// as an application built on idl/bearingswarm.idl would. With --super-client it discovers through
// a Discovery Server instead of multicast.
//
// It ends after --seconds, or 1 s after it has seen --expect-writers writers, and prints one line
//   probe: participants P writers W readers R typeobjects T types_discovered D
// (T: the writers' topics whose discovery data held a complete TypeObject), then one line per
// discovered type and one per topic with a TypeObject. Exit 0 when --expect-writers writers were seen (or none was
// asked for), 1 otherwise. A crash of Fast DDS in discovery shows as a signal exit status.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/types/DynamicType.h>

#include "bearingswarm.h"
#include "bearingswarmPubSubTypes.h"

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
  void print() const {
    std::lock_guard<std::mutex> lock(m_);
    std::printf("probe: participants %zu writers %zu readers %zu typeobjects %zu types_discovered %zu\n", participants_.size(),
                writers_.size(), readers_.size(),
                with_type_object_.size(), types_.size());
    for (const auto& t : types_) std::printf("type %s\n", t.c_str());
    for (const auto& t : with_type_object_) std::printf("typeobject on %s\n", t.c_str());
  }

 private:
  mutable std::mutex m_;
  std::set<std::string> participants_, writers_, readers_, types_, with_type_object_;
  std::atomic<std::size_t> n_writers_{0};
};

template <class P> void register_type(DomainParticipant* p) {
  TypeSupport t(new P());
  if (t.register_type(p) != ReturnCode_t::RETCODE_OK) std::fprintf(stderr, "cannot register %s\n", t.get_type_name().c_str());
}

}  // namespace

int main(int argc, char** argv) {
  int domain = 0;
  double seconds = 20.0;
  std::size_t expect_writers = 0;
  bool register_types = false;
  std::string super_client;
  CLI::App app{"A plain Fast DDS participant on a swarm's domain: what it discovers, and whether it survives."};
  app.add_option("--domain", domain, "DDS domain id")->required();
  app.add_option("--seconds", seconds, "Longest time to listen [s]");
  app.add_option("--expect-writers", expect_writers, "Stop 1 s after this many writers of bsw/ topics");
  app.add_flag("--register-types", register_types, "Register the project's generated types first");
  app.add_option("--super-client", super_client,
                 "Discover through these Discovery Servers (ROS_DISCOVERY_SERVER syntax, e.g. 127.0.0.1:11811) as a "
                 "SUPER_CLIENT, which is told of every endpoint (a CLIENT only of those it shares a topic with)");
  CLI11_PARSE(app, argc, argv);

  Counter listener;
  auto* factory = DomainParticipantFactory::get_instance();
  DomainParticipantQos qos = PARTICIPANT_QOS_DEFAULT;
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
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  while (elapsed() < seconds && (expect_writers == 0 || listener.writers() < expect_writers)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (expect_writers > 0 && listener.writers() >= expect_writers) std::this_thread::sleep_for(std::chrono::seconds(1));
  listener.print();
  p->delete_contained_entities();
  factory->delete_participant(p);
  return (expect_writers == 0 || listener.writers() >= expect_writers) ? 0 : 1;
}

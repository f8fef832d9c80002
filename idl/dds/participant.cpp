#include "dds/participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastrtps/types/TypeObjectFactory.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <mutex>
#include <sstream>

#include "bsw/process.hpp"
#include "dds/transport.hpp"

namespace bsw::dds {

using namespace eprosima::fastdds::dds;
using DdsTopic = eprosima::fastdds::dds::Topic;  // bsw::dds::Topic is the registry's enum

namespace {

namespace xt = eprosima::fastrtps::types;

bool contains_container_of_constructed(const xt::TypeIdentifier* id, int depth);

// A container (sequence, array, map) whose element or key is a constructed type (struct, enum,
// ...), or a constructed type with such a member, at any depth.
bool container_of_constructed(const xt::TypeIdentifier* elem, int depth) {
  return elem == nullptr || elem->_d() == xt::EK_MINIMAL || elem->_d() == xt::EK_COMPLETE ||
         contains_container_of_constructed(elem, depth + 1);
}

bool contains_container_of_constructed(const xt::TypeIdentifier* id, int depth) {
  if (id == nullptr || depth > 32) return true;
  switch (id->_d()) {
    case xt::TI_PLAIN_SEQUENCE_SMALL: return container_of_constructed(id->seq_sdefn().element_identifier(), depth);
    case xt::TI_PLAIN_SEQUENCE_LARGE: return container_of_constructed(id->seq_ldefn().element_identifier(), depth);
    case xt::TI_PLAIN_ARRAY_SMALL: return container_of_constructed(id->array_sdefn().element_identifier(), depth);
    case xt::TI_PLAIN_ARRAY_LARGE: return container_of_constructed(id->array_ldefn().element_identifier(), depth);
    case xt::TI_PLAIN_MAP_SMALL:
      return container_of_constructed(id->map_sdefn().element_identifier(), depth) ||
             container_of_constructed(id->map_sdefn().key_identifier(), depth);
    case xt::TI_PLAIN_MAP_LARGE:
      return container_of_constructed(id->map_ldefn().element_identifier(), depth) ||
             container_of_constructed(id->map_ldefn().key_identifier(), depth);
    case xt::EK_COMPLETE: break;
    default: return false;  // primitives, strings, minimal identifiers
  }
  const xt::TypeObject* obj = xt::TypeObjectFactory::get_instance()->get_type_object(id);
  if (obj == nullptr || obj->_d() != xt::EK_COMPLETE) return false;
  const auto& c = obj->complete();
  if (c._d() == xt::TK_ALIAS) return contains_container_of_constructed(&c.alias_type().body().common().related_type(), depth + 1);
  if (c._d() != xt::TK_STRUCTURE) return false;
  const auto& base = c.struct_type().header().base_type();
  if (base._d() == xt::EK_COMPLETE && contains_container_of_constructed(&base, depth + 1)) return true;
  for (const auto& m : c.struct_type().member_seq()) {
    if (contains_container_of_constructed(&m.common().member_type_id(), depth + 1)) return true;
  }
  return false;
}

}  // namespace

/// Keeps the peers that discovery reports, for peers_named().
class Participant::Discovery : public DomainParticipantListener {
 public:
  void on_participant_discovery(DomainParticipant*, eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    std::ostringstream guid;
    guid << info.info.m_guid.guidPrefix;
    std::lock_guard<std::mutex> lock(m_);
    changes_.fetch_add(1, std::memory_order_release);
    if (info.status == Status::DISCOVERED_PARTICIPANT || info.status == Status::CHANGED_QOS_PARTICIPANT) {
      const auto& data = info.info.m_userData;
      const auto known = peers_.find(guid.str());
      const auto since = known != peers_.end() ? known->second.discovered : std::chrono::steady_clock::now();
      peers_[guid.str()] = Peer{info.info.m_participantName.to_string(), std::string(data.begin(), data.end()), guid.str(), since};
    } else {
      peers_.erase(guid.str());  // removed, dropped (lease expired) or ignored
    }
  }
  std::vector<Peer> named(const std::string& name) const {
    std::lock_guard<std::mutex> lock(m_);
    std::vector<Peer> out;
    for (const auto& [guid, p] : peers_) {
      if (p.name == name) out.push_back(p);
    }
    return out;
  }
  std::uint64_t changes() const { return changes_.load(std::memory_order_acquire); }

 private:
  mutable std::mutex m_;
  std::map<std::string, Peer> peers_;
  std::atomic<std::uint64_t> changes_{0};
};

bool announces_type_object(const std::string& type_name) {
  const auto* factory = xt::TypeObjectFactory::get_instance();
  const xt::TypeIdentifier* id = factory->get_type_identifier(type_name, true);
  return id != nullptr && !contains_container_of_constructed(id, 0);
}

Participant::Participant(const ParticipantOptions& opt) : timing_(opt.timing), discovery_(std::make_unique<Discovery>()) {
  auto* factory = DomainParticipantFactory::get_instance();
  // Profiles must be loaded before any QoS is read: Fast DDS 2.9 loads XML profiles lazily, and
  // a QoS read before that holds the built-in defaults.
  if (factory->load_XML_profiles_file(opt.qos_file) != ReturnCode_t::RETCODE_OK) {
    throw bsw::RefusedInput(opt.qos_file + ": cannot load the QoS profiles (not a Fast DDS XML profiles file? Fast DDS's "
                       "messages above say where)");
  }
  DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile("bsw.participant", qos) != ReturnCode_t::RETCODE_OK) {
    throw bsw::RefusedInput(opt.qos_file + ": no participant profile 'bsw.participant'");
  }
  qos.name(opt.name);
  if (opt.participant_id >= 0) qos.wire_protocol().participant_id = opt.participant_id;
  if (use_shm_first_transports(qos)) spdlog::debug("transports: shared memory, then UDPv4 for the peers it does not reach");
  qos.user_data().setValue(std::vector<eprosima::fastrtps::rtps::octet>(opt.user_data.begin(), opt.user_data.end()));
  if (opt.security.enabled()) {
    const auto properties = security_properties(opt.security);  // the files are there
    check_credentials(opt.security);
    for (const auto& [name, value] : properties) qos.properties().properties().emplace_back(name, value);
  }
  // The listener only hears discovery: no status goes to it (each reader has its own listener).
  participant_ = factory->create_participant(opt.domain, qos, discovery_.get(), StatusMask::none());
  if (participant_ == nullptr && opt.security.enabled()) {
    // check_credentials found the signatures, the subject and the key right: what the plugins
    // check besides is the validity of the documents and their form.
    throw bsw::RefusedInput("DDS-Security refused identity '" + opt.security.identity + "' of " + opt.security.dir +
                            " although the CA signed its files: are its permissions valid now (their <validity>, in UTC, "
                            "against this host's clock), and were the documents written by bsw_permissions?");
  }
  if (participant_ == nullptr) throw std::runtime_error("cannot create a DDS participant on domain " + std::to_string(opt.domain));
  publisher_ = participant_->create_publisher(PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) throw std::runtime_error("cannot create a DDS publisher/subscriber");
}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

std::vector<Peer> Participant::peers_named(const std::string& name) const { return discovery_->named(name); }

std::uint64_t Participant::peers_changes() const { return discovery_->changes(); }

bool silent_peer(const std::vector<Peer>& instances, bool matched_any, std::chrono::steady_clock::time_point now,
                 std::chrono::steady_clock::duration after) {
  if (matched_any || instances.empty()) return false;
  auto newest = instances.front().discovered;
  for (const Peer& p : instances) newest = std::max(newest, p.discovered);
  return now - newest >= after;
}

const WatchedPeer* silent_pair_to_mend(const std::vector<WatchedPeer>& watched, int rank, std::chrono::steady_clock::time_point opened,
                                       std::chrono::steady_clock::time_point now, double* wait_s) {
  using Duration = std::chrono::steady_clock::duration;
  const auto seconds = [](double s) { return std::chrono::duration_cast<Duration>(std::chrono::duration<double>(s)); };
  if (watched.empty()) return nullptr;
  size_t silent = 0;
  for (const WatchedPeer& w : watched) silent += silent_peer(w.instances, w.matched, now, seconds(kSilentPair_s)) ? 1 : 0;
  if (silent == 0) return nullptr;
  const double fraction = static_cast<double>(silent) / static_cast<double>(watched.size());
  const double wait = kSilentPair_s + kSilentPairSpread_s * (1.0 - fraction) + kSilentPairStep_s * rank;
  if (now - opened < seconds(wait)) return nullptr;
  for (const WatchedPeer& w : watched) {
    if (silent_peer(w.instances, w.matched, now, seconds(wait))) {
      *wait_s = wait;
      return &w;
    }
  }
  return nullptr;
}

std::string Participant::guid() const {
  std::ostringstream g;
  g << participant_->guid().guidPrefix;
  return g.str();
}

DdsTopic* Participant::topic(const std::string& name, TypeSupport type) {
  const auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  if (participant_->find_type(type.get_type_name()).empty()) {
    // Discovery announces the TypeObject (tools can discover the types) but not the XTypes 1.3
    // TypeInformation: Fast DDS 2.9 encodes it for nested structs in a way Cyclone DDS 0.10
    // rejects, which would hide every endpoint from other vendors (found by the interop test).
    // Not the TypeObject of a type that holds a sequence of structs (Measurements): see
    // announces_type_object.
    const bool announce = announces_type_object(type.get_type_name());
    if (!announce) spdlog::debug("type {}: its TypeObject is not announced (it would crash Fast DDS 2.9 peers)", type.get_type_name());
    type->auto_fill_type_object(announce);
    type->auto_fill_type_information(false);
    if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK) throw std::runtime_error("cannot register type " + type.get_type_name());
  }
  DdsTopic* t = participant_->create_topic(name, type.get_type_name(), TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw std::runtime_error("cannot create topic " + name);
  topics_[name] = t;
  return t;
}

int unpinned_participant_id(int domain, int first, int last) {
  for (int id = first; id <= last; ++id) {
    const int port = PortRule::meta_unicast(domain, id);
    if (!std::filesystem::exists("/dev/shm/fastrtps_port" + std::to_string(port)) &&
        !std::filesystem::exists("/dev/shm/fastrtps_port" + std::to_string(port + 1))) {
      return id;
    }
  }
  return -1;
}

DataWriter* Participant::make_writer(DdsTopic* t, const std::string& profile) {
  DataWriter* w = publisher_->create_datawriter_with_profile(t, profile);
  if (w == nullptr) {
    throw bsw::RefusedInput("cannot create a writer on " + t->get_name() + " with profile '" + profile + "' (is it in the QoS file?)");
  }
  return w;
}

DataReader* Participant::make_reader(DdsTopic* t, const std::string& profile, DataReaderListener* listener, bool history) {
  const StatusMask mask = listener ? StatusMask::data_available() : StatusMask::none();
  DataReader* r = nullptr;
  if (history) {
    r = subscriber_->create_datareader_with_profile(t, profile, listener, mask);
  } else if (DataReaderQos qos; subscriber_->get_datareader_qos_from_profile(profile, qos) == ReturnCode_t::RETCODE_OK) {
    qos.durability().kind = VOLATILE_DURABILITY_QOS;
    r = subscriber_->create_datareader(t, qos, listener, mask);
  }
  if (r == nullptr) {
    throw bsw::RefusedInput("cannot create a reader on " + t->get_name() + " with profile '" + profile + "' (is it in the QoS file?)");
  }
  return r;
}

}  // namespace bsw::dds

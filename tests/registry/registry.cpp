// bsw_topic_registry: prints the DDS layer's topic registry (idl/dds/topics.hpp), one line per
// topic, endpoint and clock, with what the QoS file gives that profile:
//   NAME TYPE ENDPOINT TIMING PROFILE found|missing RELIABILITY DURABILITY
// The test dds.registry compares it with the QoS file, the IDL and docs/dds.md's tables.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <fastrtps/attributes/PublisherAttributes.h>
#include <fastrtps/attributes/SubscriberAttributes.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "dds/topics.hpp"

namespace xp = eprosima::fastrtps::xmlparser;
namespace qos = eprosima::fastrtps;
namespace pol = eprosima::fastdds::dds;

int main(int argc, char** argv) {
  std::string qos_file = BSW_BUILD_QOS_FILE;
  CLI::App app{"Prints the swarm's topic registry and what the QoS file gives each of its profiles."};
  app.add_option("--qos-file", qos_file, "QoS profile file")->check(CLI::ExistingFile)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (xp::XMLProfileManager::loadXMLFile(qos_file) != xp::XMLP_ret::XML_OK) {
    std::fprintf(stderr, "error: %s: cannot load\n", qos_file.c_str());
    return 3;
  }
  using namespace bsw::dds;
  int missing = 0;
  for (const TopicSpec& t : topic_registry()) {
    if (&spec(t.topic) != &t) {
      std::fprintf(stderr, "error: the registry's row of %s is not at its enum's position\n", t.name);
      return 1;
    }
    for (const Endpoint e : {Endpoint::writer, Endpoint::reader, Endpoint::monitor}) {
      for (const Timing timing : {Timing::lockstep, Timing::realtime}) {
        const char* p = profile(t.topic, timing, e);
        bool found = false;
        int reliability = -1, durability = -1;
        if (e == Endpoint::writer) {
          qos::PublisherAttributes a;
          found = xp::XMLProfileManager::fillPublisherAttributes(p, a, false) == xp::XMLP_ret::XML_OK;
          reliability = static_cast<int>(a.qos.m_reliability.kind);
          durability = static_cast<int>(a.qos.m_durability.kind);
        } else {
          qos::SubscriberAttributes a;
          found = xp::XMLProfileManager::fillSubscriberAttributes(p, a, false) == xp::XMLP_ret::XML_OK;
          reliability = static_cast<int>(a.qos.m_reliability.kind);
          durability = static_cast<int>(a.qos.m_durability.kind);
        }
        missing += found ? 0 : 1;
        std::printf("%s %s %s %s %s %s %s %s\n", t.name, t.type,
                    e == Endpoint::writer ? "writer" : e == Endpoint::reader ? "reader" : "monitor",
                    timing == Timing::lockstep ? "lockstep" : "realtime", p, found ? "found" : "missing",
                    reliability == pol::RELIABLE_RELIABILITY_QOS ? "reliable" : "best_effort",
                    durability == pol::TRANSIENT_LOCAL_DURABILITY_QOS ? "transient_local" : "volatile");
      }
    }
  }
  return missing == 0 ? 0 : 1;
}

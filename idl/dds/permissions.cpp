#include "dds/permissions.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "dds/security.hpp"
#include "dds/topics.hpp"

namespace bsw::dds {

namespace {

// The topics one agent owns (it alone writes them).
constexpr Topic kOwnTopics[] = {Topic::state, Topic::measurements, Topic::truth, Topic::status, Topic::actuators};

void add(std::vector<std::string>& v, const std::string& name) {
  if (std::find(v.begin(), v.end(), name) == v.end()) v.push_back(name);
}

std::vector<int> leader_ids(const Scenario& s) {
  std::vector<int> ids;
  for (const auto& a : s.agents) {
    if (a.role == Role::leader) ids.push_back(a.id);
  }
  return ids;
}

std::string xml_escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      default: out += c;
    }
  }
  return out;
}

void topics_xml(std::ostringstream& o, const char* element, const std::vector<std::string>& topics) {
  if (topics.empty()) return;
  o << "        <" << element << ">\n          <topics>\n";
  for (const auto& t : topics) o << "            <topic>" << xml_escape(t) << "</topic>\n";
  o << "          </topics>\n        </" << element << ">\n";
}

}  // namespace

std::vector<std::string> swarm_identities(const Scenario& s) {
  std::vector<std::string> ids;
  for (const auto& a : s.agents) ids.push_back(agent_identity(a.id));
  ids.insert(ids.end(), {kLeaderIdentity, kMonitorIdentity, kOperatorIdentity});
  return ids;
}

Grant grant_of(const Scenario& s, const std::string& identity) {
  Grant g{identity, {}, {}};
  const std::string swarm_command = topic_name(Topic::command, kSwarmWide);
  const std::string summary = topic_name(Topic::summary, kSwarmWide);
  if (identity == kLeaderIdentity) {
    for (const int id : leader_ids(s)) {
      add(g.publish, topic_name(Topic::reference, id));
      add(g.subscribe, topic_name(Topic::state, id));
      add(g.subscribe, topic_name(Topic::status, id));
    }
    add(g.subscribe, swarm_command);
    return g;
  }
  if (identity == kMonitorIdentity) {
    for (const auto& a : s.agents) {
      for (const Topic t : kOwnTopics) add(g.subscribe, topic_name(t, a.id));
    }
    for (const int id : leader_ids(s)) add(g.subscribe, topic_name(Topic::reference, id));
    add(g.subscribe, swarm_command);
    add(g.subscribe, summary);
    add(g.publish, summary);
    return g;
  }
  if (identity == kOperatorIdentity) {
    add(g.publish, swarm_command);
    add(g.subscribe, summary);
    return g;
  }
  for (size_t i = 0; i < s.agents.size(); ++i) {
    const int id = s.agents[i].id;
    if (identity != agent_identity(id)) continue;
    for (const Topic t : kOwnTopics) add(g.publish, topic_name(t, id));
    for (const auto& n : s.graph.neighbors(static_cast<int>(i))) {
      const int jid = s.agents[static_cast<size_t>(n.index)].id;
      for (const Topic t : {Topic::state, Topic::truth, Topic::status}) add(g.subscribe, topic_name(t, jid));
    }
    add(g.subscribe, topic_name(Topic::status, id));
    for (const int l : leader_ids(s)) add(g.subscribe, topic_name(Topic::reference, l));
    add(g.subscribe, swarm_command);
    return g;
  }
  throw std::invalid_argument("no identity '" + identity + "' in scenario " + s.name + " (agent<id>, leader, monitor or operator)");
}

std::string governance_xml() {
  return R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- The swarm's governance (written by bsw_permissions, signed by the swarm's CA). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>232</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)";
}

std::string permissions_xml(const Grant& g, const std::string& not_before, const std::string& not_after) {
  std::ostringstream o;
  o << R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- What identity ')" << xml_escape(g.identity) << R"(' may publish and subscribe to (written by bsw_permissions, signed by the swarm's CA). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name=")" << xml_escape(g.identity) << R"(">
      <subject_name>)" << xml_escape(identity_subject(g.identity)) << R"(</subject_name>
      <validity>
        <not_before>)" << not_before << R"(</not_before>
        <not_after>)" << not_after << R"(</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>0</min><max>232</max></id_range>
        </domains>
)";
  topics_xml(o, "publish", g.publish);
  topics_xml(o, "subscribe", g.subscribe);
  o << R"(      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
)";
  return o.str();
}

std::string fastdds_profile_xml(const std::string& dir, const std::string& identity) {
  std::ostringstream o;
  o << R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- Any Fast DDS application holding this file's identity joins the secured swarm:
     FASTRTPS_DEFAULT_PROFILES_FILE=<this file> (written by bsw_permissions; the paths are absolute). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="bsw.secure.)" << xml_escape(identity) << R"(" is_default_profile="true">
      <rtps>
        <propertiesPolicy>
          <properties>
)";
  for (const auto& [name, value] : security_properties({dir, identity}, false)) {
    o << "            <property><name>" << name << "</name><value>" << xml_escape(value) << "</value></property>\n";
  }
  o << R"(          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
  </profiles>
</dds>
)";
  return o.str();
}

}  // namespace bsw::dds

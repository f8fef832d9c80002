// bsw_permissions: writes the DDS-Security documents of a scenario's swarm into a credentials
// directory, unsigned (scripts/make_credentials.sh signs them with the swarm's CA):
//   DIR/governance.xml
//   DIR/<identity>/permissions.xml       its grant (dds/permissions.hpp: the roles)
//   DIR/<identity>/fastdds_profile.xml   a Fast DDS profile holding it, for third-party tools
//   DIR/identities.txt                   the identities, one per line
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>

#include "bsw/process.hpp"
#include "bsw/scenario.hpp"
#include "dds/permissions.hpp"

namespace {

std::string utc(std::chrono::system_clock::time_point t) {
  const std::time_t s = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%S", &tm);
  return b;
}

void write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario, out;
  int days = 365;
  CLI::App app{"Writes the governance and one permissions document per identity (agent<id>, leader, monitor, operator) "
               "of a scenario's swarm, unsigned; scripts/make_credentials.sh signs them."};
  app.add_option("--scenario", scenario, "Scenario file (YAML): its agents and graph decide the grants")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out, "The credentials directory")->required();
  app.add_option("--days", days, "Permissions valid from an hour ago for this many days")->check(CLI::Range(1, 36500));
  BSW_CLI_PARSE(app, argc, argv);
  try {
    const bsw::Scenario s = bsw::load_scenario(scenario);
    namespace fs = std::filesystem;
    const fs::path dir = fs::absolute(out).lexically_normal();
    fs::create_directories(dir);
    const auto now = std::chrono::system_clock::now();
    const std::string not_before = utc(now - std::chrono::hours(1)), not_after = utc(now + std::chrono::hours(24) * days);
    write(dir / "governance.xml", bsw::dds::governance_xml());
    std::string list;
    for (const auto& id : bsw::dds::swarm_identities(s)) {
      fs::create_directories(dir / id);
      write(dir / id / "permissions.xml", bsw::dds::permissions_xml(bsw::dds::grant_of(s, id), not_before, not_after));
      write(dir / id / "fastdds_profile.xml", bsw::dds::fastdds_profile_xml(dir.string(), id));
      list += id + "\n";
    }
    write(dir / "identities.txt", list);
    std::fprintf(stderr, "bsw_permissions: %zu identities of %s in %s, valid %s to %s UTC\n", bsw::dds::swarm_identities(s).size(),
                 s.name.c_str(), dir.c_str(), not_before.c_str(), not_after.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return bsw::kExitRefused;
  }
}

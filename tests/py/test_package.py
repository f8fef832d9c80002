"""The install and package export (CTest package.find_package): installs the core into a
temporary prefix, then builds and runs a small consumer that uses find_package(bearingswarm) and
bearingswarm::core."""

CONSUMER_CMAKE = """cmake_minimum_required(VERSION 3.25)
project(consumer LANGUAGES CXX)
find_package(bearingswarm 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE bearingswarm::core)
"""

CONSUMER_MAIN = """#include <cstdio>
#include "bsw/bearing.hpp"
int main() {
  // The paper's square in K4 is rigid: rank 3n - 4 = 8.
  const bsw::Graph g(4, {{0, 1, 1}, {0, 2, 1}, {0, 3, 1}, {1, 2, 1}, {1, 3, 1}, {2, 3, 1}});
  const std::vector<bsw::Vec3> p{{0, 0, 0}, {1, 0, 0}, {0, 0, 1}, {1, 0, 1}};
  std::vector<bsw::Vec3> b;
  for (const auto& e : g.edges()) b.push_back(bsw::bearing(p[e.i], p[e.j]));
  const auto r = bsw::bearing_rigidity(g, b);
  std::printf("rank %d of %d\\n", r.rank, r.expected_rank);
  return r.rigid && r.rank == 8 ? 0 : 1;
}
"""


def test_an_installed_core_builds_and_runs_a_consumer(launcher, build_dir, workdir):
    prefix, consumer = workdir / "prefix", workdir / "consumer"
    installed = launcher.run("install", ["cmake", "--install", build_dir, "--prefix", prefix], timeout=120)
    assert installed.returncode == 0, installed.tail()
    consumer.mkdir()
    (consumer / "CMakeLists.txt").write_text(CONSUMER_CMAKE)
    (consumer / "main.cpp").write_text(CONSUMER_MAIN)
    configured = launcher.run("configure", ["cmake", "-S", consumer, "-B", consumer / "build",
                                            f"-DCMAKE_PREFIX_PATH={prefix}"], timeout=120)
    assert configured.returncode == 0, configured.tail()
    built = launcher.run("build", ["cmake", "--build", consumer / "build"], timeout=240)
    assert built.returncode == 0, built.tail()
    ran = launcher.run("consumer", [consumer / "build" / "consumer"], timeout=30)
    print(ran.output())
    assert ran.output() == "rank 8 of 8\n"
    assert ran.returncode == 0


def test_installed_executables_find_the_installed_qos_file_wherever_the_prefix_moves(launcher, build_dir, workdir):
    prefix = workdir / "prefix_dds"
    installed = launcher.run("install_dds", ["cmake", "--install", build_dir, "--prefix", prefix], timeout=120)
    assert installed.returncode == 0, installed.tail()
    qos = prefix / "share" / "bearingswarm" / "bearingswarm_qos.xml"
    assert qos.read_bytes() == (build_dir / "share" / "bearingswarm" / "bearingswarm_qos.xml").read_bytes()
    # The prefix is relocatable: the executables look beside their own bin folder.
    moved = workdir / "elsewhere"
    prefix.rename(moved)
    qos = moved / "share" / "bearingswarm" / "bearingswarm_qos.xml"
    for exe in ("bsw_agent", "bsw_leader", "bsw_monitor", "bsw_command"):
        shown = launcher.run(f"{exe}_help", [moved / "bin" / exe, "--help"], timeout=30)
        assert shown.returncode == 0, shown.tail()
        assert f"--qos-file TEXT:FILE={qos}" in shown.output(), shown.tail()
    # Without it, and without --qos-file, a process refuses to start (exit 2) and says why,
    # before it creates a participant.
    qos.unlink()
    refused = launcher.run("command_no_qos", [moved / "bin" / "bsw_command", "hold"], timeout=30)
    assert refused.returncode == 2, refused.tail()
    assert "no QoS file" in refused.output() and "--qos-file" in refused.output(), refused.tail()

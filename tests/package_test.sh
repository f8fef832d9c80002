#!/usr/bin/env bash
# The install and package export: installs the core into a temporary prefix, then builds and runs
# a small consumer that uses find_package(bearingswarm) and bearingswarm::core.
set -euo pipefail
build=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log"
mkdir -p "$tmp/consumer"
cat > "$tmp/consumer/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(consumer LANGUAGES CXX)
find_package(bearingswarm 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE bearingswarm::core)
CMAKE
cat > "$tmp/consumer/main.cpp" <<'CPP'
#include <cstdio>
#include "bsw/bearing.hpp"
int main() {
  // The paper's square in K4 is rigid: rank 3n - 4 = 8.
  const bsw::Graph g(4, {{0, 1, 1}, {0, 2, 1}, {0, 3, 1}, {1, 2, 1}, {1, 3, 1}, {2, 3, 1}});
  const std::vector<bsw::Vec3> p{{0, 0, 0}, {1, 0, 0}, {0, 0, 1}, {1, 0, 1}};
  std::vector<bsw::Vec3> b;
  for (const auto& e : g.edges()) b.push_back(bsw::bearing(p[e.i], p[e.j]));
  const auto r = bsw::bearing_rigidity(g, b);
  std::printf("rank %d of %d\n", r.rank, r.expected_rank);
  return r.rigid && r.rank == 8 ? 0 : 1;
}
CPP
cmake -S "$tmp/consumer" -B "$tmp/consumer/build" -DCMAKE_PREFIX_PATH="$tmp/prefix" > "$tmp/configure.log" 2>&1 \
  || { cat "$tmp/configure.log"; exit 1; }
cmake --build "$tmp/consumer/build" > "$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; exit 1; }
"$tmp/consumer/build/consumer"

#!/usr/bin/env bash
# Installs every dependency from Debian 12's apt (as root, or through sudo). Safe to re-run: it
# only calls apt when a package is missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config      # gcc 12, CMake 3.25
  clang                                 # clang 14: the core's tests are built with it too (core.clang_build)
  libclang-rt-14-dev                    # its sanitizer and libFuzzer runtimes (core.fuzz_scenario)
  libeigen3-dev libyaml-cpp-dev libspdlog-dev libcli11-dev catch2
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools   # Fast DDS 2.9 and its IDL generator
  cyclonedds-dev cyclonedds-tools                           # another vendor's DDS, for the interop test
  bc
  iproute2                              # ip netns: the namespaces of dds.transport and scripts/run_lan.sh
  nftables                              # run_lan.sh --discovery server blocks multicast with it
  openssl libssl-dev                    # DDS-Security: make_credentials.sh, and the processes check their credentials
  python3-matplotlib python3-numpy python3-pil # plots and the report (Debian's /usr/bin/python3)
  python3-pytest                                            # the test harness (tests/py, on /usr/bin/python3)
)

missing=()
for p in "${packages[@]}"; do
  [[ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" == *"install ok installed"* ]] || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "setup: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"

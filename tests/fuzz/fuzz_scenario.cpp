// libFuzzer target of the scenario loader: any bytes given to parse_scenario either load or are
// refused with a ScenarioError (the message a user sees). Anything else is a finding: a crash, a
// sanitizer report (the target and the core are built with ASan and UBSan), or another exception
// escaping the loader. Built and run by tests/fuzz.sh (CTest core.fuzz_scenario).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "bsw/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)bsw::parse_scenario(text, "fuzz.yaml");
  } catch (const bsw::ScenarioError&) {
    // refused, with a message: what the loader promises
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_scenario: the loader let another exception out: %s\n", e.what());
    std::abort();
  }
  return 0;
}

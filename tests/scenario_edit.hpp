// Test helper: the loader's answer to a shipped scenario with one piece of its text replaced.
#pragma once

#include <catch2/catch.hpp>
#include <fstream>
#include <iterator>
#include <string>

#include "bsw/scenario.hpp"

namespace bsw::test {

/// The text of a shipped scenario, scenarios/`file` (which must be there).
inline std::string shipped_scenario(const std::string& file) {
  std::ifstream in(std::string(BSW_SOURCE_DIR) + "/scenarios/" + file);
  REQUIRE(in.good());
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// `base` with its first `from` replaced by `to` (which must be there), parsed as `name`: the
/// loader's error message, or "accepted".
inline std::string loader_answer(const std::string& base, const std::string& from, const std::string& to,
                                 const std::string& name = "edited.yaml") {
  std::string text = base;
  const size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  try {
    parse_scenario(text, name);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace bsw::test

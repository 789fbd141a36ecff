// Loads the scipy/sklearn oracle fixtures of the numeric core (tests only).
// The directory is $FV_CORE_FIXTURES when set (the live cross-check regenerates the
// fixtures there with the installed scipy/sklearn), else the committed copy.
#pragma once

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace forceverify::testing {

inline std::string CoreFixtureDir() {
  if (const char* dir = std::getenv("FV_CORE_FIXTURES"); dir != nullptr && *dir != '\0') {
    return dir;
  }
  return std::string(FV_SOURCE_DIR) + "/tests/reference/fixtures/core";
}

inline nlohmann::json LoadCoreFixture(const std::string& name) {
  const std::string path = CoreFixtureDir() + "/" + name;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open fixture " + path);
  return nlohmann::json::parse(in);
}

inline std::vector<double> Doubles(const nlohmann::json& j) { return j.get<std::vector<double>>(); }

}  // namespace forceverify::testing

// ParseDecisionRule: the one place where rule specs ("lvalue:100", ...) map to rules.
#include <cmath>
#include <memory>
#include <string>

#include "forceverify/decision.h"
#include "forceverify/gates.h"
#include "format_util.h"

namespace forceverify {

Result<std::unique_ptr<DecisionRule>> ParseDecisionRule(std::string_view spec) {
  // Gates (wilson:, cp:, ltt:, distance:, and conjunctions A+B): include/forceverify/gates.h.
  if (IsGateSpec(spec)) return ParseGateRule(spec);
  const size_t colon = spec.find(':');
  const std::string_view name = spec.substr(0, colon);
  const std::string_view arg =
      colon == std::string_view::npos ? std::string_view() : spec.substr(colon + 1);
  if (name == "lvalue") {
    auto l = internal::ParseDouble(arg);
    if (!l || !std::isfinite(*l) || *l < 0.0 || *l > 100.0) {
      return InvalidArgument("decision rule '" + std::string(spec) +
                             "': expected lvalue:L with L a percentage in [0, 100]");
    }
    return std::make_unique<LValueRule>(*l);
  }
  return InvalidArgument("unknown decision rule '" + std::string(spec) + "' (expected lvalue:L, wilson:target=T, cp:target=T, ltt:alpha=A, distance:q=Q or A+B)");
}

}  // namespace forceverify

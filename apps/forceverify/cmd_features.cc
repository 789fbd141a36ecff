// forceverify features: PLACEHOLDER until its issue lands (registered so main links).
#include "commands.h"

namespace forceverify::cli {

void AddFeaturesCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("features", "(not built yet)");
  cmd->callback([exit_code] { *exit_code = ReportError(Error{ErrorCode::kUnavailable, "features: not built yet"}); });
}

}  // namespace forceverify::cli

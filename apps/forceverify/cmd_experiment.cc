// forceverify experiment: PLACEHOLDER until its issue lands (registered so main links).
#include "commands.h"

namespace forceverify::cli {

void AddExperimentCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("experiment", "(not built yet)");
  cmd->callback([exit_code] { *exit_code = ReportError(Error{ErrorCode::kUnavailable, "experiment: not built yet"}); });
}

}  // namespace forceverify::cli

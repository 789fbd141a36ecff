// forceverify classify: PLACEHOLDER until its issue lands (registered so main links).
#include "commands.h"

namespace forceverify::cli {

void AddClassifyCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("classify", "(not built yet)");
  cmd->callback([exit_code] { *exit_code = ReportError(Error{ErrorCode::kUnavailable, "classify: not built yet"}); });
}

}  // namespace forceverify::cli

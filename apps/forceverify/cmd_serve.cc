// forceverify serve: PLACEHOLDER until its issue lands (registered so main links).
#include "commands.h"

namespace forceverify::cli {

void AddServeCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("serve", "(not built yet)");
  cmd->callback([exit_code] { *exit_code = ReportError(Error{ErrorCode::kUnavailable, "serve: not built yet"}); });
}

}  // namespace forceverify::cli

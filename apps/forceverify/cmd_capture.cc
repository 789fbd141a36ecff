// forceverify capture: PLACEHOLDER until its issue lands (registered so main links).
#include "commands.h"

namespace forceverify::cli {

void AddCaptureCommands(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("capture", "(not built yet)");
  cmd->callback([exit_code] { *exit_code = ReportError(Error{ErrorCode::kUnavailable, "capture: not built yet"}); });
}

}  // namespace forceverify::cli

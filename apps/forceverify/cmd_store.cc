// forceverify store: PLACEHOLDER until its issue lands (registered so main links).
#include "commands.h"

namespace forceverify::cli {

void AddStoreCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("store", "(not built yet)");
  cmd->callback([exit_code] { *exit_code = ReportError(Error{ErrorCode::kUnavailable, "store: not built yet"}); });
}

}  // namespace forceverify::cli

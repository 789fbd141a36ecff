// forceverify: verify robotic insertions from force data. Thin shell over the library.
#include <cstdio>
#include <exception>

#include "commands.h"

namespace forceverify::cli {

int ReportError(const Error& error) {
  std::fprintf(stderr, "forceverify: %s\n", error.ToString().c_str());
  return error.code == ErrorCode::kInvalidArgument || error.code == ErrorCode::kNotFound ? 2 : 1;
}

}  // namespace forceverify::cli

int main(int argc, char** argv) {
  using namespace forceverify::cli;
  CLI::App app{"forceverify: verifies robotic insertions from force-torque data with an adaptive "
               "self-supervised k-NN and an abstention rule"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "forceverify 0.1.0");
  int exit_code = 0;
  AddFeaturesCommand(app, &exit_code);
  AddClassifyCommand(app, &exit_code);
  AddSimulateCommand(app, &exit_code);
  AddExperimentCommand(app, &exit_code);
  AddStoreCommand(app, &exit_code);
  AddServeCommand(app, &exit_code);
  AddCaptureCommands(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "forceverify: internal error: %s\n", e.what());
    return 1;
  }
  return exit_code;
}

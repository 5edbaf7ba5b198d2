// PLACEHOLDER registration: replaced by the module that implements `demo` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addDemo(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("demo", "simulate the demo scenario, run the odometry on it, print the ATE");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'demo' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

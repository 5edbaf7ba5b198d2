// PLACEHOLDER registration: replaced by the module that implements `simulate` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addSimulate(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("simulate", "render a thermal-inertial sequence (EuRoC layout + Kalibr yaml)");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'simulate' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

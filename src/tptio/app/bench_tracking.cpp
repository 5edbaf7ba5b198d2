// PLACEHOLDER registration: replaced by the module that implements `tracking` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addBenchTracking(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("tracking", "tracking accuracy/robustness/time per frontend");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'tracking' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

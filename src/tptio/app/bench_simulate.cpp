// PLACEHOLDER registration: replaced by the module that implements `simulate` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addBenchSimulate(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("simulate", "simulator frames per second");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'simulate' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

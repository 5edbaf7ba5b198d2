// PLACEHOLDER registration: replaced by the module that implements `detectors` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addBenchDetectors(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("detectors", "detector repeatability / FPN hit rate / time");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'detectors' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

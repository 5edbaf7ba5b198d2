// PLACEHOLDER registration: replaced by the module that implements `pipeline` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addBenchPipeline(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("pipeline", "end-to-end ATE/RPE/time per scenario and frontend");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'pipeline' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

// PLACEHOLDER registration: replaced by the module that implements `eval` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addEval(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("eval", "ATE/RPE of an estimated trajectory against ground truth");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'eval' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

// PLACEHOLDER registration: replaced by the module that implements `track` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addTrack(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("track", "run the frontend (detection + tracking) on a dataset");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'track' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

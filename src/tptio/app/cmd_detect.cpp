// PLACEHOLDER registration: replaced by the module that implements `detect` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addDetect(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("detect", "detect keypoints on one image");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'detect' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

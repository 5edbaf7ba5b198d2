// PLACEHOLDER registration: replaced by the module that implements `info` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addInfo(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("info", "describe a dataset: frames, IMU rate, time span, image format");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'info' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

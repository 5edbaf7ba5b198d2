// PLACEHOLDER registration: replaced by the module that implements `run` (see issues).
#include "tptio/app/command.h"
#include "tptio/core/log.h"

namespace tptio::app {
void addRun(CLI::App& app, Registry& reg) {
  auto* sub = app.add_subcommand("run", "run the odometry on an EuRoC/ASL folder or a ROS1 bag");
  reg.push_back({sub, [] {
    TPTIO_LOG(Error) << "'run' is not implemented in this build yet";
    return 1;
  }});
}
}  // namespace tptio::app

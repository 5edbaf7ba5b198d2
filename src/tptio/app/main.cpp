// tptio: thermal-inertial odometry. One executable, one subcommand per job.
#include <exception>
#include <iostream>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"

int main(int argc, char** argv) {
  using namespace tptio;
  CLI::App app{"tptio " TPTIO_VERSION
               " -- thermal-inertial odometry (ThermalPoint + radiometric KLT + sliding-window BA)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", TPTIO_VERSION);
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "only warnings and errors on stderr");
  app.add_flag("-v,--verbose", verbose, "debug messages on stderr");

  app::Registry reg;
  app::addDemo(app, reg);
  app::addRun(app, reg);
  app::addSimulate(app, reg);
  app::addEval(app, reg);
  app::addDetect(app, reg);
  app::addTrack(app, reg);
  app::addBench(app, reg);
  app::addInfo(app, reg);
  app::addConvert(app, reg);
  app::addReport(app, reg);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitBadInput;
  }
  log::setLevel(verbose ? log::Level::Debug : quiet ? log::Level::Warn : log::Level::Info);

  try {
    for (const auto& cmd : reg)
      if (cmd.sub->parsed() && cmd.run) return cmd.run();
    std::cerr << app.help();
    return kExitBadInput;
  } catch (const InputError& e) {
    TPTIO_LOG(Error) << e.what();
    return kExitBadInput;
  } catch (const std::exception& e) {
    TPTIO_LOG(Error) << "internal error: " << e.what();
    return kExitFailure;
  }
}

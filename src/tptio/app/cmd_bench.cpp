// `tptio bench <what>`: benchmarks that print a table (medians, ratios against a baseline
// measured in the same process).
#include "tptio/app/command.h"

namespace tptio::app {
void addBench(CLI::App& app, Registry& reg) {
  auto* bench = app.add_subcommand("bench", "benchmarks: simulate, tracking, detectors, pipeline, faults, soak");
  bench->require_subcommand(1);
  addBenchSimulate(*bench, reg);
  addBenchTracking(*bench, reg);
  addBenchDetectors(*bench, reg);
  addBenchPipeline(*bench, reg);
  addBenchBackend(*bench, reg);
  addBenchFaults(*bench, reg);
  addBenchSoak(*bench, reg);
}
}  // namespace tptio::app

#pragma once
// Subcommand registration for the single `tptio` executable. Each cmd_*.cpp adds one
// subcommand (its options and a function that runs it and returns the exit code); main()
// parses, runs the selected one, and maps exceptions to exit codes (core/error.h).
#include <CLI/CLI.hpp>
#include <functional>
#include <vector>

namespace tptio::app {

/// "a,b,,c" -> {"a", "b", "c"} (empty items dropped): list options such as --frontends.
std::vector<std::string> splitCommaList(const std::string& s);

struct Command {
  CLI::App* sub = nullptr;
  std::function<int()> run;
};
using Registry = std::vector<Command>;

void addDemo(CLI::App& app, Registry& reg);
void addRun(CLI::App& app, Registry& reg);
void addSimulate(CLI::App& app, Registry& reg);
void addEval(CLI::App& app, Registry& reg);
void addDetect(CLI::App& app, Registry& reg);
void addTrack(CLI::App& app, Registry& reg);
void addInfo(CLI::App& app, Registry& reg);
void addConvert(CLI::App& app, Registry& reg);  // cmd_convert.cpp
void addReport(CLI::App& app, Registry& reg);   // cmd_report.cpp
void addBench(CLI::App& app, Registry& reg);  // cmd_bench.cpp, calls the ones below
void addBenchSimulate(CLI::App& bench, Registry& reg);   // bench_simulate.cpp
void addBenchTracking(CLI::App& bench, Registry& reg);   // bench_tracking.cpp
void addBenchDetectors(CLI::App& bench, Registry& reg);  // bench_detectors.cpp
void addBenchPipeline(CLI::App& bench, Registry& reg);   // bench_pipeline.cpp
void addBenchFaults(CLI::App& bench, Registry& reg);     // bench_faults.cpp
void addBenchSoak(CLI::App& bench, Registry& reg);       // bench_soak.cpp
void addBenchBackend(CLI::App& bench, Registry& reg);    // bench_backend.cpp

}  // namespace tptio::app

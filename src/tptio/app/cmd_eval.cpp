// `tptio eval`: ATE/RPE of an estimated trajectory against ground truth, as evo / OpenVINS
// compute them (definitions in results/eval.h, formats in results/trajectory_io.h).
//
// Output: a readable table on stdout; with --json the JSON object instead (stdout carries
// nothing else, so `tptio eval ... --json | jq .ate_rmse_m` works); --json-file FILE writes
// the JSON to a file as well. Diagnostics (detected formats, skipped rows) go to stderr.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/results/eval.h"
#include "tptio/results/trajectory_io.h"

namespace tptio::app {
namespace {

struct EvalArgs {
  std::string gt, est;
  std::string align = "posyaw";
  double max_dt = 0.01;
  bool json = false;
  std::string json_file;
  std::string errors_csv;
  std::vector<double> segments;
};

Trajectory load(const std::string& path, const char* role) {
  results::TrajectoryReadReport rep;
  Trajectory t = results::readTrajectory(path, &rep);
  TPTIO_LOG(Info) << role << ": " << path << ": " << t.size() << " poses, " << rep.describe()
                  << (rep.skipped_duplicate_time ? ", " + std::to_string(rep.skipped_duplicate_time) + " duplicate rows skipped" : "")
                  << (rep.skipped_truncated_last_line ? ", incomplete last line skipped" : "");
  return t;
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw InputError(where(path, 0, "cannot create file"));
  out << text;
  if (!out) throw InputError(where(path, 0, "write failed"));
}

int runEval(const EvalArgs& a) {
  results::EvalOptions opt;
  opt.alignment = results::parseAlignment(a.align);
  opt.max_dt_s = a.max_dt;
  opt.segment_lengths_m = a.segments;
  const Trajectory gt = load(a.gt, "gt");
  const Trajectory est = load(a.est, "est");
  const results::EvalResult r = results::evaluate(gt, est, opt);
  const std::string json = results::toJson(r) + "\n";
  if (!a.json_file.empty()) writeText(a.json_file, json);
  if (!a.errors_csv.empty()) {
    std::string csv = "# t[s], ate_trans_m, ate_rot_deg (alignment " + std::string(results::toString(r.alignment)) + ")\n";
    char buf[128];
    for (std::size_t i = 0; i < r.times.size(); ++i) {
      std::snprintf(buf, sizeof(buf), ",%.9f,%.9f\n", r.ate_trans_per_pose[i], r.ate_rot_per_pose[i]);
      csv += results::formatSeconds(r.times[i]) + buf;
    }
    writeText(a.errors_csv, csv);
  }
  if (a.json) {
    std::cout << json << std::flush;
  } else {
    std::cout << "gt:  " << a.gt << "\nest: " << a.est << "\n" << results::formatTable(r) << std::flush;
  }
  return kExitOk;
}

}  // namespace

void addEval(CLI::App& app, Registry& reg) {
  auto args = std::make_shared<EvalArgs>();
  auto* sub = app.add_subcommand("eval", "ATE/RPE of an estimated trajectory against ground truth (as evo/OpenVINS)");
  sub->footer(
      "Files: TUM (t[s] x y z qx qy qz qw; spaces or commas) or EuRoC csv (t[ns] x y z qw qx qy qz ...),\n"
      "detected from the content (see results/trajectory_io.h). Poses are associated by nearest\n"
      "timestamp (|dt| <= --max-dt, each gt pose used once), the estimate is aligned onto the gt\n"
      "(posyaw: yaw + translation, the 4 unobservable DoF of a VIO; se3; sim3 adds scale; none),\n"
      "then ATE (translation m, rotation deg, % of gt path length), RPE over gt path distances\n"
      "(default 8,16,24,32,40 m, or 10..50 % of a path shorter than 80 m) and per-frame RPE.");
  sub->add_option("--gt", args->gt, "ground-truth trajectory file")->required();
  sub->add_option("--est", args->est, "estimated trajectory file")->required();
  sub->add_option("--align", args->align, "alignment: posyaw | se3 | sim3 | none")
      ->check(CLI::IsMember({"posyaw", "se3", "sim3", "none"}, CLI::ignore_case))
      ->capture_default_str();
  sub->add_option("--max-dt", args->max_dt, "association tolerance in seconds")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--segments", args->segments, "RPE segment lengths in metres, e.g. 1,2,5")->delimiter(',');
  sub->add_flag("--json", args->json, "print the result as JSON on stdout instead of the table");
  sub->add_option("--json-file", args->json_file, "also write the JSON result to this file");
  sub->add_option("--errors-csv", args->errors_csv, "write per-pose ATE (t, translation m, rotation deg) to this csv");
  reg.push_back({sub, [args] { return runEval(*args); }});
}

}  // namespace tptio::app

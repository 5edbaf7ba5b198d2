// tptio report RUN_DIR [--gt FILE] [--out DIR]: (re)builds RUN_DIR/report.html and
// RUN_DIR/plots/*.png from the files a run wrote (formats: results/report.h).
#include <memory>
#include <string>

#include "tptio/app/command.h"
#include "tptio/core/log.h"
#include "tptio/odometry/report_png.h"

namespace tptio::app {

void addReport(CLI::App& app, Registry& reg) {
  struct Opts {
    results::ReportInputs in;
    std::string out, alignment = "posyaw";
  };
  auto o = std::make_shared<Opts>();
  auto* sub = app.add_subcommand("report", "write report.html + plots/*.png for a run folder (trajectory_tum.txt, "
                                           "timing.csv, frontend.csv, events.csv)");
  sub->add_option("run_dir", o->in.run_dir, "output folder of `tptio run`")->required()->check(CLI::ExistingDirectory);
  sub->add_option("--gt", o->in.ground_truth, "ground truth (EuRoC csv or TUM); default RUN/ground_truth.csv if present")
      ->check(CLI::ExistingFile);
  sub->add_option("--trajectory", o->in.trajectory, "estimate to plot (default RUN/trajectory_tum.txt)")
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o->out, "folder for report.html and plots/ (default: RUN)");
  sub->add_option("--align", o->alignment, "alignment for ATE/RPE: posyaw, se3, sim3, none")->default_val("posyaw");
  sub->add_option("--title", o->in.title, "page title");
  reg.push_back({sub, [o] {
    o->in.eval.alignment = results::parseAlignment(o->alignment);
    const std::string out = o->out.empty() ? o->in.run_dir : o->out;
    const results::ReportResult r = odometry::writeRunReport(o->in, out);
    for (const auto& w : r.warnings) TPTIO_LOG(Warn) << w;
    if (r.eval)
      TPTIO_LOG(Info) << "ATE " << r.eval->ate_trans_m.rmse << " m rmse (" << results::toString(r.eval->alignment)
                      << ", " << r.eval->associated_poses << " poses)";
    TPTIO_LOG(Info) << "wrote " << r.html_path << " and " << r.figures.size() << " plots in " << out << "/plots";
    return 0;
  }});
}

}  // namespace tptio::app

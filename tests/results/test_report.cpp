// Report: run-file formats (writers and readers), plot geometry, and the HTML built from a
// synthetic run whose errors are known in closed form.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include "tptio/core/error.h"
#include "tptio/results/plot.h"
#include "tptio/results/report.h"
#include "tptio/results/trajectory_io.h"

namespace tptio::results {
namespace {

namespace fs = std::filesystem;

struct Tmp {
  fs::path path;
  Tmp() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() /
           ("tptio_report_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Tmp() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& n) const { return (path / n).string(); }
};

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

constexpr Timestamp kT0 = 1403715273262142976LL;

// Ground truth: a 10 m radius circle at 1 m/s (63 s). Estimate: the gt seen from a world rotated
// by 30 deg yaw and shifted, plus +-5 cm alternating in z (mean zero: posyaw alignment cannot
// absorb it), so the ATE translation rmse is exactly 0.05 m.
void writeRun(const fs::path& dir, bool with_files = true) {
  Trajectory gt, est;
  const SE3 T_est_gt{Quat(Eigen::AngleAxisd(M_PI / 6, Vec3::UnitZ())), Vec3(3, -2, 0.5)};
  for (int k = 0; k < 630; ++k) {
    const double a = 0.01 * k;  // rad: 0.1 s steps at 1 m/s on r = 10 m
    StampedPose p;
    p.t = kT0 + static_cast<Timestamp>(k) * 100000000LL;
    p.T_w_b.q = Quat(Eigen::AngleAxisd(a + M_PI / 2, Vec3::UnitZ()));
    p.T_w_b.t = Vec3(10 * std::cos(a), 10 * std::sin(a), 1.0);
    gt.push_back(p);
    StampedPose e = p;
    e.T_w_b = T_est_gt * p.T_w_b;
    e.T_w_b.t.z() += (k % 2 == 0 ? 0.05 : -0.05);
    est.push_back(e);
  }
  writeTum((dir / "trajectory_tum.txt").string(), est, "T_w_b");
  writeEurocGroundTruth((dir / "gt.csv").string(), [&] {
    std::vector<NavState> s;
    for (const auto& p : gt) s.push_back({p.t, p.T_w_b, Vec3::Zero(), Vec3::Zero(), Vec3::Zero()});
    return s;
  }());
  if (!with_files) return;
  TimingCsvWriter timing;
  timing.open((dir / "timing.csv").string(), {"frontend", "backend", "total"});
  FrontendCsvWriter fe;
  fe.open((dir / "frontend.csv").string());
  for (int k = 0; k < 630; ++k) {
    const Timestamp t = kT0 + static_cast<Timestamp>(k) * 100000000LL;
    const double f = 5.0 + (k % 7), b = 12.0 + (k % 11);
    timing.write(t, {f, b, f + b});
    fe.write({t, 150 - (k % 30 == 0 ? 100 : 0), 3.0 + (k % 40) * 0.5, k == 300 || k == 301});
  }
  EventsCsvWriter ev;
  ev.open((dir / "events.csv").string());
  ev.write(kT0 + 1000000000LL, "init", "initialized after 1.0 s, gravity aligned");
  ev.write(kT0 + 30000000000LL, "nuc", "frozen frame (NUC), no visual update");
  ev.write(kT0 + 45000000000LL, "reset", "estimator reset: too few features, <b>recovered</b>\nsecond line");
}

TEST(RunFiles, WritersAndReadersRoundTrip) {
  Tmp d;
  writeRun(d.path);
  std::vector<std::string> warn;
  const TimingTable t = readTimingCsv(d.file("timing.csv"), &warn);
  ASSERT_EQ(t.stages, (std::vector<std::string>{"frontend", "backend", "total"}));
  ASSERT_EQ(t.t.size(), 630u);
  EXPECT_EQ(t.t[3], kT0 + 300000000LL);
  EXPECT_DOUBLE_EQ(t.ms[0][3], 8.0);
  EXPECT_DOUBLE_EQ(t.ms[2][3], 8.0 + 15.0);
  const auto fe = readFrontendCsv(d.file("frontend.csv"), &warn);
  ASSERT_EQ(fe.size(), 630u);
  EXPECT_EQ(fe[0].num_features, 50);
  EXPECT_EQ(fe[1].num_features, 150);
  EXPECT_DOUBLE_EQ(fe[2].mean_track_length, 4.0);
  EXPECT_TRUE(fe[300].frozen);
  EXPECT_FALSE(fe[299].frozen);
  const auto ev = readEventsCsv(d.file("events.csv"), &warn);
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[1].kind, "nuc");
  EXPECT_EQ(ev[2].message, "estimator reset: too few features, <b>recovered</b> second line");  // commas kept
  EXPECT_TRUE(warn.empty());
}

TEST(RunFiles, FrontendRowOfAFrame) {
  FrameFeatures ff;
  ff.t = 42;
  ff.frozen = true;
  for (int len : {1, 4, 10}) {
    FeatureObservation o;
    o.track_length = len;
    ff.features.push_back(o);
  }
  const FrontendRow r = frontendRowOf(ff);
  EXPECT_EQ(r.t, 42);
  EXPECT_EQ(r.num_features, 3);
  EXPECT_DOUBLE_EQ(r.mean_track_length, 5.0);
  EXPECT_TRUE(r.frozen);
  EXPECT_DOUBLE_EQ(frontendRowOf(FrameFeatures{}).mean_track_length, 0.0);
}

TEST(RunFiles, BadRowsAreSkippedWithFileAndLine) {
  Tmp d;
  std::ofstream(d.file("frontend.csv")) << "timestamp_ns,num_features,mean_track_length,frozen\n"
                                        << "100,12,3.5,0\n"
                                        << "200,x,3.5,0\n"
                                        << "300,12,3.5,2\n"
                                        << "400,13,4.5,1\n"
                                        << "500,1";  // truncated last line
  std::vector<std::string> warn;
  const auto fe = readFrontendCsv(d.file("frontend.csv"), &warn);
  ASSERT_EQ(fe.size(), 2u);
  EXPECT_EQ(fe[1].t, 400);
  ASSERT_EQ(warn.size(), 3u);
  EXPECT_NE(warn[0].find("frontend.csv:3:"), std::string::npos) << warn[0];
  EXPECT_NE(warn[1].find("frontend.csv:4:"), std::string::npos) << warn[1];
  std::ofstream(d.file("timing.csv")) << "t,frontend_ms\n1,2\n";
  EXPECT_THROW(readTimingCsv(d.file("timing.csv")), InputError);
  EXPECT_THROW(readEventsCsv(d.file("missing.csv")), InputError);
  TimingCsvWriter w;
  w.open(d.file("t2.csv"), {"a", "b"});
  EXPECT_THROW(w.write(1, {1.0}), std::invalid_argument);
}

TEST(Plot, NiceAxisCoversRangeWithRoundSteps) {
  const plot::Axis a = plot::niceAxis(0.13, 9.7, 5);
  EXPECT_LE(a.lo, 0.13);
  EXPECT_GE(a.hi, 9.7);
  ASSERT_GE(a.ticks.size(), 3u);
  const double step = a.ticks[1] - a.ticks[0];
  EXPECT_DOUBLE_EQ(step, 2.0);
  EXPECT_EQ(plot::tickLabel(0.25, 0.05), "0.25");
  EXPECT_EQ(plot::tickLabel(1200, 200), "1200");
  EXPECT_EQ(plot::tickLabel(-0.0, 0.5), "0");
  const plot::Axis flat = plot::niceAxis(3.0, 3.0);  // constant data still gets a range
  EXPECT_LT(flat.lo, 3.0);
  EXPECT_GT(flat.hi, 3.0);
}

TEST(Plot, EqualAspectUsesOneScaleForBothAxes) {
  plot::Figure f;
  f.equal_aspect = true;
  f.width = 700, f.height = 400;
  f.series.push_back({"a", {0, 100}, {0, 1}});
  const plot::Layout L = plot::computeLayout(f);
  const double sx = (L.px(100) - L.px(0)) / 100.0, sy = (L.py(0) - L.py(1)) / 1.0;
  EXPECT_NEAR(sx, sy, 1e-9);
  EXPECT_GE(L.px(0), L.plotLeft());
  EXPECT_LE(L.px(100), L.plotRight());
}

TEST(Plot, DecimateAndHistogram) {
  std::vector<double> x, y;
  for (int i = 0; i < 10001; ++i) x.push_back(i), y.push_back(2 * i);
  plot::decimate(x, y, 1000);
  EXPECT_LE(x.size(), 1001u);
  EXPECT_EQ(x.back(), 10000);
  EXPECT_EQ(y.back(), 20000);
  std::vector<double> centers;
  const auto h = plot::histogram({0.1, 0.2, 0.9, 5.0, -1.0}, 0.0, 1.0, 2, &centers);
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h[0], 3);  // 0.1, 0.2, -1 (clamped)
  EXPECT_EQ(h[1], 2);  // 0.9, 5 (clamped)
  EXPECT_DOUBLE_EQ(centers[1], 0.75);
}

TEST(Report, SyntheticRunWithGroundTruthHasEveryFigureAndKnownAte) {
  Tmp d;
  writeRun(d.path);
  ReportInputs in;
  in.run_dir = d.path.string();
  in.ground_truth = d.file("gt.csv");
  const ReportResult r = writeReport(in, d.file("out"));
  ASSERT_TRUE(r.eval.has_value());
  EXPECT_NEAR(r.eval->ate_trans_m.rmse, 0.05, 1e-6);
  EXPECT_NEAR(r.eval->ate_rot_deg.rmse, 0.0, 1e-6);
  const std::string page = slurp(r.html_path);
  ASSERT_FALSE(page.empty());
  const std::vector<std::string> ids = {"trajectory_top", "trajectory_side", "error_position", "error_orientation",
                                        "features",       "track_length",    "timing_histogram"};
  ASSERT_EQ(r.figures.size(), ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_EQ(r.figures[i].id, ids[i]);
    EXPECT_NE(page.find("id=\"fig_" + ids[i] + "\""), std::string::npos) << ids[i];
  }
  EXPECT_EQ(count(page, "<figure class=\"plot\""), ids.size());
  EXPECT_EQ(count(page, "<svg"), ids.size());
  // Self-contained: no external resource, no non-finite number in the SVG.
  EXPECT_EQ(page.find("http://"), page.find("http://www.w3.org/2000/svg"));
  EXPECT_EQ(page.find("https://"), std::string::npos);
  EXPECT_EQ(page.find("src="), std::string::npos);
  EXPECT_EQ(page.find("nan"), std::string::npos);
  EXPECT_EQ(page.find("inf\""), std::string::npos);
  // ATE table value, event markers (nuc + reset + init on both time plots), escaped message.
  EXPECT_NE(page.find("<td>0.050</td>"), std::string::npos);
  EXPECT_EQ(count(page, "<line class=\"marker\""), 3u * 4u);  // error_position, error_orientation, features, track_length
  EXPECT_NE(page.find("&lt;b&gt;recovered&lt;/b&gt;"), std::string::npos);
  EXPECT_EQ(page.find("<b>recovered"), std::string::npos);
  EXPECT_NE(page.find("data-report-status"), std::string::npos);  // the check script
  EXPECT_NE(page.find("<td class=\"l\">backend</td>"), std::string::npos);
  for (const auto& w : r.warnings) EXPECT_EQ(w.rfind("evaluation: ", 0), 0u) << w;  // only eval's notes
}

TEST(Report, TimingCsvWithPerFrameColumnsGivesFrontendPlotAndEvents) {
  Tmp d;
  writeRun(d.path, false);
  std::ofstream t(d.file("timing.csv"));
  t << "timestamp_ns,status,valid,frozen,keyframe,reset,features,features_used,load_ms,frontend_ms,backend_ms,"
       "total_ms,latency_ms\n";
  for (int k = 0; k < 100; ++k)
    t << kT0 + k * 100000000LL << "," << (k < 5 ? "initializing" : "ok") << "," << (k >= 5 && k != 50) << ","
      << (k == 30) << ",0," << (k == 50) << "," << 100 + k << ",80,0.5,4.0,10.0,14.5,0\n";
  t.close();
  const TimingTable tt = readTimingCsv(d.file("timing.csv"));
  EXPECT_EQ(tt.stages, (std::vector<std::string>{"load", "frontend", "backend", "total", "latency"}));
  ASSERT_EQ(tt.t.size(), 100u);
  EXPECT_TRUE(std::isnan(tt.other.at("status")[0]));
  EXPECT_EQ(tt.other.at("features")[7], 107);
  ReportInputs in;
  in.run_dir = d.path.string();
  in.ground_truth = d.file("gt.csv");
  std::string page;
  const ReportResult r = buildReport(in, &page);
  std::vector<std::string> ids;
  for (const auto& f : r.figures) ids.push_back(f.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"trajectory_top", "trajectory_side", "error_position", "error_orientation",
                                           "features", "timing_histogram"}));  // no track length column
  EXPECT_NE(page.find("2 init, 1 reset"), std::string::npos);  // at k = 5 and k = 51 (after the reset at 50)
}

TEST(Report, WithoutGroundTruthOrOptionalFiles) {
  Tmp d;
  writeRun(d.path, /*with_files=*/false);
  ReportInputs in;
  in.run_dir = d.path.string();
  const ReportResult r = writeReport(in, d.file("out"));
  EXPECT_FALSE(r.eval.has_value());
  ASSERT_EQ(r.figures.size(), 2u);  // trajectory views only
  const std::string page = slurp(r.html_path);
  EXPECT_NE(page.find("No ground truth"), std::string::npos);
  EXPECT_NE(page.find("No frontend.csv"), std::string::npos);
  EXPECT_NE(page.find("No timing.csv"), std::string::npos);
  // Ground truth found in the run folder by name.
  fs::copy_file(d.file("gt.csv"), d.file("ground_truth.csv"));
  EXPECT_TRUE(writeReport(in, d.file("out2")).eval.has_value());
}

TEST(Report, MismatchedTimesBecomeAWarningAndMissingTrajectoryAnError) {
  Tmp d;
  writeRun(d.path, false);
  // Ground truth from another day: nothing associates.
  std::ofstream(d.file("other_gt.txt")) << "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n3.0 2 0 0 0 0 0 1\n";
  ReportInputs in;
  in.run_dir = d.path.string();
  in.ground_truth = d.file("other_gt.txt");
  const ReportResult r = writeReport(in, d.file("out"));
  EXPECT_FALSE(r.eval.has_value());
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("evaluation skipped"), std::string::npos);
  ReportInputs none;
  none.run_dir = d.file("nothing_here");
  EXPECT_THROW(writeReport(none, d.file("out3")), InputError);
}

}  // namespace
}  // namespace tptio::results

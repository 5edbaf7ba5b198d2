// `tptio report` on a synthetic run folder, then the page loaded in Debian's headless Chromium:
// the page's own script marks every figure whose SVG drew its series with a non-empty bounding
// box and records script errors; --dump-dom shows those marks. Also `tptio convert` end to end.
// Skipped when chromium is not installed.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tptio/odometry/track_video.h"
#include "tptio/results/report.h"
#include "tptio/results/trajectory_io.h"

namespace tptio {
namespace {

namespace fs = std::filesystem;

struct Tmp {
  fs::path path;
  Tmp() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() / ("tptio_chromium_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Tmp() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// Runs a shell command; returns its exit status and stdout.
int run(const std::string& cmd, std::string* out = nullptr) {
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  std::string s;
  char buf[8192];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) s.append(buf, n);
  const int st = ::pclose(p);
  if (out) *out = s;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string attr(const std::string& dom, const std::string& name) {
  const std::regex re(name + "=\"([^\"]*)\"");
  std::smatch m;
  return std::regex_search(dom, m, re) ? m[1].str() : std::string("<missing>");
}

void writeRun(const fs::path& dir) {
  constexpr Timestamp t0 = 1600000000000000000LL;
  Trajectory gt, est;
  for (int k = 0; k < 400; ++k) {
    const double a = 0.015 * k;
    StampedPose p;
    p.t = t0 + k * 50000000LL;
    p.T_w_b.q = Quat(Eigen::AngleAxisd(a, Vec3::UnitZ()));
    p.T_w_b.t = Vec3(5 * std::cos(a), 5 * std::sin(a), 0.3 * std::sin(3 * a));
    gt.push_back(p);
    StampedPose e = p;
    e.T_w_b.t += Vec3(0.02 * std::sin(0.1 * k), 0.03 * std::cos(0.07 * k), 0.01 * k / 400.0);
    est.push_back(e);
  }
  results::writeTum((dir / "trajectory_tum.txt").string(), est, "T_w_b");
  results::writeTum((dir / "gt_tum.txt").string(), gt, "ground truth T_w_b");
  results::TimingCsvWriter timing;
  timing.open((dir / "timing.csv").string(), {"frontend", "backend", "total"});
  results::FrontendCsvWriter fe;
  fe.open((dir / "frontend.csv").string());
  for (int k = 0; k < 400; ++k) {
    const Timestamp t = t0 + k * 50000000LL;
    timing.write(t, {3.0 + k % 5, 9.0 + k % 13, 12.0 + k % 5 + k % 13});
    fe.write({t, 120 + (k % 17), 2.0 + (k % 50) * 0.4, k == 200});
  }
  results::EventsCsvWriter ev;
  ev.open((dir / "events.csv").string());
  ev.write(t0 + 500000000LL, "init", "initialized");
  ev.write(t0 + 10000000000LL, "nuc", "NUC freeze");
  ev.write(t0 + 15000000000LL, "reset", "reset");
}

TEST(ReportChromium, EveryFigureRendersWithoutErrors) {
  Tmp tmp;
  writeRun(tmp.path);
  const std::string tptio = TPTIO_BINARY;
  std::string out;
  ASSERT_EQ(run("'" + tptio + "' -q report '" + tmp.path.string() + "' --gt '" + (tmp.path / "gt_tum.txt").string() +
                    "' 2>&1",
                &out),
            0)
      << out;
  const fs::path html = tmp.path / "report.html";
  ASSERT_TRUE(fs::exists(html));
  // PNG copies of the 7 plots, drawn (not blank).
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(tmp.path / "plots")) {
    const cv::Mat img = cv::imread(e.path().string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << e.path();
    cv::Mat gray;
    cv::cvtColor(img, gray, cv::COLOR_BGR2GRAY);
    EXPECT_GT(cv::countNonZero(gray < 200), 500) << e.path() << " looks blank";
    ++pngs;
  }
  EXPECT_EQ(pngs, 7);

  std::string chromium;
  if (!odometry::findExecutable("chromium", &chromium) && !odometry::findExecutable("chromium-browser", &chromium))
    GTEST_SKIP() << "chromium not installed";
  const std::string flags = " --headless --no-sandbox --disable-gpu --disable-background-networking "
                            "--disable-component-update --disable-sync --no-first-run --virtual-time-budget=5000 "
                            "--user-data-dir='" + (tmp.path / "profile").string() + "'";
  std::string dom;
  ASSERT_EQ(run("timeout 180 '" + chromium + "'" + flags + " --dump-dom 'file://" + html.string() + "' 2>/dev/null", &dom),
            0);
  ASSERT_NE(dom.find("<body"), std::string::npos) << dom.substr(0, 500);
  EXPECT_EQ(attr(dom, "data-figures-total"), "7");
  EXPECT_EQ(attr(dom, "data-figures-ok"), "7") << "not rendered: " << attr(dom, "data-figures-bad");
  EXPECT_EQ(attr(dom, "data-errors"), "");
  EXPECT_EQ(attr(dom, "data-report-status"), "ok");
  for (const char* id : {"trajectory_top", "trajectory_side", "error_position", "error_orientation", "features",
                         "track_length", "timing_histogram"})
    EXPECT_NE(dom.find(std::string("id=\"fig_") + id + "\" data-rendered=\"yes\""), std::string::npos) << id;

  // A screenshot of the page is not blank either.
  const fs::path shot = tmp.path / "shot.png";
  ASSERT_EQ(run("cd '" + tmp.path.string() + "' && timeout 180 '" + chromium + "'" + flags +
                    " --window-size=1280,2400 --screenshot='" + shot.string() + "' 'file://" + html.string() +
                    "' >/dev/null 2>&1"),
            0);
  const cv::Mat img = cv::imread(shot.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty());
  EXPECT_GT(cv::countNonZero(img < 128), 5000);
}

TEST(ReportChromium, ReportOnAFolderWithoutTrajectoryIsBadInput) {
  Tmp tmp;
  std::string out;
  EXPECT_EQ(run("'" + std::string(TPTIO_BINARY) + "' report '" + tmp.path.string() + "' 2>&1", &out), 2) << out;
  EXPECT_NE(out.find("trajectory_tum.txt"), std::string::npos) << out;
}

}  // namespace
}  // namespace tptio

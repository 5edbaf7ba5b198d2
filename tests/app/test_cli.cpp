// Drives the tptio binary: every subcommand has --help, bad invocations give exit code 2.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <string>

namespace {
struct Result {
  int rc = -1;
  std::string out;
};

Result runTptio(const std::string& args) {
  const std::string cmd = std::string(TPTIO_BINARY) + " " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}
}  // namespace

TEST(Cli, TopLevelHelpListsEverySubcommand) {
  const Result r = runTptio("--help");
  EXPECT_EQ(r.rc, 0);
  for (const char* sub : {"demo", "run", "simulate", "eval", "detect", "track", "bench", "info"})
    EXPECT_NE(r.out.find(sub), std::string::npos) << sub << " missing in:\n" << r.out;
}

TEST(Cli, EverySubcommandHasHelp) {
  for (const char* sub : {"demo", "run", "simulate", "eval", "detect", "track", "bench", "info",
                          "bench simulate", "bench tracking", "bench detectors", "bench pipeline"}) {
    const Result r = runTptio(std::string(sub) + " --help");
    EXPECT_EQ(r.rc, 0) << sub << ":\n" << r.out;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub;
  }
}

TEST(Cli, NoSubcommandOrUnknownOptionIsBadInput) {
  EXPECT_EQ(runTptio("").rc, 2);
  EXPECT_EQ(runTptio("info --no-such-option").rc, 2);
  EXPECT_EQ(runTptio("frobnicate").rc, 2);
}

TEST(Cli, MissingDatasetIsBadInputWithPath) {
  const Result r = runTptio("info /nonexistent/dataset/dir");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("/nonexistent/dataset/dir"), std::string::npos) << r.out;
}

// The tracking bench reports each NUC freeze (length, tracks in view and kept, reasons of the
// losses): nuc_storm's first freeze (11 frames at 4.3 s, seed 1) with its tracks surviving.
TEST(Cli, BenchTrackingReportsEachNucFreeze) {
  const Result r = runTptio("bench tracking --scenario nuc_storm --duration 5 --seed 1 --frontends radiometric");
  ASSERT_EQ(r.rc, 0) << r.out;
  const std::size_t rendered = r.out.find("rendered");
  ASSERT_NE(rendered, std::string::npos) << r.out;
  int frozen = -1;
  ASSERT_EQ(std::sscanf(r.out.c_str() + rendered, "rendered %*d frames in %*f s (%d frozen", &frozen), 1)
      << r.out;
  const std::size_t at = r.out.find("freeze of");
  ASSERT_NE(at, std::string::npos) << r.out;
  int frames = 0, in_view = 0, kept = 0, tracked = 0, tracked_kept = 0;
  ASSERT_EQ(std::sscanf(r.out.c_str() + at, "freeze of %d frames: %d in view, %d kept (seen in >= 2 frames: %d, %d kept)",
                        &frames, &in_view, &kept, &tracked, &tracked_kept),
            5)
      << r.out.substr(at, 200);
  EXPECT_EQ(frames, frozen);
  EXPECT_EQ(r.out.find("freeze of", at + 1), std::string::npos) << "one freeze in 5 s";
  EXPECT_GT(in_view, 50);
  EXPECT_LE(tracked, in_view);
  EXPECT_LE(tracked_kept, kept);
  EXPECT_GE(kept, 0.85 * in_view) << r.out.substr(at, 300);  // 94 of 102 when written
  EXPECT_NE(r.out.find("NUC survival of the"), std::string::npos);
}

// The detector bench renders a scenario's frames itself; the equal-count column compares every
// detector at the pair's smallest count (no more points than the sparsest detector kept).
TEST(Cli, BenchDetectorsRendersAScenario) {
  const Result r = runTptio("bench detectors --scenario demo --frames 4 --detectors harris,gftt --time-reps 1");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("4 images from scenario demo"), std::string::npos) << r.out;
  double kp[2] = {0, 0}, kp_equal[2] = {0, 0};
  const char* names[2] = {"\nharris ", "\ngftt "};
  for (int i = 0; i < 2; ++i) {
    const std::size_t at = r.out.find(names[i]);
    ASSERT_NE(at, std::string::npos) << r.out;
    double rep_a = -1, rep_b, hit, chance, t[4], kp_b, rep_equal = -1;
    ASSERT_EQ(std::sscanf(r.out.c_str() + at + std::string(names[i]).size(), "%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf",
                          &rep_a, &rep_b, &hit, &chance, &t[0], &t[1], &t[2], &t[3], &kp[i], &kp_b, &rep_equal, &kp_equal[i]),
              12)
        << r.out.substr(at, 200);
    EXPECT_GT(rep_a, 0.0);
    EXPECT_LE(rep_a, 1.0);
    EXPECT_GT(rep_equal, 0.0);
    EXPECT_LE(rep_equal, 1.0);
  }
  EXPECT_EQ(kp_equal[0], kp_equal[1]);
  EXPECT_LE(kp_equal[0], std::min(kp[0], kp[1]) + 0.5);
  EXPECT_EQ(runTptio("bench detectors --scenario demo --images /tmp").rc, 2);
  EXPECT_EQ(runTptio("bench detectors --scenario no_such_scenario").rc, 2);
}

// Drives the tptio binary: every subcommand has --help, bad invocations give exit code 2.
#include <gtest/gtest.h>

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

// Progress bar text and behaviour. app/ is not a library, so the one source file is compiled
// into this test directly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "tptio/app/progress.cpp"  // NOLINT: see above

namespace tptio::app {
namespace {

TEST(Progress, DurationFormat) {
  EXPECT_EQ(formatDuration(7.4), "0:07");
  EXPECT_EQ(formatDuration(725), "12:05");
  EXPECT_EQ(formatDuration(3723), "1:02:03");
  EXPECT_EQ(formatDuration(-1), "--:--");
}

TEST(Progress, LineWithBarRateAndEta) {
  // 340 of 1000 in 10 s: 34 /s, 660 left -> 19.4 s.
  EXPECT_EQ(formatProgressLine("run", 340, 1000, 10.0, 10), "run [###.......]  34%  340/1000  34.0/s  ETA 0:19");
  EXPECT_EQ(formatProgressLine("run", 1000, 1000, 20.0, 4), "run [####] 100%  1000/1000  50.0/s  0:20");
  EXPECT_EQ(formatProgressLine("scan", 12, 0, 2.0), "scan  12  6.0/s  0:02");  // unknown total
}

TEST(Progress, WritesOnlyWhenEnabledAndEndsTheLine) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    Progress p("sim", 4, f, /*enabled=*/true, /*min_interval_s=*/0.0);
    for (int i = 1; i <= 4; ++i) p.update(static_cast<std::size_t>(i));
    p.finish();
    p.finish();  // idempotent
  }
  std::rewind(f);
  std::string out(4096, '\0');
  out.resize(std::fread(&out[0], 1, out.size(), f));
  std::fclose(f);
  EXPECT_EQ(out.back(), '\n');
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1);
  EXPECT_NE(out.find("\rsim ["), std::string::npos);
  EXPECT_NE(out.find("4/4"), std::string::npos);

  std::FILE* g = std::tmpfile();
  {
    Progress quiet("sim", 4, g, /*enabled=*/false);
    quiet.update(2);
    EXPECT_EQ(quiet.done(), 2u);
  }
  EXPECT_EQ(std::ftell(g), 0L);
  std::fclose(g);
}

}  // namespace
}  // namespace tptio::app

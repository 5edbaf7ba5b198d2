// `tptio run --video`, `tptio track --video` and OUT/frontend.csv, driven through the binary on
// the tiny simulated sequence (tiny_dataset.h).
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "tiny_dataset.h"
#include "tptio/odometry/track_video.h"

namespace tptio::apptest {
namespace {

// Frames of a video as ffprobe decodes them; -1 without ffprobe.
long videoFrames(const fs::path& mp4) {
  if (!odometry::findExecutable("ffprobe")) return -1;
  const CommandResult r = runCommand("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                     "stream=nb_read_frames -of csv=p=0 " + quoted(mp4));
  return r.rc == 0 ? std::stol(r.output) : -2;
}

long dataRows(const fs::path& csv) { return static_cast<long>(readLines(csv).size()) - 1; }

// Pixels drawn in the track colours (BGR): red (40,40,230) for long tracks, blue (230,120,30).
void countTrackPixels(const cv::Mat& bgr, int* red, int* blue) {
  *red = *blue = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      *red += p[2] > 180 && p[1] < 90 && p[0] < 90;
      *blue += p[0] > 180 && p[1] > 80 && p[1] < 160 && p[2] < 90;
    }
}

TEST(RunOutputs, VideoFrontendCsvAndReportFigures) {
  if (!odometry::findExecutable("ffmpeg")) GTEST_SKIP() << "ffmpeg not installed";
  TestDir dir;
  const fs::path out = dir / "run";
  const CommandResult r = tptio("-q run " + quoted(tinyDataset()) + " --out " + quoted(out) + " --video --report");
  ASSERT_EQ(r.rc, 0) << r.output;
  const long frames = dataRows(out / "timing.csv");
  EXPECT_GE(frames, 85);  // 3 s at 30 Hz, none skipped

  // frontend.csv: the documented header, one row per processed frame, real features and tracks.
  const auto fe = readLines(out / "frontend.csv");
  ASSERT_FALSE(fe.empty());
  EXPECT_EQ(fe[0], "timestamp_ns,num_features,mean_track_length,frozen");
  EXPECT_EQ(static_cast<long>(fe.size()) - 1, frames);
  int with_features = 0;
  double max_length = 0;
  for (std::size_t i = 1; i < fe.size(); ++i) {
    long long t;
    int n, frozen;
    double len;
    ASSERT_EQ(std::sscanf(fe[i].c_str(), "%lld,%d,%lf,%d", &t, &n, &len, &frozen), 4) << fe[i];
    with_features += n >= 10;
    max_length = std::max(max_length, len);
  }
  EXPECT_GT(with_features, frames * 9 / 10);
  EXPECT_GT(max_length, 10.0);  // tracks survive more than 10 frames

  // The MP4: one video frame per processed frame.
  const fs::path mp4 = out / "tracks.mp4";
  ASSERT_TRUE(fs::exists(mp4)) << r.output;
  EXPECT_GT(fs::file_size(mp4), 20000u);
  const long vf = videoFrames(mp4);
  if (vf != -1) {
    EXPECT_EQ(vf, frames);
  }

  // The report has the feature-count and track-length figures, from frontend.csv.
  const std::string html = readFile(out / "report.html");
  EXPECT_NE(html.find("id=\"fig_features\""), std::string::npos);
  EXPECT_NE(html.find("id=\"fig_track_length\""), std::string::npos);
  EXPECT_EQ(html.find("No frontend.csv"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "plots" / "track_length.png"));
}

TEST(RunOutputs, RealtimeModeVideoAndPngFramesWithoutFfmpeg) {
  TestDir dir;
  const fs::path out = dir / "run";
  // No ffmpeg in PATH: PNG frames in OUT/v_frames/ instead of OUT/v.mp4.
  const CommandResult r = runCommand("env PATH=/nonexistent " + quoted(TPTIO_BINARY) + " -q run " +
                                     quoted(tinyDataset()) + " --out " + quoted(out) + " --realtime --video " +
                                     quoted(out / "v.mp4"));
  ASSERT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find("PNG frames"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "v.mp4"));
  const long frames = dataRows(out / "timing.csv");
  EXPECT_GE(frames, 60);  // real-time mode may drop a few
  EXPECT_EQ(dataRows(out / "frontend.csv"), frames);
  long pngs = 0;
  for (const auto& e : fs::directory_iterator(out / "v_frames")) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, frames);

  // First frame: only new (blue) features; a late frame: long (red) tracks too.
  int red = 0, blue = 0;
  const cv::Mat first = cv::imread((out / "v_frames" / "frame_000000.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(first.empty());
  EXPECT_EQ(first.cols, 320);  // 160 px upscaled 2x
  countTrackPixels(first, &red, &blue);
  EXPECT_EQ(red, 0);
  EXPECT_GT(blue, 200);
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06ld.png", frames - 1);
  const cv::Mat last = cv::imread((out / "v_frames" / name).string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(last.empty());
  countTrackPixels(last, &red, &blue);
  EXPECT_GT(red, 200);
}

TEST(TrackCommand, VideoHasEveryFrame) {
  if (!odometry::findExecutable("ffmpeg")) GTEST_SKIP() << "ffmpeg not installed";
  TestDir dir;
  const CommandResult r = tptio("-q track " + quoted(tinyDataset()) + " --out " + quoted(dir / "tracks.csv") +
                                " --video " + quoted(dir / "tracks.mp4"));
  ASSERT_EQ(r.rc, 0) << r.output;
  ASSERT_TRUE(fs::exists(dir / "tracks.mp4"));
  EXPECT_GT(fs::file_size(dir / "tracks.mp4"), 20000u);
  const long frames = dataRows(tinyDataset() / "mav0" / "cam0" / "data.csv");
  const long vf = videoFrames(dir / "tracks.mp4");
  if (vf != -1) {
    EXPECT_EQ(vf, frames);
  }
}

TEST(RunOutputs, VideoPathThatCannotBeCreatedIsBadInput) {
  TestDir dir;
  fs::create_directories(dir / "ro");
  writeFile(dir / "ro" / "file", "x");
  // A video path below a regular file cannot be created: exit 2 naming it, before any frame.
  const CommandResult r = tptio("-q run " + quoted(tinyDataset()) + " --out " + quoted(dir / "run") + " --video " +
                                quoted(dir / "ro" / "file" / "v.mp4"));
  EXPECT_EQ(r.rc, 2) << r.output;
  EXPECT_NE(r.output.find((dir / "ro" / "file").string() + ": cannot create"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace tptio::apptest

// Track video: colors by track length, PNG-frame fallback, and an MP4 through ffmpeg (checked
// with ffprobe's frame count when ffmpeg is installed; skipped otherwise).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "tptio/core/error.h"
#include "tptio/odometry/track_video.h"

namespace tptio::odometry {
namespace {

namespace fs = std::filesystem;

fs::path tmpDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path p = fs::temp_directory_path() / ("tptio_video_" + std::string(info->name()) + "_" +
                                                  std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

cv::Mat thermal(int k) {
  cv::Mat img(48, 64, CV_16UC1);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) img.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(30000 + 20 * x + 7 * y + k);
  return img;
}

FrameFeatures features(int k) {
  FrameFeatures ff;
  ff.t = 1000000000LL + k * 50000000LL;
  FeatureObservation a;  // long track
  a.id = 1;
  a.uv = Vec2(20 + 0.5 * k, 20);
  a.track_length = 11 + k;
  FeatureObservation b;  // short track
  b.id = 2;
  b.uv = Vec2(45, 30);
  b.track_length = 3;
  ff.features = {a, b};
  ff.frozen = k == 4;
  return ff;
}

TEST(TrackVideo, LongTracksRedShortTracksBlue) {
  const fs::path d = tmpDir();
  TrackVideoOptions o;
  o.scale = 1;
  o.png_frames = true;
  TrackVideoWriter w((d / "v.mp4").string(), o);
  const cv::Mat view = w.draw(thermal(0), features(0));
  ASSERT_EQ(view.type(), CV_8UC3);
  ASSERT_EQ(view.size(), cv::Size(64, 48));
  // Circle of radius 2 around each feature: its rightmost pixel has the track's color.
  const cv::Vec3b red = view.at<cv::Vec3b>(20, 22), blue = view.at<cv::Vec3b>(30, 47);
  EXPECT_GT(red[2], 150);
  EXPECT_LT(red[0], 120);
  EXPECT_GT(blue[0], 150);
  EXPECT_LT(blue[2], 120);
  // The 8-bit view stretches the 16-bit range: left dark, right bright.
  const cv::Vec3b left = view.at<cv::Vec3b>(40, 2), right = view.at<cv::Vec3b>(40, 60);
  EXPECT_LT(left[0], 60);
  EXPECT_GT(right[0], 200);
  fs::remove_all(d);
}

TEST(TrackVideo, PngFramesWithoutFfmpeg) {
  const fs::path d = tmpDir();
  TrackVideoOptions o;
  o.ffmpeg = "";  // as if absent
  {
    TrackVideoWriter w((d / "tracks.mp4").string(), o);
    EXPECT_FALSE(w.usingFfmpeg());
    for (int k = 0; k < 5; ++k) w.write(thermal(k), features(k));
    w.close();
    EXPECT_EQ(w.output(), (d / "tracks_frames").string());
    EXPECT_EQ(w.framesWritten(), 5u);
  }
  const cv::Mat f0 = cv::imread((d / "tracks_frames" / "frame_000000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(f0.empty());
  EXPECT_EQ(f0.size(), cv::Size(128, 96));  // small frames upscaled x2
  EXPECT_TRUE(fs::exists(d / "tracks_frames" / "frame_000004.png"));
  EXPECT_FALSE(fs::exists(d / "tracks_frames" / "frame_000005.png"));
  EXPECT_FALSE(fs::exists(d / "tracks.mp4"));
  fs::remove_all(d);
}

TEST(TrackVideo, Mp4ThroughFfmpeg) {
  if (!findExecutable("ffmpeg")) GTEST_SKIP() << "ffmpeg not installed";
  const fs::path d = tmpDir();
  const std::string mp4 = (d / "tracks.mp4").string();
  {
    TrackVideoWriter w(mp4);
    ASSERT_TRUE(w.usingFfmpeg());
    for (int k = 0; k < 15; ++k) w.write(thermal(k), features(k));
    w.close();
  }
  ASSERT_TRUE(fs::exists(mp4));
  EXPECT_GT(fs::file_size(mp4), 1000u);
  if (findExecutable("ffprobe")) {
    const std::string cmd = "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                            "stream=nb_read_frames,width,height -of csv=p=0 '" + mp4 + "'";
    std::FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    char buf[256] = {0};
    const std::size_t n = std::fread(buf, 1, sizeof buf - 1, p);
    ::pclose(p);
    EXPECT_EQ(std::string(buf, n).substr(0, 10), "128,96,15\n");
  }
  fs::remove_all(d);
}

TEST(TrackVideo, FailingEncoderIsAnInputError) {
  if (!fs::exists("/bin/false")) GTEST_SKIP();
  const fs::path d = tmpDir();
  TrackVideoOptions o;
  o.ffmpeg = "/bin/false";  // exits at once with status 1
  TrackVideoWriter w((d / "x.mp4").string(), o);
  ASSERT_TRUE(w.usingFfmpeg());
  EXPECT_THROW(
      {
        for (int k = 0; k < 200; ++k) w.write(thermal(k), features(k));
        w.close();
      },
      InputError);
  fs::remove_all(d);
}

}  // namespace
}  // namespace tptio::odometry

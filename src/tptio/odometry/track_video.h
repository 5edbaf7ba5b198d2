#pragma once
// Track video: the tracked features drawn on the thermal frames, as an MP4 through ffmpeg (raw
// BGR frames piped to `ffmpeg -f rawvideo`), or as numbered PNG frames when ffmpeg is absent.
//
//   odometry::TrackVideoWriter video("OUT/tracks.mp4");
//   for each frame: video.write(image16, frame_features);
//   video.close();   // waits for ffmpeg; video.output() is the mp4 or the PNG folder
//
// Colors: a feature tracked in more than `long_track` (10) frames is red, the others blue; its last
// `trail` positions are drawn as a line. Frozen (NUC) frames say "FROZEN" in orange.
// The 16-bit image is shown through an explicit 8-bit view (1st..99th percentile stretch).
#include <cstdio>
#include <deque>
#include <map>
#include <string>

#include <opencv2/core.hpp>

#include "tptio/core/types.h"

namespace tptio::odometry {

struct TrackVideoOptions {
  double fps = 20.0;
  int long_track = 10;   ///< track_length > long_track: red, else blue
  int trail = 8;         ///< past positions drawn per track (0: none)
  int scale = 0;         ///< integer upscale of the frames; 0: 2 when the frame is narrower than 400 px, else 1
  std::string ffmpeg = "ffmpeg";  ///< program looked up in PATH (or a path); empty: never use ffmpeg
  bool png_frames = false;        ///< write PNG frames even when ffmpeg exists
  int crf = 20;                   ///< x264 quality (lower is better)
};

/// 8-bit BGR view of a 1-channel 8/16-bit (or BGR) image: the 1st..99th percentile mapped to 0..255.
cv::Mat toDisplay(const cv::Mat& image);

/// True when `program` names an executable file, directly or through PATH.
bool findExecutable(const std::string& program, std::string* resolved = nullptr);

class TrackVideoWriter {
 public:
  /// `path`: the MP4 to write. Without ffmpeg (or with png_frames) the frames go to the folder
  /// PATH-without-extension + "_frames/" as frame_000000.png, ... Throws InputError when the output
  /// cannot be created.
  explicit TrackVideoWriter(const std::string& path, const TrackVideoOptions& options = {});
  ~TrackVideoWriter();
  TrackVideoWriter(const TrackVideoWriter&) = delete;
  TrackVideoWriter& operator=(const TrackVideoWriter&) = delete;

  /// Draws `features` on `image` and appends the frame. Frames of another size are resized to the
  /// first frame's size. Throws InputError when ffmpeg stopped or a PNG cannot be written.
  void write(const cv::Mat& image, const FrameFeatures& features);
  /// Ends the stream (waits for ffmpeg). Throws InputError when ffmpeg failed. Idempotent.
  void close();

  /// Draws one frame as write() would (also updates the trails).
  cv::Mat draw(const cv::Mat& image, const FrameFeatures& features);

  bool usingFfmpeg() const { return use_ffmpeg_; }
  /// The MP4 file, or the PNG folder.
  const std::string& output() const { return output_; }
  std::size_t framesWritten() const { return frames_; }

 private:
  void startFfmpeg(int width, int height);

  TrackVideoOptions options_;
  std::string path_, output_, ffmpeg_;
  bool use_ffmpeg_ = false;
  std::FILE* pipe_ = nullptr;  ///< ffmpeg's stdin
  int pid_ = -1;                ///< ffmpeg's shell, in its own process group (a terminal's Ctrl-C goes to tptio only)
  cv::Size size_;
  int scale_ = 1;
  std::size_t frames_ = 0;
  bool closed_ = false;
  std::map<std::int64_t, std::deque<Vec2>> trails_;
};

}  // namespace tptio::odometry

#include "tptio/odometry/track_video.h"

#include <sys/stat.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <vector>

#include "tptio/core/error.h"
#include "tptio/core/log.h"

namespace tptio::odometry {
namespace fs = std::filesystem;

namespace {

std::string shellQuote(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

bool isExecutableFile(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
}

bool hasEncoder(const std::string& ffmpeg, const std::string& name) {
  std::FILE* p = ::popen((shellQuote(ffmpeg) + " -hide_banner -encoders 2>/dev/null").c_str(), "r");
  if (!p) return false;
  std::string out;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  ::pclose(p);
  return out.find(" " + name + " ") != std::string::npos;
}

}  // namespace

bool findExecutable(const std::string& program, std::string* resolved) {
  if (program.empty()) return false;
  if (program.find('/') != std::string::npos) {
    if (!isExecutableFile(program)) return false;
    if (resolved) *resolved = program;
    return true;
  }
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    const std::string cand = (dir.empty() ? std::string(".") : dir) + "/" + program;
    if (isExecutableFile(cand)) {
      if (resolved) *resolved = cand;
      return true;
    }
  }
  return false;
}

cv::Mat toDisplay(const cv::Mat& image) {
  cv::Mat gray;
  if (image.channels() == 3) return image.depth() == CV_8U ? image.clone() : cv::Mat();
  if (image.channels() == 4) {
    cv::Mat bgr;
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
    return bgr;
  }
  // 1st..99th percentile of a subsample: robust to dead/hot pixels, stable over a run.
  std::vector<float> v;
  const int step = std::max(1, static_cast<int>(std::sqrt(image.total() / 20000.0)));
  for (int y = 0; y < image.rows; y += step)
    for (int x = 0; x < image.cols; x += step)
      v.push_back(image.depth() == CV_16U ? image.at<std::uint16_t>(y, x)
                  : image.depth() == CV_8U ? image.at<std::uint8_t>(y, x)
                                           : static_cast<float>(image.at<float>(y, x)));
  double lo = 0, hi = 255;
  if (!v.empty()) {
    const auto nth = [&](double q) {
      const std::size_t k = static_cast<std::size_t>(q * (v.size() - 1));
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
      return static_cast<double>(v[k]);
    };
    lo = nth(0.01);
    hi = nth(0.99);
  }
  if (hi <= lo) hi = lo + 1;
  image.convertTo(gray, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
  cv::Mat bgr;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

TrackVideoWriter::TrackVideoWriter(const std::string& path, const TrackVideoOptions& options)
    : options_(options), path_(path) {
  use_ffmpeg_ = !options.png_frames && findExecutable(options.ffmpeg, &ffmpeg_);
  std::error_code ec;
  const fs::path p(path);
  if (!p.parent_path().empty()) fs::create_directories(p.parent_path(), ec);
  if (ec) throw InputError(p.parent_path().string() + ": cannot create folder for the track video: " + ec.message());
  if (use_ffmpeg_) {
    output_ = path;
  } else {
    output_ = (p.parent_path() / (p.stem().string() + "_frames")).string();
    fs::create_directories(output_, ec);
    if (ec) throw InputError(output_ + ": cannot create folder: " + ec.message());
    if (!options.png_frames)
      TPTIO_LOG(Warn) << "ffmpeg not found: track video written as PNG frames in " << output_;
  }
}

TrackVideoWriter::~TrackVideoWriter() {
  try {
    close();
  } catch (const std::exception& e) {
    TPTIO_LOG(Error) << e.what();
  }
}

void TrackVideoWriter::startFfmpeg(int width, int height) {
  // A dead ffmpeg must give a write error here, not kill the process with SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
  const bool x264 = hasEncoder(ffmpeg_, "libx264");
  std::ostringstream cmd;
  cmd << shellQuote(ffmpeg_) << " -hide_banner -loglevel error -y -f rawvideo -pix_fmt bgr24 -s " << width << "x"
      << height << " -r " << options_.fps << " -i - -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' "
      << (x264 ? "-c:v libx264 -preset veryfast -crf " + std::to_string(options_.crf) : std::string("-c:v mpeg4 -q:v 3"))
      << " -pix_fmt yuv420p -movflags +faststart " << shellQuote(output_);
  // Not popen: ffmpeg gets its own process group, so that Ctrl-C in a terminal stops tptio
  // (which then closes the video cleanly) rather than killing the encoder mid-stream.
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw InputError(output_ + ": cannot start ffmpeg (pipe)");
  const std::string command = cmd.str();
  const pid_t pid = ::fork();
  if (pid == 0) {  // child: async-signal-safe calls only
    ::setpgid(0, 0);
    ::dup2(fds[0], STDIN_FILENO);
    ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[0]);
  if (pid < 0) {
    ::close(fds[1]);
    throw InputError(output_ + ": cannot start ffmpeg (fork)");
  }
  pid_ = pid;
  pipe_ = ::fdopen(fds[1], "w");
  if (!pipe_) {
    ::close(fds[1]);
    throw InputError(output_ + ": cannot start ffmpeg (fdopen)");
  }
}

cv::Mat TrackVideoWriter::draw(const cv::Mat& image, const FrameFeatures& ff) {
  cv::Mat view = toDisplay(image);
  if (view.empty()) view = cv::Mat(std::max(1, image.rows), std::max(1, image.cols), CV_8UC3, cv::Scalar::all(0));
  if (scale_ <= 0 || frames_ == 0)
    scale_ = options_.scale > 0 ? options_.scale : (image.cols > 0 && image.cols < 400 ? 2 : 1);
  if (scale_ > 1) cv::resize(view, view, cv::Size(), scale_, scale_, cv::INTER_NEAREST);
  const double s = scale_;
  const cv::Scalar red(40, 40, 230), blue(230, 120, 30);
  std::map<std::int64_t, std::deque<Vec2>> next;
  int long_tracks = 0;
  for (const auto& f : ff.features) {
    auto& trail = next[f.id];
    const auto it = trails_.find(f.id);
    if (it != trails_.end()) trail = std::move(it->second);
    trail.push_back(f.uv);
    while (static_cast<int>(trail.size()) > std::max(1, options_.trail + 1)) trail.pop_front();
    const bool is_long = f.track_length > options_.long_track;
    long_tracks += is_long;
    const cv::Scalar c = is_long ? red : blue;
    const auto pt = [&](const Vec2& uv) {
      return cv::Point(static_cast<int>(std::lround((uv.x() + 0.5) * s - 0.5)),
                       static_cast<int>(std::lround((uv.y() + 0.5) * s - 0.5)));
    };
    for (std::size_t k = 1; k < trail.size(); ++k) cv::line(view, pt(trail[k - 1]), pt(trail[k]), c, 1, cv::LINE_AA);
    cv::circle(view, pt(f.uv), std::max(2, static_cast<int>(2 * s)), c, 1, cv::LINE_AA);
  }
  trails_.swap(next);
  std::ostringstream label;
  label.setf(std::ios::fixed);
  label.precision(3);
  label << "t " << toSeconds(ff.t) << " s  " << ff.features.size() << " features, " << long_tracks << " > "
        << options_.long_track << " frames";
  // Shrunk to fit narrow frames.
  int baseline = 0;
  const int text_w = cv::getTextSize(label.str(), cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline).width;
  const double font = 0.45 * std::min(1.0, (view.cols - 12.0) / std::max(1, text_w));
  cv::putText(view, label.str(), {6, 16}, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(view, label.str(), {6, 16}, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  if (ff.frozen)
    cv::putText(view, "FROZEN", {6, 36}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 140, 255), 2, cv::LINE_AA);
  return view;
}

void TrackVideoWriter::write(const cv::Mat& image, const FrameFeatures& features) {
  if (closed_) throw InputError(output_ + ": track video already closed");
  cv::Mat frame = draw(image, features);
  if (frames_ == 0) {
    size_ = frame.size();
    if (use_ffmpeg_) startFfmpeg(size_.width, size_.height);
  } else if (frame.size() != size_) {
    cv::resize(frame, frame, size_, 0, 0, cv::INTER_AREA);
  }
  if (use_ffmpeg_) {
    if (!frame.isContinuous()) frame = frame.clone();
    const std::size_t bytes = frame.total() * frame.elemSize();
    if (std::fwrite(frame.data, 1, bytes, pipe_) != bytes)
      throw InputError(output_ + ": ffmpeg stopped accepting frames (see its message above)");
  } else {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06zu.png", frames_);
    const std::string file = (fs::path(output_) / name).string();
    if (!cv::imwrite(file, frame)) throw InputError(file + ": cannot write PNG");
  }
  ++frames_;
}

void TrackVideoWriter::close() {
  if (closed_) return;
  closed_ = true;
  if (pipe_) std::fclose(pipe_);  // EOF: ffmpeg finishes the file
  pipe_ = nullptr;
  if (pid_ < 0) return;
  int status = 0;
  pid_t r;
  while ((r = ::waitpid(pid_, &status, 0)) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  if (r < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw InputError(output_ + ": ffmpeg failed (exit status " +
                     std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
}

}  // namespace tptio::odometry

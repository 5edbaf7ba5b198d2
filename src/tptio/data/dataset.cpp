#include "tptio/data/dataset.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/yaml_util.h"

namespace tptio {
namespace fs = std::filesystem;

namespace {

bool isDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool isFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

void splitCsv(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      return;
    }
    out.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

bool parseInt64(std::string_view s, std::int64_t& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size();
}

// Accepts what strtod accepts for decimal text, including nan/inf (reported separately).
bool parseDouble(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size();
}

// Timestamps are ns since the epoch: 0 .. 2^62 (year 2116). The bound keeps every difference and
// every shifted time (timeshift_cam_imu) inside int64; fuzzing found the overflow of
// imuMaxGap/rateOf with rows at -9e18 and 9e18.
constexpr std::int64_t kMaxTimestamp = std::int64_t{1} << 62;
bool timestampInRange(std::int64_t t) { return t >= 0 && t <= kMaxTimestamp; }
std::string timestampRangeMessage(std::string_view field) {
  return "timestamp '" + std::string(field) + "' is out of range (expected ns since the epoch, 0 .. 2^62); row skipped";
}

bool looksLikeHeader(const std::vector<std::string_view>& fields) {
  if (fields.empty()) return false;
  std::int64_t t = 0;
  if (parseInt64(fields[0], t)) return false;
  return std::any_of(fields[0].begin(), fields[0].end(),
                     [](char c) { return std::isalpha(static_cast<unsigned char>(c)); });
}

// Counts and logs the bad rows of one csv file.
class RowReporter {
 public:
  RowReporter(CsvStats& stats, std::size_t max_messages) : st_(stats), max_(max_messages) {}

  void bad(long CsvStats::*counter, long line, const std::string& what) {
    ++(st_.*counter);
    if (st_.messages.size() < max_) {
      st_.messages.push_back(where(st_.file, line, what));
      TPTIO_LOG(Warn) << st_.messages.back();
    }
  }
  void finish() {
    if (st_.skipped() > static_cast<long>(st_.messages.size()))
      TPTIO_LOG(Warn) << st_.file << ": skipped " << st_.skipped() << " rows in all (" << st_.summary()
                      << "); only the first " << st_.messages.size() << " are listed";
  }

 private:
  CsvStats& st_;
  std::size_t max_;
};

// Reads data lines (skipping '#' comments, blank lines and a header line) and hands each
// one, split at commas, to `row(line_number, fields)`.
template <typename RowFn>
void forEachCsvRow(const std::string& path, RowFn&& row) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::string line;
  std::vector<std::string_view> fields;
  long line_no = 0;
  bool first_data_line = true;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view s = trim(line);
    if (s.empty() || s.front() == '#') continue;
    splitCsv(s, fields);
    if (first_data_line) {
      first_data_line = false;
      if (looksLikeHeader(fields)) continue;
    }
    row(line_no, fields);
  }
  if (in.bad()) throw InputError(path + ": read error");
}

std::string columnsMessage(std::size_t got, const std::string& expected) {
  return "expected " + expected + " columns, got " + std::to_string(got) + "; row skipped";
}

// Ordering check shared by all streams. Returns false (and counts) for a row to skip.
bool checkOrder(RowReporter& rep, bool have_last, Timestamp last, Timestamp t, long line) {
  if (!have_last || t > last) return true;
  if (t == last)
    rep.bad(&CsvStats::duplicates, line, "duplicate timestamp " + std::to_string(t) + "; row skipped");
  else
    rep.bad(&CsvStats::out_of_order, line,
            "timestamp " + std::to_string(t) + " is earlier than the previous row's " +
                std::to_string(last) + "; row skipped");
  return false;
}


// First match in `folder`: an exact name, then files whose name starts with one of the
// prefixes (sorted), then files containing `contains`; all ending in .yaml.
std::string findYaml(const fs::path& folder, const std::string& exact,
                     const std::vector<std::string>& prefixes, const std::string& contains) {
  if (!isDir(folder)) return "";
  if (isFile(folder / exact)) return (folder / exact).string();
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    std::error_code ec2;
    if (!e.is_regular_file(ec2)) continue;
    const std::string name = e.path().filename().string();
    if (name.size() > 5 && name.compare(name.size() - 5, 5, ".yaml") == 0) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  for (const auto& prefix : prefixes)
    for (const auto& n : names)
      if (n.compare(0, prefix.size(), prefix) == 0) return (folder / n).string();
  if (!contains.empty())
    for (const auto& n : names)
      if (n.find(contains) != std::string::npos) return (folder / n).string();
  return "";
}

// The mav0 folder of `dir` ("" when `dir` is not an EuRoC folder).
fs::path resolveMav0(const fs::path& dir) {
  if (isDir(dir / "mav0")) return dir / "mav0";
  if (isDir(dir / "cam0") || isDir(dir / "imu0")) return dir;
  return {};
}

}  // namespace

std::string CsvStats::summary() const {
  std::string s;
  auto add = [&](long n, const char* what) {
    if (n > 0) s += (s.empty() ? "" : ", ") + std::to_string(n) + " " + what;
  };
  add(out_of_order, "out of order");
  add(duplicates, "duplicated");
  add(wrong_columns, "wrong column count");
  add(unparsable, "unparsable");
  add(non_finite, "NaN/inf");
  add(out_of_range, "absurd IMU value");
  add(missing_files, "missing image file");
  return s.empty() ? "none" : s;
}

TimeSpan TimeSpan::overlap(const TimeSpan& o) const {
  TimeSpan s;
  if (empty || o.empty) return s;
  s.begin = std::max(begin, o.begin);
  s.end = std::min(end, o.end);
  s.empty = s.end < s.begin;
  if (s.empty) s.begin = s.end = 0;
  return s;
}

std::string imuValueProblem(const ImuSample& s, const DatasetOptions& options) {
  static const char* const kNames[6] = {"w_x", "w_y", "w_z", "a_x", "a_y", "a_z"};
  for (int i = 0; i < 6; ++i) {
    const double v = i < 3 ? s.gyro[i] : s.accel[i - 3];
    const double limit = i < 3 ? options.max_abs_gyro : options.max_abs_accel;
    const char* unit = i < 3 ? " rad/s" : " m/s^2";
    if (!std::isfinite(v)) return std::string(kNames[i]) + " is NaN/inf";
    if (std::fabs(v) > limit)
      return std::string(kNames[i]) + " = " + yaml::formatDouble(v) + unit + " is beyond +-" + yaml::formatDouble(limit) + unit;
  }
  return "";
}

bool isEurocFolder(const std::string& dir) { return !resolveMav0(dir).empty(); }

CalibrationFiles findCalibrationFiles(const std::string& dir) {
  CalibrationFiles f;
  const fs::path d(dir);
  const fs::path mav0 = resolveMav0(d);
  std::vector<fs::path> folders{d};
  if (!mav0.empty() && mav0 != d) folders.push_back(mav0);
  if (mav0 == d && d.has_parent_path()) {
    // DIR is mav0 itself: Kalibr files usually sit next to it.
    const fs::path parent = fs::absolute(d).lexically_normal().parent_path();
    folders.push_back(parent);
  }
  for (const auto& folder : folders) {
    if (f.camchain.empty())
      f.camchain = findYaml(folder, "camchain.yaml", {"camchain-imucam", "camchain-", "camchain"}, "camchain");
    if (f.imu_yaml.empty()) f.imu_yaml = findYaml(folder, "imu.yaml", {"imu-", "imu_"}, "");
  }
  if (!mav0.empty()) {
    if (isFile(mav0 / "cam0" / "sensor.yaml")) f.euroc_camera = (mav0 / "cam0" / "sensor.yaml").string();
    if (isFile(mav0 / "imu0" / "sensor.yaml")) f.euroc_imu = (mav0 / "imu0" / "sensor.yaml").string();
  }
  return f;
}

DatasetCalibration loadDatasetCalibration(const CalibrationFiles& files, const std::string& camera,
                                          const std::string& imu) {
  DatasetCalibration c;
  if (!files.camchain.empty()) {
    c.camera = loadCamchain(files.camchain, camera);
    c.camera_source = files.camchain;
  } else if (!files.euroc_camera.empty()) {
    c.camera = loadEurocCameraYaml(files.euroc_camera);
    c.camera_source = files.euroc_camera;
  }
  if (!files.imu_yaml.empty()) {
    c.imu = loadImuYaml(files.imu_yaml, imu);
    c.imu_source = files.imu_yaml;
  } else if (!files.euroc_imu.empty()) {
    c.imu = loadEurocImuYaml(files.euroc_imu);
    c.imu_source = files.euroc_imu;
  }
  return c;
}

EurocDataset::EurocDataset(const std::string& dir, const DatasetOptions& options)
    : options_(options), dir_(dir) {
  const fs::path d(dir);
  if (!isDir(d)) throw InputError(dir + ": dataset folder does not exist");
  const fs::path mav0 = resolveMav0(d);
  if (mav0.empty())
    throw InputError(dir + ": not an EuRoC/ASL dataset folder (expected mav0/, or cam0/ and imu0/ in it)");
  mav0_ = mav0.string();

  const fs::path cam = mav0 / options_.camera_folder;
  const fs::path imu = mav0 / options_.imu_folder;
  if (!isDir(cam)) throw InputError(cam.string() + ": camera folder missing");
  if (!isFile(cam / "data.csv")) throw InputError((cam / "data.csv").string() + ": camera csv missing");
  if (!isDir(cam / "data")) throw InputError((cam / "data").string() + ": image folder missing");
  if (!isDir(imu)) throw InputError(imu.string() + ": IMU folder missing");
  if (!isFile(imu / "data.csv")) throw InputError((imu / "data.csv").string() + ": IMU csv missing");

  readFrames((cam / "data.csv").string(), (cam / "data").string());
  readImu((imu / "data.csv").string());
  const fs::path gt = mav0 / "state_groundtruth_estimate0" / "data.csv";
  gt_stats_.file = gt.string();
  if (isFile(gt)) readGroundTruth(gt.string());
  buildStream();
}

void EurocDataset::readFrames(const std::string& csv, const std::string& image_dir) {
  CsvStats& st = frame_stats_;
  st.file = csv;
  st.present = true;
  RowReporter rep(st, options_.max_warnings_per_file);
  const Timestamp shift = fromSeconds(options_.timeshift_cam_imu);
  const fs::path folder(image_dir);
  forEachCsvRow(csv, [&](long line, const std::vector<std::string_view>& f) {
    if (f.size() != 2) return rep.bad(&CsvStats::wrong_columns, line, columnsMessage(f.size(), "2 (timestamp, filename)"));
    std::int64_t t = 0;
    if (!parseInt64(f[0], t))
      return rep.bad(&CsvStats::unparsable, line,
                     "timestamp '" + std::string(f[0]) + "' is not an integer (ns); row skipped");
    if (!timestampInRange(t)) return rep.bad(&CsvStats::unparsable, line, timestampRangeMessage(f[0]));
    if (f[1].empty()) return rep.bad(&CsvStats::unparsable, line, "empty file name; row skipped");
    if (!checkOrder(rep, !frames_.empty(), frames_.empty() ? 0 : frames_.back().t_file, t, line)) return;
    const fs::path path = folder / std::string(f[1]);
    if (!isFile(path))
      return rep.bad(&CsvStats::missing_files, line, path.string() + ": image file missing; frame skipped");
    FrameRef fr;
    fr.t_file = t;
    fr.t = t + shift;
    fr.path = path.string();
    fr.csv_line = line;
    frames_.push_back(std::move(fr));
  });
  st.rows = static_cast<long>(frames_.size());
  rep.finish();
  if (frames_.empty())
    throw InputError(csv + ": no usable camera frame (skipped rows: " + st.summary() + ")");
}

void EurocDataset::readImu(const std::string& csv) {
  CsvStats& st = imu_stats_;
  st.file = csv;
  st.present = true;
  RowReporter rep(st, options_.max_warnings_per_file);
  static const char* const kNames[6] = {"w_x", "w_y", "w_z", "a_x", "a_y", "a_z"};
  forEachCsvRow(csv, [&](long line, const std::vector<std::string_view>& f) {
    if (f.size() != 7)
      return rep.bad(&CsvStats::wrong_columns, line, columnsMessage(f.size(), "7 (timestamp, w xyz, a xyz)"));
    std::int64_t t = 0;
    if (!parseInt64(f[0], t))
      return rep.bad(&CsvStats::unparsable, line,
                     "timestamp '" + std::string(f[0]) + "' is not an integer (ns); row skipped");
    if (!timestampInRange(t)) return rep.bad(&CsvStats::unparsable, line, timestampRangeMessage(f[0]));
    double v[6];
    for (int i = 0; i < 6; ++i) {
      if (!parseDouble(f[static_cast<std::size_t>(i + 1)], v[i]))
        return rep.bad(&CsvStats::unparsable, line,
                       std::string(kNames[i]) + " '" + std::string(f[static_cast<std::size_t>(i + 1)]) +
                           "' is not a number; row skipped");
      if (!std::isfinite(v[i]))
        return rep.bad(&CsvStats::non_finite, line, std::string(kNames[i]) + " is NaN/inf; row skipped");
    }
    ImuSample s;
    s.t = t;
    s.gyro = Vec3(v[0], v[1], v[2]);
    s.accel = Vec3(v[3], v[4], v[5]);
    const std::string problem = imuValueProblem(s, options_);
    if (!problem.empty()) return rep.bad(&CsvStats::out_of_range, line, problem + "; row skipped");
    if (!checkOrder(rep, !imu_.empty(), imu_.empty() ? 0 : imu_.back().t, t, line)) return;
    imu_.push_back(s);
  });
  st.rows = static_cast<long>(imu_.size());
  rep.finish();
  if (imu_.empty()) throw InputError(csv + ": no usable IMU sample (skipped rows: " + st.summary() + ")");
}

void EurocDataset::readGroundTruth(const std::string& csv) {
  CsvStats& st = gt_stats_;
  st.present = true;
  RowReporter rep(st, options_.max_warnings_per_file);
  forEachCsvRow(csv, [&](long line, const std::vector<std::string_view>& f) {
    if (f.size() != 17 && f.size() != 8)
      return rep.bad(&CsvStats::wrong_columns, line,
                     columnsMessage(f.size(), "17 (t, p xyz, q wxyz, v xyz, b_w xyz, b_a xyz) or 8"));
    std::int64_t t = 0;
    if (!parseInt64(f[0], t))
      return rep.bad(&CsvStats::unparsable, line,
                     "timestamp '" + std::string(f[0]) + "' is not an integer (ns); row skipped");
    if (!timestampInRange(t)) return rep.bad(&CsvStats::unparsable, line, timestampRangeMessage(f[0]));
    double v[16] = {0};
    for (std::size_t i = 1; i < f.size(); ++i) {
      if (!parseDouble(f[i], v[i - 1]))
        return rep.bad(&CsvStats::unparsable, line,
                       "column " + std::to_string(i + 1) + " '" + std::string(f[i]) + "' is not a number; row skipped");
      if (!std::isfinite(v[i - 1]))
        return rep.bad(&CsvStats::non_finite, line,
                       "column " + std::to_string(i + 1) + " is NaN/inf; row skipped");
    }
    const Quat q(v[3], v[4], v[5], v[6]);  // EuRoC order: w x y z
    if (std::fabs(q.norm() - 1.0) > 1e-2)
      return rep.bad(&CsvStats::unparsable, line,
                     "quaternion norm " + std::to_string(q.norm()) + " is not 1; row skipped");
    if (!checkOrder(rep, !ground_truth_.empty(), ground_truth_.empty() ? 0 : ground_truth_.back().t, t, line))
      return;
    NavState s;
    s.t = t;
    s.T_w_b = SE3(q, Vec3(v[0], v[1], v[2]));
    if (f.size() == 17) {
      s.v_w = Vec3(v[7], v[8], v[9]);
      s.bias_gyro = Vec3(v[10], v[11], v[12]);
      s.bias_accel = Vec3(v[13], v[14], v[15]);
    }
    ground_truth_.push_back(s);
  });
  st.rows = static_cast<long>(ground_truth_.size());
  rep.finish();
}

void EurocDataset::buildStream() {
  stream_.clear();
  stream_.reserve(imu_.size() + frames_.size());
  std::size_t i = 0, k = 0;
  while (i < imu_.size() || k < frames_.size()) {
    const bool take_imu = k >= frames_.size() || (i < imu_.size() && imu_[i].t <= frames_[k].t);
    if (take_imu) {
      stream_.push_back({Measurement::Kind::Imu, imu_[i].t, i});
      ++i;
    } else {
      stream_.push_back({Measurement::Kind::Image, frames_[k].t, k});
      ++k;
    }
  }
}

LoadedImage EurocDataset::loadFrame(std::size_t i) const {
  if (i >= frames_.size())
    throw std::out_of_range("EurocDataset::loadFrame: index " + std::to_string(i) + " of " +
                            std::to_string(frames_.size()));
  LoadedImage li = loadImage(frames_[i].path, options_.color_to_gray);
  if (li.converted_to_gray) {
    // Logged once per process: a colour sequence converts every frame the same way.
    static std::atomic<bool> warned{false};
    if (!warned.exchange(true))
      TPTIO_LOG(Warn) << frames_[i].path << ": colour image converted to one channel (and so are the "
                      << "following colour frames)";
  }
  return li;
}

std::optional<ImageFormat> EurocDataset::firstFrameFormat() const {
  for (std::size_t i = 0; i < frames_.size() && i < 10; ++i) {
    const LoadedImage li = loadImage(frames_[i].path);
    if (li.ok()) return imageFormatOf(li.image, frames_[i].path);
  }
  return std::nullopt;
}

TimeSpan EurocDataset::imuSpan() const { return spanOf(imu_); }
TimeSpan EurocDataset::frameSpan() const { return spanOf(frames_); }
TimeSpan EurocDataset::groundTruthSpan() const { return spanOf(ground_truth_); }
double EurocDataset::imuRateHz() const { return rateOf(imu_); }
double EurocDataset::frameRateHz() const { return rateOf(frames_); }

Timestamp EurocDataset::imuMaxGap(Timestamp* at) const {
  Timestamp gap = 0, start = imu_.empty() ? 0 : imu_.front().t;
  for (std::size_t i = 1; i < imu_.size(); ++i)
    if (imu_[i].t - imu_[i - 1].t > gap) {
      gap = imu_[i].t - imu_[i - 1].t;
      start = imu_[i - 1].t;
    }
  if (at) *at = start;
  return gap;
}

}  // namespace tptio

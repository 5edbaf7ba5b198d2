#pragma once
// Helpers for the tests that drive the tptio binary on a tiny simulated sequence (160x128,
// 3 s, `demo` scenario: 2 s static, then walking). ctest starts the test binary once per test,
// so the sequence is simulated once per build of tptio (keyed by the binary's modification time)
// into the temp folder and reused; each test copies it into its own folder before changing it.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tptio::apptest {

namespace fs = std::filesystem;

struct CommandResult {
  int rc = -1;           ///< exit status (-1 when killed by a signal)
  int signal = 0;        ///< the signal that ended it, 0 when it exited
  std::string output;    ///< stdout and stderr together
};

/// Runs a shell command line (stderr merged into the output).
inline CommandResult runCommand(const std::string& command) {
  CommandResult r;
  std::FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 8192> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(p);
  if (WIFEXITED(status)) r.rc = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  return r;
}

inline std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

/// `tptio ARGS`.
inline CommandResult tptio(const std::string& args) { return runCommand(quoted(TPTIO_BINARY) + " " + args); }

inline std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
inline void writeFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}
inline std::vector<std::string> readLines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  return lines;
}
inline void writeLines(const fs::path& p, const std::vector<std::string>& lines) {
  std::ofstream out(p, std::ios::trunc);
  for (const auto& l : lines) out << l << "\n";
}

/// The pose lines of a TUM file (comments skipped); each must have 8 fields and end the line.
inline std::vector<std::string> tumPoseLines(const fs::path& p) {
  std::vector<std::string> poses;
  const std::string text = readFile(p);
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l))
    if (!l.empty() && l[0] != '#') poses.push_back(l);
  return poses;
}
inline int fieldCount(const std::string& line) {
  std::istringstream in(line);
  std::string f;
  int n = 0;
  while (in >> f) ++n;
  return n;
}

/// The shared tiny EuRoC folder (read-only: copy it with copyTinyDataset before changing it).
inline const fs::path& tinyDataset() {
  static const fs::path path = [] {
    std::error_code ec;
    const auto mtime = static_cast<unsigned long long>(fs::last_write_time(TPTIO_BINARY, ec).time_since_epoch().count());
    const fs::path dir = fs::temp_directory_path() / ("tptio_app_tiny_" + std::to_string(mtime));
    if (fs::exists(dir / "camchain.yaml")) return dir;
    // Simulated into a private folder, then renamed: concurrent test processes never see half of it.
    const fs::path tmp = dir.string() + ".tmp" + std::to_string(::getpid());
    fs::remove_all(tmp, ec);
    const CommandResult r = tptio("-q simulate --scenario demo --duration 3 --resolution 160x128 --seed 3 --out " +
                                  quoted(tmp));
    if (r.rc != 0) ADD_FAILURE() << "tptio simulate failed:\n" << r.output;
    fs::rename(tmp, dir, ec);
    if (ec) fs::remove_all(tmp, ec);  // another process won the race
    return dir;
  }();
  return path;
}

/// A fresh folder for one test, removed at the end of its scope.
class TestDir {
 public:
  TestDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("tptio_app_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TestDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TestDir(const TestDir&) = delete;
  TestDir& operator=(const TestDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& rel) const { return path_ / rel; }

 private:
  fs::path path_;
};

/// Copies the tiny dataset to DIR/data and returns that path.
inline fs::path copyTinyDataset(const TestDir& dir) {
  const fs::path data = dir / "data";
  fs::copy(tinyDataset(), data, fs::copy_options::recursive);
  return data;
}

}  // namespace tptio::apptest

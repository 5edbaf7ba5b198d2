#pragma once
// Shared pieces of the libFuzzer harnesses (fuzz/*.cpp).
//
// The readers under test take file paths (they stat, open and read real files), so each input is
// written to a scratch file first and the real reader is called on it: the harness exercises
// exactly what `tptio run/info/eval` do with a user's file. The scratch folder lives on tmpfs
// (/dev/shm) when there is one, one folder per process, so that `-jobs=N` runs do not collide.
//
// Verdict: tptio::InputError is the documented outcome for bad input. Any other exception is a
// finding (printed, then abort() so that libFuzzer saves the input as crash-*), as are crashes,
// sanitizer reports, leaks, timeouts and out-of-memory.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <typeinfo>

#include "tptio/core/error.h"
#include "tptio/core/log.h"

namespace tptio::fuzz {

namespace fs = std::filesystem;

/// The per-process scratch folder (created on first use, removed at exit).
inline const fs::path& scratch() {
  static const fs::path dir = [] {
    fs::path base;
    if (const char* env = std::getenv("TPTIO_FUZZ_TMP")) base = env;
    std::error_code ec;
    if (base.empty()) base = fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("tptio-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    std::atexit([] {
      std::error_code ignored;
      fs::remove_all(scratch(), ignored);
    });
    return d;
  }();
  return dir;
}

/// Writes `text` to `path` (parents created); aborts when that fails, which is a harness problem.
inline void writeFile(const fs::path& path, const std::string& text) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.string().c_str());
    std::abort();
  }
}

inline void writeFile(const fs::path& path, const std::uint8_t* data, std::size_t size) {
  writeFile(path, std::string(reinterpret_cast<const char*>(data), size));
}

/// TPTIO_FUZZ_LOG=1: print the readers' warnings and InputError messages (to replay one input).
inline bool verbose() {
  static const bool on = [] {
    const char* v = std::getenv("TPTIO_FUZZ_LOG");
    return v && *v == '1';
  }();
  return on;
}

/// Runs `f`; InputError is accepted, any other exception is reported and aborts (a finding).
template <typename F>
void expectOnlyInputError(const char* what, F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    // The documented outcome for bad input (printed with TPTIO_FUZZ_LOG=1).
    if (verbose()) std::fprintf(stderr, "%s: InputError: %s\n", what, e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FINDING: %s threw %s (not tptio::InputError): %s\n", what, typeid(e).name(), e.what());
    std::abort();
  }
}

/// Silences the logger (bad rows are logged as warnings, which would flood the fuzzer's output)
/// unless TPTIO_FUZZ_LOG=1.
inline void quietLogs() {
  if (!verbose()) log::setLevel(log::Level::Off);
}

}  // namespace tptio::fuzz

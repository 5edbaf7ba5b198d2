#pragma once
// Error types and the process exit codes they map to. Library code throws; the CLI maps
// exceptions to exit codes in one place (app/main.cpp), so a bad input never crashes.
#include <stdexcept>
#include <string>

namespace tptio {

/// Documented process exit codes of the `tptio` executable.
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,    ///< internal error / estimator failure that could not be recovered
  kExitBadInput = 2,   ///< a user input (file, field, option) is missing or malformed
  kExitInterrupted = 130,  ///< SIGINT/SIGTERM: outputs flushed, stopped cleanly
};

/// A user input is missing or malformed. The message names the file and, where known,
/// the line or field, e.g. "camchain.yaml: cam0.intrinsics: expected 4 numbers, got 3".
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Builds "file:line: what" (line omitted when 0).
inline std::string where(const std::string& file, long line, const std::string& what) {
  return line > 0 ? file + ":" + std::to_string(line) + ": " + what : file + ": " + what;
}

}  // namespace tptio

#pragma once
// Strict field access on yaml-cpp nodes for the calibration readers. Every failure throws
// InputError "FILE[:LINE]: FIELD: what is wrong", FIELD being the dotted path from the
// document root (e.g. "cam0.intrinsics"); LINE (1-based) is given where the value exists.
#include <yaml-cpp/yaml.h>

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace tptio::yaml {

/// Parses a YAML file. A leading "%YAML:1.0" directive (OpenCV FileStorage style, as in the
/// EuRoC sensor.yaml files; yaml-cpp rejects it) is dropped before parsing. Missing or
/// unreadable files and syntax errors throw InputError with the file (and line).
YAML::Node loadFile(const std::string& path);
/// Same for YAML text in memory; `name` stands for the file in messages.
YAML::Node loadString(const std::string& text, const std::string& name);

/// A map node together with where it came from, so that each getter can name the field.
class Section {
 public:
  Section(YAML::Node node, std::string file, std::string path = "");

  const std::string& file() const { return file_; }
  /// Dotted path of this section ("" for the root).
  const std::string& path() const { return path_; }
  /// Dotted path of a child field ("cam0.intrinsics").
  std::string field(const std::string& key) const;
  const YAML::Node& node() const { return node_; }

  bool has(const std::string& key) const;
  /// A required child map.
  Section section(const std::string& key) const;

  /// A required finite number.
  double number(const std::string& key) const;
  /// An optional finite number (missing or null -> fallback); present but malformed throws.
  double number(const std::string& key, double fallback) const;
  /// A required integer (no fraction).
  long integer(const std::string& key) const;
  /// A required scalar string.
  std::string string(const std::string& key) const;
  /// An optional scalar string (missing or null -> fallback).
  std::string string(const std::string& key, const std::string& fallback) const;
  /// A required flat list of finite numbers; `count` > 0 demands exactly that many.
  std::vector<double> numbers(const std::string& key, std::size_t count = 0) const;
  /// A required flat list of integers; `count` > 0 demands exactly that many.
  std::vector<long> integers(const std::string& key, std::size_t count = 0) const;
  /// A required 4x4 matrix written as a nested list of 4 rows of 4 numbers (Kalibr).
  Eigen::Matrix4d matrix4Nested(const std::string& key) const;

  /// Throws InputError for field `key` of this section ("FILE:LINE: path.key: what").
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  YAML::Node required(const std::string& key) const;
  [[noreturn]] void failAt(const YAML::Node& at, const std::string& field, const std::string& what) const;
  double toNumber(const YAML::Node& n, const std::string& field) const;
  long toInteger(const YAML::Node& n, const std::string& field) const;

  YAML::Node node_;
  std::string file_;
  std::string path_;
};

/// Checks that the 3x3 block of a homogeneous transform is close to a rotation (|R^T R - I|
/// <= tol elementwise, det > 0) and that the last row is [0 0 0 1]; throws InputError naming
/// file and field otherwise. Returns the matrix with its rotation re-orthonormalized.
Eigen::Matrix4d checkedTransform(const Eigen::Matrix4d& T, const std::string& file,
                                 const std::string& field, double tol = 1e-3);

/// Shortest decimal text that parses back to exactly `v` (at most 17 significant digits),
/// always with a '.' so that YAML 1.1 readers (PyYAML, hence Kalibr) see a float:
/// 0.1 -> "0.1", 2 -> "2.0", 1e-5 -> "1.0e-05". Throws std::invalid_argument for NaN/inf.
std::string formatDouble(double v);
/// Double-quoted YAML string with the needed escapes.
std::string quoteString(const std::string& s);

}  // namespace tptio::yaml

#include "tptio/data/yaml_util.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

#include "tptio/core/error.h"
#include "tptio/core/lie.h"

namespace tptio::yaml {
namespace {

long lineOf(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return m.line >= 0 ? m.line + 1 : 0;
}

std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null: return "null";
    case YAML::NodeType::Scalar: return "'" + n.Scalar() + "'";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a map";
    default: return "nothing";
  }
}

// The first line of OpenCV FileStorage YAML ("%YAML:1.0") is not valid YAML 1.2 for
// yaml-cpp. It is blanked (not removed) so that line numbers in messages stay right.
std::string stripOpenCvDirective(const std::string& text) {
  std::size_t pos = 0;
  // Skip a UTF-8 byte order mark and leading blank lines.
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) pos = 3;
  while (pos < text.size() && (text[pos] == '\n' || text[pos] == '\r')) ++pos;
  if (text.compare(pos, 5, "%YAML") != 0) return text;
  std::size_t eol = text.find('\n', pos);
  if (eol == std::string::npos) eol = text.size();
  return text.substr(0, pos) + text.substr(eol);
}

}  // namespace

YAML::Node loadString(const std::string& text, const std::string& name) {
  try {
    return YAML::Load(stripOpenCvDirective(text));
  } catch (const YAML::Exception& e) {
    const long line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    throw InputError(where(name, line, "YAML syntax error: " + e.msg));
  }
}

YAML::Node loadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  return loadString(ss.str(), path);
}

Section::Section(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {
  if (!node_.IsMap()) {
    const std::string what = "expected a map of fields, got " + describe(node_);
    if (path_.empty())
      throw InputError(where(file_, lineOf(node_), what));
    throw InputError(where(file_, lineOf(node_), path_ + ": " + what));
  }
}

std::string Section::field(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

bool Section::has(const std::string& key) const {
  const YAML::Node& n = node_;
  const YAML::Node child = n[key];
  return child.IsDefined() && !child.IsNull();
}

void Section::failAt(const YAML::Node& at, const std::string& fieldName, const std::string& what) const {
  throw InputError(where(file_, lineOf(at), fieldName + ": " + what));
}

void Section::fail(const std::string& key, const std::string& what) const {
  const YAML::Node& n = node_;
  const YAML::Node child = n[key];
  if (child.IsDefined()) failAt(child, field(key), what);
  throw InputError(file_ + ": " + field(key) + ": " + what);
}

YAML::Node Section::required(const std::string& key) const {
  const YAML::Node& n = node_;
  const YAML::Node child = n[key];
  if (!child.IsDefined()) throw InputError(file_ + ": " + field(key) + ": missing (required field)");
  if (child.IsNull()) failAt(child, field(key), "is empty (required field)");
  return child;
}

Section Section::section(const std::string& key) const {
  const YAML::Node child = required(key);
  return Section(child, file_, field(key));
}

double Section::toNumber(const YAML::Node& n, const std::string& fieldName) const {
  double v = 0.0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v))
    failAt(n, fieldName, "expected a number, got " + describe(n));
  if (!std::isfinite(v)) failAt(n, fieldName, "expected a finite number, got " + describe(n));
  return v;
}

long Section::toInteger(const YAML::Node& n, const std::string& fieldName) const {
  long v = 0;
  if (n.IsScalar() && YAML::convert<long>::decode(n, v)) return v;
  // Accept integral floats ("752.0") as some writers produce them.
  double d = 0.0;
  if (n.IsScalar() && YAML::convert<double>::decode(n, d) && std::isfinite(d) &&
      d == std::floor(d) && std::fabs(d) < 1e15)
    return static_cast<long>(d);
  failAt(n, fieldName, "expected an integer, got " + describe(n));
}

double Section::number(const std::string& key) const { return toNumber(required(key), field(key)); }

double Section::number(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  return number(key);
}

long Section::integer(const std::string& key) const { return toInteger(required(key), field(key)); }

std::string Section::string(const std::string& key) const {
  const YAML::Node n = required(key);
  if (!n.IsScalar()) failAt(n, field(key), "expected a text value, got " + describe(n));
  return n.Scalar();
}

std::string Section::string(const std::string& key, const std::string& fallback) const {
  if (!has(key)) return fallback;
  return string(key);
}

std::vector<double> Section::numbers(const std::string& key, std::size_t count) const {
  const YAML::Node n = required(key);
  if (!n.IsSequence()) failAt(n, field(key), "expected a list of numbers, got " + describe(n));
  if (count > 0 && n.size() != count)
    failAt(n, field(key),
           "expected " + std::to_string(count) + " numbers, got " + std::to_string(n.size()));
  std::vector<double> out;
  out.reserve(n.size());
  for (std::size_t i = 0; i < n.size(); ++i)
    out.push_back(toNumber(n[i], field(key) + "[" + std::to_string(i) + "]"));
  return out;
}

std::vector<long> Section::integers(const std::string& key, std::size_t count) const {
  const YAML::Node n = required(key);
  if (!n.IsSequence()) failAt(n, field(key), "expected a list of integers, got " + describe(n));
  if (count > 0 && n.size() != count)
    failAt(n, field(key),
           "expected " + std::to_string(count) + " integers, got " + std::to_string(n.size()));
  std::vector<long> out;
  out.reserve(n.size());
  for (std::size_t i = 0; i < n.size(); ++i)
    out.push_back(toInteger(n[i], field(key) + "[" + std::to_string(i) + "]"));
  return out;
}

Eigen::Matrix4d Section::matrix4Nested(const std::string& key) const {
  const YAML::Node n = required(key);
  if (!n.IsSequence() || n.size() != 4)
    failAt(n, field(key), "expected a 4x4 matrix as a list of 4 rows, got " +
                              (n.IsSequence() ? std::to_string(n.size()) + " rows" : describe(n)));
  Eigen::Matrix4d T;
  for (std::size_t r = 0; r < 4; ++r) {
    const YAML::Node row = n[r];
    const std::string rowField = field(key) + "[" + std::to_string(r) + "]";
    if (!row.IsSequence() || row.size() != 4)
      failAt(row, rowField, "expected a row of 4 numbers, got " +
                                (row.IsSequence() ? std::to_string(row.size()) + " numbers" : describe(row)));
    for (std::size_t c = 0; c < 4; ++c)
      T(static_cast<int>(r), static_cast<int>(c)) = toNumber(row[c], rowField + "[" + std::to_string(c) + "]");
  }
  return T;
}

Eigen::Matrix4d checkedTransform(const Eigen::Matrix4d& T, const std::string& file,
                                 const std::string& fieldName, double tol) {
  const Eigen::RowVector4d last = T.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw InputError(file + ": " + fieldName + ": last row of the transform must be [0, 0, 0, 1]");
  const Mat3 R = T.topLeftCorner<3, 3>();
  const double err = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (err > tol) {
    std::ostringstream os;
    os << "rotation part is not orthonormal (max |R^T R - I| = " << err << " > " << tol << ")";
    throw InputError(file + ": " + fieldName + ": " + os.str());
  }
  if (R.determinant() <= 0)
    throw InputError(file + ": " + fieldName + ": rotation part has determinant <= 0 (a reflection)");
  Eigen::Matrix4d out = T;
  out.topLeftCorner<3, 3>() = so3::normalize(R);
  return out;
}

std::string formatDouble(double v) {
  if (!std::isfinite(v)) throw std::invalid_argument("formatDouble: non-finite value");
  char buf[64];
  // Fewest significant digits that read back exactly.
  int digits = 1;
  for (; digits < 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  const int exponent = std::atoi(std::strchr(buf, 'e') + 1);
  // Plain decimals for ordinary magnitudes (200 -> "200.0", not "2e+02"), exponent otherwise.
  if (exponent >= -4 && exponent < 16)
    std::snprintf(buf, sizeof buf, "%.*f", std::max(digits - 1 - exponent, 0), v);
  else
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  std::string s = buf;
  const std::size_t e = s.find_first_of("eE");
  const bool hasDot = s.find('.') != std::string::npos;
  if (!hasDot) {
    if (e == std::string::npos)
      s += ".0";
    else
      s.insert(e, ".0");
  }
  return s;
}

std::string quoteString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default: out += c;
    }
  }
  return out + "\"";
}

}  // namespace tptio::yaml

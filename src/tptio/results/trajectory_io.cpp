#include "tptio/results/trajectory_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/core/text.h"

namespace tptio::results {
namespace {

/// Splits on commas and/or whitespace ("1, 2,3  4" -> 4 fields). An empty field between two
/// commas is kept as "" so that it is reported instead of silently shifting columns; one
/// trailing comma is tolerated.
std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  const std::size_t n = line.size();
  std::size_t i = 0;
  bool field_since_comma = false;  // a token was seen since the last comma (or line start)
  while (i < n) {
    const char c = line[i];
    if (c == ',') {
      if (!field_since_comma) out.emplace_back();  // ",," or leading comma: empty field
      field_since_comma = false;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else {
      const std::size_t b = i;
      while (i < n && line[i] != ',' && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      out.emplace_back(line, b, i - b);
      field_since_comma = true;
    }
  }
  return out;  // a trailing comma adds nothing
}

/// Exact decimal "digits * 10^exp10" representation of a plain decimal / scientific number.
struct Decimal {
  bool negative = false;
  std::string digits;  // no leading zeros unless the value is 0
  int exp10 = 0;
};

bool parseDecimal(const std::string& text, Decimal* d) {
  const std::string s = trim(text);
  std::size_t i = 0;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) d->negative = s[i++] == '-';
  bool any_digit = false, dot = false;
  int frac_digits = 0;
  std::string digits;
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (std::isdigit(static_cast<unsigned char>(c))) {
      digits.push_back(c);
      any_digit = true;
      if (dot) ++frac_digits;
    } else if (c == '.' && !dot) {
      dot = true;
    } else {
      break;
    }
  }
  if (!any_digit) return false;
  long exponent = 0;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    bool eneg = false;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) eneg = s[i++] == '-';
    bool edig = false;
    for (; i < s.size() && std::isdigit(static_cast<unsigned char>(s[i])); ++i) {
      exponent = exponent * 10 + (s[i] - '0');
      if (exponent > 1000) return false;
      edig = true;
    }
    if (!edig) return false;
    if (eneg) exponent = -exponent;
  }
  if (i != s.size()) return false;
  const std::size_t nz = digits.find_first_not_of('0');
  d->digits = nz == std::string::npos ? "0" : digits.substr(nz);
  d->exp10 = static_cast<int>(exponent) - frac_digits;
  return true;
}

/// value * 10^shift rounded half away from zero to an int64. False on overflow.
bool decimalToInt(const Decimal& d, int shift, std::int64_t* out) {
  std::string digits = d.digits;
  const int k = d.exp10 + shift;
  bool round_up = false;
  if (k >= 0) {
    if (digits != "0") digits.append(static_cast<std::size_t>(k), '0');
  } else {
    const long keep = static_cast<long>(digits.size()) + k;
    if (keep <= 0) {
      round_up = keep == 0 && digits[0] >= '5';
      digits = "0";
    } else {
      round_up = digits[static_cast<std::size_t>(keep)] >= '5';
      digits.resize(static_cast<std::size_t>(keep));
    }
  }
  if (digits.size() > 19) return false;
  unsigned long long v = std::strtoull(digits.c_str(), nullptr, 10);
  if (round_up) ++v;
  if (v > static_cast<unsigned long long>(std::numeric_limits<std::int64_t>::max())) return false;
  *out = d.negative ? -static_cast<std::int64_t>(v) : static_cast<std::int64_t>(v);
  return true;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// Quaternion order named by a header line, if any. Looks at the column names in order.
bool quatOrderFromHeader(const std::string& header, QuatOrder* order) {
  std::string h = lower(header);
  for (char& c : h)
    if (c == '#' || c == ',' || c == '[' || c == ']' || c == '(' || c == ')') c = ' ';
  std::istringstream is(h);
  std::string tok;
  int w_pos = -1, x_pos = -1, idx = 0;
  auto isName = [](const std::string& t, char axis) {
    const std::string a(1, axis);
    return t == "q" + a || t == "q_" + a || t == "q_rs_" + a || t == "q" + a + "_rs" ||
           t == "rot_" + a || t == "quat_" + a || t == "orientation." + a || t == "q." + a;
  };
  while (is >> tok) {
    if (w_pos < 0 && isName(tok, 'w')) w_pos = idx;
    if (x_pos < 0 && isName(tok, 'x')) x_pos = idx;
    ++idx;
  }
  if (w_pos < 0 || x_pos < 0) return false;
  *order = w_pos < x_pos ? QuatOrder::WXYZ : QuatOrder::XYZW;
  return true;
}

struct ReadOptions {
  bool force_euroc = false;  // EuRoC ground truth: ns + w x y z regardless of the content
};

/// A dataset folder stands for its ground truth: <dir>/mav0/state_groundtruth_estimate0/data.csv,
/// <dir>/state_groundtruth_estimate0/data.csv or <dir>/data.csv (the first that exists).
std::string resolveTrajectoryPath(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_directory(path, ec)) return path;
  for (const char* rel : {"mav0/state_groundtruth_estimate0/data.csv", "state_groundtruth_estimate0/data.csv", "data.csv"}) {
    const std::filesystem::path p = std::filesystem::path(path) / rel;
    if (std::filesystem::is_regular_file(p, ec)) return p.string();
  }
  throw InputError(where(path, 0,
                         "is a folder without ground truth (looked for mav0/state_groundtruth_estimate0/data.csv)"));
}

std::vector<NavState> readStates(const std::string& given_path, const ReadOptions& opt, bool* has_vb,
                                 TrajectoryReadReport* report_out) {
  const std::string path = resolveTrajectoryPath(given_path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(where(path, 0, "cannot open trajectory file"));
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string content = buf.str();
  const bool ends_with_newline = !content.empty() && content.back() == '\n';

  TrajectoryReadReport rep;
  std::vector<NavState> states;
  std::string last_header;
  bool format_decided = false;
  bool with_vb = false;
  long line_no = 0;
  long prev_line = 0;
  std::size_t pos = 0;
  while (pos < content.size()) {
    std::size_t nl = content.find('\n', pos);
    const bool last_line = nl == std::string::npos || nl + 1 >= content.size();
    std::string raw = content.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    pos = nl == std::string::npos ? content.size() : nl + 1;
    ++line_no;
    const std::string line = trim(raw);
    if (line.empty()) continue;
    if (line[0] == '#' || line[0] == '%') {
      if (!format_decided) last_header = line;
      continue;
    }
    const std::vector<std::string> f = splitFields(line);
    const bool unterminated = last_line && !ends_with_newline;
    // A header line without '#' (e.g. "timestamp,tx,ty,...") before the first data row.
    double first_value = 0.0;
    if (!format_decided && !f.empty() && !parseDouble(f[0], &first_value)) {
      last_header = line;
      continue;
    }
    auto bad = [&](const std::string& what) {
      if (unterminated) {
        ++rep.skipped_truncated_last_line;
        TPTIO_LOG(Warn) << where(path, line_no, "skipping incomplete last line (" + what + ")");
        return;
      }
      throw InputError(where(path, line_no, what));
    };
    if (f.size() < 8) {
      bad("expected at least 8 fields (t, x, y, z and a quaternion), got " + std::to_string(f.size()));
      continue;
    }
    double v[17];
    const std::size_t nread = std::min<std::size_t>(f.size(), 17);
    bool ok = true;
    for (std::size_t k = 0; k < nread && ok; ++k) {
      if (k == 0) continue;  // the timestamp is parsed exactly below
      if (!parseDouble(f[k], &v[k])) {
        bad("field " + std::to_string(k + 1) + " is not a finite number: '" + f[k] + "'");
        ok = false;
      }
    }
    if (!ok) continue;
    Decimal dt;
    if (!parseDecimal(f[0], &dt)) {
      bad("field 1 (timestamp) is not a number: '" + f[0] + "'");
      continue;
    }
    if (!format_decided) {
      double t0 = 0.0;
      parseDouble(f[0], &t0);
      rep.columns = f.size();
      if (opt.force_euroc) {
        rep.time_unit = TimeUnit::Nanoseconds;
        rep.quat_order = QuatOrder::WXYZ;
      } else {
        rep.time_unit = std::fabs(t0) > 1e12 ? TimeUnit::Nanoseconds : TimeUnit::Seconds;
        QuatOrder from_header;
        if (!last_header.empty() && quatOrderFromHeader(last_header, &from_header)) {
          rep.quat_order = from_header;
          rep.order_from_header = true;
        } else {
          rep.quat_order = rep.time_unit == TimeUnit::Nanoseconds ? QuatOrder::WXYZ : QuatOrder::XYZW;
        }
      }
      with_vb = rep.quat_order == QuatOrder::WXYZ && f.size() >= 17;
      format_decided = true;
    }
    Timestamp t = 0;
    if (!decimalToInt(dt, rep.time_unit == TimeUnit::Seconds ? 9 : 0, &t)) {
      bad("timestamp out of range: '" + f[0] + "'");
      continue;
    }
    if (with_vb && f.size() < 17) {
      bad("expected 17 fields like the first data row (pose, velocity, biases), got " +
          std::to_string(f.size()));
      continue;
    }
    Quat q = rep.quat_order == QuatOrder::XYZW ? Quat(v[7], v[4], v[5], v[6]) : Quat(v[4], v[5], v[6], v[7]);
    const double qn = q.norm();
    if (!(std::fabs(qn - 1.0) <= 1e-2)) {
      bad("quaternion norm is " + std::to_string(qn) + ", expected 1 (check the column order)");
      continue;
    }
    if (!states.empty()) {
      if (t < states.back().t) {
        throw InputError(where(path, line_no,
                               "timestamp " + f[0] + " is earlier than the one on line " +
                                   std::to_string(prev_line) + " (rows must be in time order)"));
      }
      if (t == states.back().t) {
        ++rep.skipped_duplicate_time;
        TPTIO_LOG(Debug) << where(path, line_no, "duplicate timestamp, row skipped");
        continue;
      }
    }
    NavState s;
    s.t = t;
    s.T_w_b = SE3(q.normalized(), Vec3(v[1], v[2], v[3]));
    if (with_vb) {
      s.v_w = Vec3(v[8], v[9], v[10]);
      s.bias_gyro = Vec3(v[11], v[12], v[13]);
      s.bias_accel = Vec3(v[14], v[15], v[16]);
    }
    states.push_back(s);
    prev_line = line_no;
  }
  if (states.empty()) throw InputError(where(path, 0, "no poses in trajectory file"));
  rep.rows = states.size();
  if (rep.skipped_duplicate_time > 0)
    TPTIO_LOG(Warn) << path << ": skipped " << rep.skipped_duplicate_time << " rows with a repeated timestamp";
  if (has_vb) *has_vb = with_vb;
  if (report_out) *report_out = rep;
  return states;
}

}  // namespace

std::string TrajectoryReadReport::describe() const {
  const bool ns = time_unit == TimeUnit::Nanoseconds;
  const bool wxyz = quat_order == QuatOrder::WXYZ;
  std::string name = ns && wxyz ? "EuRoC csv" : !ns && !wxyz ? "TUM" : "custom";
  return name + " (t[" + (ns ? "ns" : "s") + "] x y z " + (wxyz ? "qw qx qy qz" : "qx qy qz qw") +
         (columns > 8 ? ", " + std::to_string(columns) + " columns" : "") + ")";
}

Trajectory readTrajectory(const std::string& path, TrajectoryReadReport* report) {
  const std::vector<NavState> states = readStates(path, ReadOptions{}, nullptr, report);
  Trajectory traj;
  traj.reserve(states.size());
  for (const auto& s : states) traj.push_back({s.t, s.T_w_b});
  return traj;
}

std::vector<NavState> readTrajectoryStates(const std::string& path, bool* has_velocity_biases,
                                           TrajectoryReadReport* report) {
  return readStates(path, ReadOptions{}, has_velocity_biases, report);
}

std::vector<NavState> readEurocGroundTruth(const std::string& path, bool* has_velocity_biases,
                                           TrajectoryReadReport* report) {
  ReadOptions opt;
  opt.force_euroc = true;
  return readStates(path, opt, has_velocity_biases, report);
}

std::string formatSeconds(Timestamp t) {
  const bool neg = t < 0;
  // Work in unsigned to handle INT64_MIN.
  const unsigned long long a = neg ? 0ULL - static_cast<unsigned long long>(t) : static_cast<unsigned long long>(t);
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%s%llu.%09llu", neg ? "-" : "", a / 1000000000ULL, a % 1000000000ULL);
  return buf;
}

bool parseSecondsToNs(const std::string& text, Timestamp* out) {
  Decimal d;
  if (!parseDecimal(text, &d)) return false;
  return decimalToInt(d, 9, out);
}

TumWriter::TumWriter(const std::string& path, const std::string& frame_comment) : path_(path) {
  file_ = std::fopen(path.c_str(), "w");
  if (!file_) throw InputError(where(path, 0, std::string("cannot create file: ") + std::strerror(errno)));
  std::fprintf(file_, "# %s\n# timestamp[s] tx ty tz qx qy qz qw\n", frame_comment.c_str());
  std::fflush(file_);
}

TumWriter::~TumWriter() { close(); }

void TumWriter::write(Timestamp t, const SE3& T) {
  if (!file_) throw std::logic_error("TumWriter::write after close: " + path_);
  const Quat q = T.q.normalized();
  std::fprintf(file_, "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", formatSeconds(t).c_str(), T.t.x(), T.t.y(),
               T.t.z(), q.x(), q.y(), q.z(), q.w());
  // One line at a time reaches the OS: a killed process leaves every completed pose on disk.
  std::fflush(file_);
  ++written_;
}

void TumWriter::close() {
  if (file_) {
    std::fclose(file_);
    file_ = nullptr;
  }
}

void writeTum(const std::string& path, const Trajectory& traj, const std::string& frame_comment) {
  TumWriter w(path, frame_comment);
  for (const auto& p : traj) w.write(p);
  w.close();
}

void writeEurocGroundTruth(const std::string& path, const std::vector<NavState>& states) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(where(path, 0, std::string("cannot create file: ") + std::strerror(errno)));
  std::fprintf(f,
               "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
               "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
               "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
               "b_a_RS_S_z [m s^-2]\n");
  for (const auto& s : states) {
    const Quat q = s.T_w_b.q.normalized();
    const Vec3& p = s.T_w_b.t;
    std::fprintf(f, "%lld,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n",
                 static_cast<long long>(s.t), p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), s.v_w.x(),
                 s.v_w.y(), s.v_w.z(), s.bias_gyro.x(), s.bias_gyro.y(), s.bias_gyro.z(), s.bias_accel.x(),
                 s.bias_accel.y(), s.bias_accel.z());
  }
  std::fclose(f);
}

}  // namespace tptio::results

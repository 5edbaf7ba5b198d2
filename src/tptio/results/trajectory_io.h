#pragma once
// Trajectory files: TUM (read/write, streaming writer) and EuRoC ground-truth csv (read/write),
// with one explicit auto-detecting reader for the formats evo and OpenVINS produce.
//
// Formats
//  * TUM:   "t tx ty tz qx qy qz qw", t in seconds, Hamilton quaternion stored x y z w.
//           Separators: spaces/tabs or commas. Lines starting with '#' are comments.
//  * EuRoC: "#timestamp [ns], p_RS_R_x, p_RS_R_y, p_RS_R_z, q_RS_w, q_RS_x, q_RS_y, q_RS_z
//           [, v_RS_R_x..z, b_w_RS_S_x..z, b_a_RS_S_x..z]", t in integer nanoseconds, quaternion
//           stored w x y z. R is the (Vicon) world frame, S the body/IMU frame: the pose is T_R_S.
//  * "t x y z qw qx qy qz" (seconds, w first) is accepted when a header comment says so.
//
// Auto-detection rules of readTrajectory() (content only; the file extension is not used):
//  1. The quaternion order comes from the last header line (a '#' comment, or a first line whose
//     first field is not a number) when it names the quaternion columns: the first of
//     qw/q_w/q_RS_w versus qx/q_x/q_RS_x decides (w first -> "w x y z", x first -> "x y z w").
//  2. Otherwise it follows the time unit of the first data row: a first field > 1e12 is a
//     nanosecond timestamp, i.e. EuRoC (w x y z); anything else is seconds, i.e. TUM (x y z w).
//  3. The time unit is always decided by that value: > 1e12 means nanoseconds, else seconds.
//  Columns beyond the first 8 are ignored, except that an EuRoC-order file with >= 17 columns
//  also yields velocity and biases (readTrajectoryStates).
//
// Bad-input policy (every message is "file:line: what"):
//  * a row with fewer than 8 fields, a field that is not a finite number, or a quaternion whose
//    norm is not within 1 +- 0.01 (after which it is normalized) -> InputError;
//  * a timestamp smaller than the previous row's -> InputError naming both lines;
//  * skipped and counted (TrajectoryReadReport): a row whose timestamp repeats the previous one
//    (the first is kept), and a malformed *last* line that has no terminating newline (what a
//    killed writer can leave behind);
//  * a missing/unreadable file or a file without any pose -> InputError.
#include <cstdio>
#include <string>
#include <vector>

#include "tptio/core/types.h"

namespace tptio::results {

enum class QuatOrder { XYZW, WXYZ };
enum class TimeUnit { Seconds, Nanoseconds };

/// What the reader detected and what it skipped.
struct TrajectoryReadReport {
  QuatOrder quat_order = QuatOrder::XYZW;
  TimeUnit time_unit = TimeUnit::Seconds;
  bool order_from_header = false;  ///< the quaternion order was named by a header line
  std::size_t rows = 0;            ///< poses returned
  std::size_t columns = 0;         ///< fields in the first data row
  std::size_t skipped_duplicate_time = 0;
  std::size_t skipped_truncated_last_line = 0;
  /// "TUM (t[s] x y z qx qy qz qw)" / "EuRoC csv (t[ns] x y z qw qx qy qz ...)" etc.
  std::string describe() const;
};

/// Reads a trajectory file in any of the formats above (see the detection rules). A folder
/// (an EuRoC/ASL sequence) stands for its ground truth, the first that exists of
/// mav0/state_groundtruth_estimate0/data.csv, state_groundtruth_estimate0/data.csv, data.csv.
Trajectory readTrajectory(const std::string& path, TrajectoryReadReport* report = nullptr);

/// Like readTrajectory, also returning velocity and biases when the file has the EuRoC
/// ground-truth columns (>= 17 fields, EuRoC order); otherwise those stay zero and
/// *has_velocity_biases is false.
std::vector<NavState> readTrajectoryStates(const std::string& path, bool* has_velocity_biases = nullptr,
                                           TrajectoryReadReport* report = nullptr);

/// Reads EuRoC's mav0/state_groundtruth_estimate0/data.csv (forces EuRoC order and ns: the first
/// 8 columns are required, velocity/biases are read when all 17 are present).
std::vector<NavState> readEurocGroundTruth(const std::string& path, bool* has_velocity_biases = nullptr,
                                           TrajectoryReadReport* report = nullptr);

/// Timestamp as seconds with exactly 9 decimals, computed in integers (a double cannot hold
/// ns resolution at epoch-sized times): 1403715274302140000 -> "1403715274.302140000".
std::string formatSeconds(Timestamp t);
/// Exact decimal seconds -> ns (rounds beyond 9 decimals; accepts exponents "1.4e9").
/// Returns false when the text is not a number or overflows int64 ns.
bool parseSecondsToNs(const std::string& text, Timestamp* out);

/// Streaming TUM writer: every write() is one line, flushed at once, so a run that is killed
/// leaves a valid file holding every pose written so far. The header comments say the frame.
class TumWriter {
 public:
  /// frame_comment: which pose is stored, e.g.
  /// "T_w_b: pose of the IMU frame in a gravity-aligned world frame". Throws InputError when
  /// the file cannot be created.
  TumWriter(const std::string& path, const std::string& frame_comment);
  ~TumWriter();
  TumWriter(const TumWriter&) = delete;
  TumWriter& operator=(const TumWriter&) = delete;

  void write(Timestamp t, const SE3& T);
  void write(const StampedPose& p) { write(p.t, p.T_w_b); }
  void close();
  std::size_t written() const { return written_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::size_t written_ = 0;
};

/// Writes a whole trajectory as TUM (same format as TumWriter).
void writeTum(const std::string& path, const Trajectory& traj, const std::string& frame_comment);

/// Writes EuRoC ground-truth csv (17 columns: pose, velocity, gyro bias, accel bias).
void writeEurocGroundTruth(const std::string& path, const std::vector<NavState>& states);

}  // namespace tptio::results

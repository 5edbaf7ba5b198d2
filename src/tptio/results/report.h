#pragma once
// Run report: OUT/report.html, self-contained (inline SVG and CSS, no network), built from the
// files a run leaves in its output folder. PNG copies of the plots are drawn by
// odometry/report_png.h (writeRunReport), which is what `tptio run --report` and `tptio report`
// call.
//
// Files read from the run folder (each optional except the trajectory; a missing one leaves its
// section out and says so):
//
//  trajectory_tum.txt  TUM "t tx ty tz qx qy qz qw": T_w_b, the IMU frame in the gravity-aligned
//                      world frame (results/trajectory_io.h).
//  ground truth        --gt FILE (EuRoC csv or TUM, auto-detected by readTrajectory), else
//                      RUN/ground_truth.csv or RUN/ground_truth_tum.txt when present.
//  timing.csv          one row per processed frame. Header required, first column timestamp_ns:
//                        timestamp_ns,<stage>_ms[,<stage>_ms...][,other columns]
//                      every column named <stage>_ms is a stage duration in milliseconds (the stage
//                      name is the header without "_ms"), e.g.
//                        timestamp_ns,frontend_ms,backend_ms,total_ms
//                        1403715273262142976,4.12,11.8,16.3
//                      Stages named fe_* are sub-stages (tptio run: the frontend's frozen check,
//                      pyramid, prediction, tracking, rejection, detection): in the timing table,
//                      not in the histogram. Other columns are kept as numbers (NaN when not
//                      numeric). When frontend.csv
//                      is absent, columns `features` and `frozen` give the frontend plot; when
//                      events.csv is absent, `valid` (0|1) and `reset` (0|1) give init/reset events.
//  frontend.csv        one row per frame, frozen ones included. Header required:
//                        timestamp_ns,num_features,mean_track_length,frozen[,more columns ignored]
//                      num_features = features tracked/detected in the frame (int), mean_track_length
//                      = mean FeatureObservation::track_length over them (frames), frozen = 0|1
//                      (FrameFeatures::frozen: NUC/FFC freeze).
//  events.csv          one row per event. Header required:
//                        timestamp_ns,kind,message
//                      kind: nuc | reset | init | gap | any other lower-case word; message: free
//                      text, the rest of the line (may contain commas, no quoting).
//
// Rows that do not parse are skipped and listed in the report's warnings (the first 10 per file),
// so a report of a run that was killed mid-line still renders. The writers below produce exactly
// these formats, one flushed line per row.
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tptio/core/time.h"
#include "tptio/core/types.h"
#include "tptio/results/eval.h"
#include "tptio/results/plot.h"

namespace tptio::results {

// ---- run files -------------------------------------------------------------------------------

struct TimingTable {
  std::vector<std::string> stages;          ///< names without "_ms"
  std::vector<Timestamp> t;                 ///< one per row
  std::vector<std::vector<double>> ms;      ///< ms[stage][row]
  std::map<std::string, std::vector<double>> other;  ///< columns not ending in _ms, per row (NaN: not a number)
};
struct FrontendRow {
  Timestamp t = 0;
  int num_features = 0;
  double mean_track_length = 0;
  bool frozen = false;
};
struct RunEvent {
  Timestamp t = 0;
  std::string kind;     ///< nuc | reset | init | gap | ...
  std::string message;
};

/// The frontend.csv row of one frame: feature count, mean track length, frozen flag.
FrontendRow frontendRowOf(const FrameFeatures& frame);

/// Readers: throw InputError for a missing file or a wrong header; skip bad rows, appending
/// "file:line: what" to *warnings (at most 10 per file, then a count).
TimingTable readTimingCsv(const std::string& path, std::vector<std::string>* warnings = nullptr);
std::vector<FrontendRow> readFrontendCsv(const std::string& path, std::vector<std::string>* warnings = nullptr);
std::vector<RunEvent> readEventsCsv(const std::string& path, std::vector<std::string>* warnings = nullptr);

/// Streaming writer of one of the csv files above: each row is one line, flushed at once.
class RunCsvWriter {
 public:
  RunCsvWriter() = default;
  ~RunCsvWriter();
  RunCsvWriter(const RunCsvWriter&) = delete;
  RunCsvWriter& operator=(const RunCsvWriter&) = delete;
  /// Creates the file with `header` (without newline); throws InputError when it cannot.
  void open(const std::string& path, const std::string& header);
  bool isOpen() const { return file_ != nullptr; }
  void close();

 protected:
  void line(const std::string& text);

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
};

/// timing.csv; the stage names are fixed at open.
class TimingCsvWriter : public RunCsvWriter {
 public:
  void open(const std::string& path, const std::vector<std::string>& stages);
  /// One value (ms) per stage, in the order given to open(); throws std::invalid_argument otherwise.
  void write(Timestamp t, const std::vector<double>& stage_ms);

 private:
  std::size_t stages_ = 0;
};
class FrontendCsvWriter : public RunCsvWriter {
 public:
  void open(const std::string& path);
  void write(const FrontendRow& row);
};
class EventsCsvWriter : public RunCsvWriter {
 public:
  void open(const std::string& path);
  /// Newlines in the message are replaced by spaces.
  void write(Timestamp t, const std::string& kind, const std::string& message);
};

// ---- report ----------------------------------------------------------------------------------

struct ReportInputs {
  std::string run_dir;        ///< folder with the files above
  std::string trajectory;     ///< default RUN/trajectory_tum.txt
  std::string ground_truth;   ///< optional (see above)
  std::string title;          ///< default "tptio run: <folder name>"
  EvalOptions eval;           ///< alignment posyaw by default, as `tptio eval`
  std::size_t max_plot_points = 4000;  ///< per series in the SVG (uniformly thinned beyond)
};

struct ReportResult {
  std::string html_path;
  std::vector<plot::Figure> figures;  ///< every plot of the page, in order (for PNG output)
  bool has_ground_truth = false;
  std::optional<EvalResult> eval;     ///< when ground truth was given and associated
  std::vector<std::string> warnings;  ///< also shown in the page
};

/// Reads the run files, evaluates against ground truth when available, and writes
/// OUT_DIR/report.html (OUT_DIR is created). Throws InputError when the trajectory is missing or
/// unreadable, or the html cannot be written.
ReportResult writeReport(const ReportInputs& inputs, const std::string& out_dir);

/// The report's figures and HTML without writing anything (what writeReport writes).
ReportResult buildReport(const ReportInputs& inputs, std::string* html);

}  // namespace tptio::results

#include "tptio/results/report.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/core/text.h"
#include "tptio/results/trajectory_io.h"

namespace tptio::results {
namespace fs = std::filesystem;
using plot::Figure;
using plot::Marker;
using plot::Series;

namespace {

std::vector<std::string> splitComma(const std::string& line, std::size_t max_fields = 0) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    if (max_fields && out.size() + 1 == max_fields) {
      out.push_back(trim(line.substr(start)));
      break;
    }
    const auto p = line.find(',', start);
    out.push_back(trim(line.substr(start, p == std::string::npos ? std::string::npos : p - start)));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  return out;
}

bool parseInt(const std::string& s, long long* v) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  *v = std::strtoll(s.c_str(), &end, 10);
  return errno == 0 && end && *end == '\0';
}

// Reads a csv with a required header; calls row(line_no, fields) for every non-empty data line.
class CsvReader {
 public:
  CsvReader(const std::string& path, std::vector<std::string>* warnings) : path_(path), warnings_(warnings) {
    in_.open(path, std::ios::binary);
    if (!in_) throw InputError(path + ": cannot open");
  }
  std::string header() {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      line = trim(line);
      if (line.empty()) continue;
      if (line[0] == '#') line = trim(line.substr(1));
      return line;
    }
    throw InputError(path_ + ": empty file (expected a header line)");
  }
  bool next(std::string* line) {
    while (std::getline(in_, *line)) {
      ++line_no_;
      *line = trim(*line);
      if (!line->empty() && (*line)[0] != '#') return true;
    }
    return false;
  }
  void bad(const std::string& what) {
    ++bad_;
    if (warnings_ && bad_ <= 10) warnings_->push_back(where(path_, line_no_, what + "; row skipped"));
  }
  ~CsvReader() {
    if (warnings_ && bad_ > 10) warnings_->push_back(path_ + ": " + std::to_string(bad_ - 10) + " more bad rows skipped");
  }
  long line() const { return line_no_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<std::string>* warnings_;
  std::ifstream in_;
  long line_no_ = 0;
  long bad_ = 0;
};

void expectHeader(const CsvReader& r, const std::vector<std::string>& got, const std::vector<std::string>& want) {
  bool ok = got.size() >= want.size();
  for (std::size_t i = 0; ok && i < want.size(); ++i) ok = got[i] == want[i];
  if (!ok) {
    std::string w;
    for (const auto& s : want) w += (w.empty() ? "" : ",") + s;
    throw InputError(where(r.path(), r.line(), "header must start with '" + w + "'"));
  }
}

}  // namespace

// ---- readers ---------------------------------------------------------------------------------

TimingTable readTimingCsv(const std::string& path, std::vector<std::string>* warnings) {
  CsvReader r(path, warnings);
  const auto head = splitComma(r.header());
  expectHeader(r, head, {"timestamp_ns"});
  TimingTable t;
  std::vector<int> stage_of(head.size(), -1);  // column -> stage index, -1: other column
  for (std::size_t i = 1; i < head.size(); ++i) {
    std::string name = head[i];
    if (name.size() > 3 && name.compare(name.size() - 3, 3, "_ms") == 0) {
      name.resize(name.size() - 3);
      stage_of[i] = static_cast<int>(t.stages.size());
      t.stages.push_back(name);
    } else {
      t.other[name];
    }
  }
  if (t.stages.empty()) throw InputError(where(path, r.line(), "no <stage>_ms column after timestamp_ns"));
  t.ms.resize(t.stages.size());
  std::string line;
  while (r.next(&line)) {
    const auto f = splitComma(line);
    if (f.size() != head.size()) {
      r.bad(std::to_string(f.size()) + " fields, expected " + std::to_string(head.size()));
      continue;
    }
    long long ts = 0;
    if (!parseInt(f[0], &ts)) {
      r.bad("timestamp '" + f[0] + "' is not an integer (ns)");
      continue;
    }
    std::vector<double> v(t.stages.size());
    bool ok = true;
    for (std::size_t i = 1; ok && i < f.size(); ++i)
      if (stage_of[i] >= 0) ok = parseDouble(f[i], &v[static_cast<std::size_t>(stage_of[i])]);
    if (!ok) {
      r.bad("a stage time is not a finite number");
      continue;
    }
    t.t.push_back(ts);
    for (std::size_t i = 0; i < v.size(); ++i) t.ms[i].push_back(v[i]);
    for (std::size_t i = 1; i < f.size(); ++i) {
      if (stage_of[i] >= 0) continue;
      double x = NAN;
      if (!parseDouble(f[i], &x)) x = NAN;
      t.other[head[i]].push_back(x);
    }
  }
  return t;
}

std::vector<FrontendRow> readFrontendCsv(const std::string& path, std::vector<std::string>* warnings) {
  CsvReader r(path, warnings);
  const auto head = splitComma(r.header());
  expectHeader(r, head, {"timestamp_ns", "num_features", "mean_track_length", "frozen"});
  std::vector<FrontendRow> rows;
  std::string line;
  while (r.next(&line)) {
    const auto f = splitComma(line);
    FrontendRow row;
    long long ts = 0, n = 0, frozen = 0;
    if (f.size() < 4) {
      r.bad(std::to_string(f.size()) + " fields, expected at least 4");
      continue;
    }
    if (!parseInt(f[0], &ts) || !parseInt(f[1], &n) || !parseDouble(f[2], &row.mean_track_length) ||
        !parseInt(f[3], &frozen) || n < 0 || (frozen != 0 && frozen != 1)) {
      r.bad("expected integer timestamp_ns, integer num_features >= 0, number mean_track_length, frozen 0|1");
      continue;
    }
    row.t = ts;
    row.num_features = static_cast<int>(n);
    row.frozen = frozen == 1;
    rows.push_back(row);
  }
  return rows;
}

std::vector<RunEvent> readEventsCsv(const std::string& path, std::vector<std::string>* warnings) {
  CsvReader r(path, warnings);
  const auto head = splitComma(r.header(), 3);
  expectHeader(r, head, {"timestamp_ns", "kind", "message"});
  std::vector<RunEvent> events;
  std::string line;
  while (r.next(&line)) {
    const auto f = splitComma(line, 3);
    long long ts = 0;
    if (f.size() < 2 || !parseInt(f[0], &ts) || f[1].empty()) {
      r.bad("expected timestamp_ns,kind,message");
      continue;
    }
    events.push_back({ts, f[1], f.size() > 2 ? f[2] : ""});
  }
  return events;
}

// ---- writers ---------------------------------------------------------------------------------

FrontendRow frontendRowOf(const FrameFeatures& frame) {
  FrontendRow r;
  r.t = frame.t;
  r.num_features = static_cast<int>(frame.features.size());
  double sum = 0;
  for (const auto& f : frame.features) sum += f.track_length;
  r.mean_track_length = frame.features.empty() ? 0.0 : sum / static_cast<double>(frame.features.size());
  r.frozen = frame.frozen;
  return r;
}

RunCsvWriter::~RunCsvWriter() { close(); }

void RunCsvWriter::open(const std::string& path, const std::string& header) {
  close();
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw InputError(path + ": cannot create file");
  path_ = path;
  line(header);
}

void RunCsvWriter::close() {
  if (file_) std::fclose(file_);
  file_ = nullptr;
}

void RunCsvWriter::line(const std::string& text) {
  if (!file_) throw std::logic_error("RunCsvWriter: write before open");
  std::fputs(text.c_str(), file_);
  std::fputc('\n', file_);
  std::fflush(file_);
}

void TimingCsvWriter::open(const std::string& path, const std::vector<std::string>& stages) {
  std::string h = "timestamp_ns";
  for (const auto& s : stages) h += "," + s + "_ms";
  stages_ = stages.size();
  RunCsvWriter::open(path, h);
}

void TimingCsvWriter::write(Timestamp t, const std::vector<double>& stage_ms) {
  if (stage_ms.size() != stages_)
    throw std::invalid_argument("TimingCsvWriter: " + std::to_string(stage_ms.size()) + " values for " +
                                std::to_string(stages_) + " stages");
  std::string s = std::to_string(t);
  char buf[32];
  for (double v : stage_ms) {
    std::snprintf(buf, sizeof buf, ",%.4f", v);
    s += buf;
  }
  line(s);
}

void FrontendCsvWriter::open(const std::string& path) {
  RunCsvWriter::open(path, "timestamp_ns,num_features,mean_track_length,frozen");
}

void FrontendCsvWriter::write(const FrontendRow& row) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%lld,%d,%.3f,%d", static_cast<long long>(row.t), row.num_features,
                row.mean_track_length, row.frozen ? 1 : 0);
  line(buf);
}

void EventsCsvWriter::open(const std::string& path) { RunCsvWriter::open(path, "timestamp_ns,kind,message"); }

void EventsCsvWriter::write(Timestamp t, const std::string& kind, const std::string& message) {
  std::string m = message;
  std::replace(m.begin(), m.end(), '\n', ' ');
  std::replace(m.begin(), m.end(), '\r', ' ');
  line(std::to_string(t) + "," + kind + "," + m);
}

// ---- report ----------------------------------------------------------------------------------

namespace {

std::string html(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string fmt(double v, int prec = 3) {
  if (!std::isfinite(v)) return "&ndash;";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

const char* markerColor(const std::string& kind) {
  if (kind == "nuc") return "#ff7f0e";
  if (kind == "reset") return "#d62728";
  if (kind == "init") return "#2ca02c";
  if (kind == "gap") return "#9467bd";
  return "#7f7f7f";
}

std::vector<Marker> eventMarkers(const std::vector<RunEvent>& events, Timestamp t0) {
  std::vector<Marker> m;
  for (const auto& e : events) m.push_back({toSeconds(e.t - t0), e.kind, markerColor(e.kind), e.kind != "reset"});
  return m;
}

Series makeSeries(const std::string& label, std::vector<double> x, std::vector<double> y, const std::string& color,
                  std::size_t max_points, Series::Style style = Series::Style::Line, double width = 1.5) {
  plot::decimate(x, y, max_points);
  Series s;
  s.label = label;
  s.x = std::move(x);
  s.y = std::move(y);
  s.color = color;
  s.style = style;
  s.width = width;
  return s;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v.back();
}

std::string statsRow(const std::string& name, const ErrorStats& s, int prec) {
  return "<tr><th>" + html(name) + "</th><td>" + fmt(s.rmse, prec) + "</td><td>" + fmt(s.mean, prec) + "</td><td>" +
         fmt(s.median, prec) + "</td><td>" + fmt(s.std, prec) + "</td><td>" + fmt(s.max, prec) + "</td><td>" +
         std::to_string(s.count) + "</td></tr>\n";
}

std::string figureHtml(const Figure& f, const std::string& caption) {
  return "<figure class=\"plot\" id=\"fig_" + f.id + "\">" + plot::renderSvg(f) + "<figcaption>" + html(caption) +
         " <span class=\"png\">(PNG: plots/" + f.id + ".png)</span></figcaption></figure>\n";
}

// Sets body attributes once the page has loaded: data-figures-total, data-figures-ok (figures
// whose SVG has drawn series with a non-empty bounding box), data-errors (script errors) and
// data-report-status = ok | fail. Headless Chromium's --dump-dom shows them.
const char* kCheckScript = R"JS(
(function () {
  function check() {
    var figs = document.querySelectorAll('figure.plot');
    var ok = 0, bad = [];
    for (var i = 0; i < figs.length; ++i) {
      var svg = figs[i].querySelector('svg');
      var drawn = 0;
      if (svg) {
        var els = svg.querySelectorAll('g.series path, g.series circle, g.series rect');
        for (var k = 0; k < els.length; ++k) {
          var b = els[k].getBBox();
          if (b.width > 0 || b.height > 0) ++drawn;
        }
      }
      if (drawn > 0) { ++ok; figs[i].setAttribute('data-rendered', 'yes'); }
      else { bad.push(figs[i].id); figs[i].setAttribute('data-rendered', 'no'); }
    }
    var errs = window.__tptioErrors || [];
    document.body.setAttribute('data-figures-total', String(figs.length));
    document.body.setAttribute('data-figures-ok', String(ok));
    document.body.setAttribute('data-figures-bad', bad.join(' '));
    document.body.setAttribute('data-errors', errs.join(' | '));
    document.body.setAttribute('data-report-status', bad.length === 0 && errs.length === 0 ? 'ok' : 'fail');
  }
  if (document.readyState === 'complete') check(); else window.addEventListener('load', check);
})();
)JS";

const char* kStyle = R"CSS(
body { font-family: sans-serif; margin: 24px auto; max-width: 1600px; color: #222; }
h1 { font-size: 22px; } h2 { font-size: 17px; margin-top: 28px; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 8px 0; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; } th { background: #f3f3f3; }
td.l, th.l { text-align: left; }
.grid { display: flex; flex-wrap: wrap; gap: 12px; }
figure.plot { margin: 0; } figcaption { font-size: 12px; color: #555; max-width: 760px; }
.png { color: #999; } .warn { color: #a40; font-size: 13px; } .note { color: #666; font-size: 13px; }
)CSS";

}  // namespace

ReportResult buildReport(const ReportInputs& in, std::string* html_out) {
  ReportResult res;
  const fs::path run(in.run_dir);
  const std::string traj_path = in.trajectory.empty() ? (run / "trajectory_tum.txt").string() : in.trajectory;
  std::error_code ec;
  if (!fs::exists(traj_path, ec)) throw InputError(traj_path + ": trajectory file missing");
  const Trajectory est = readTrajectory(traj_path);
  const std::size_t maxp = std::max<std::size_t>(in.max_plot_points, 2);

  std::string gt_path = in.ground_truth;
  if (gt_path.empty())
    for (const char* name : {"ground_truth.csv", "ground_truth_tum.txt"})
      if (fs::exists(run / name, ec)) {
        gt_path = (run / name).string();
        break;
      }
  Trajectory gt;
  if (!gt_path.empty()) {
    gt = readTrajectory(gt_path);
    res.has_ground_truth = true;
    try {
      res.eval = evaluate(gt, est, in.eval);
      for (const auto& w : res.eval->warnings) res.warnings.push_back("evaluation: " + w);
    } catch (const InputError& e) {
      res.warnings.push_back(std::string("evaluation skipped: ") + e.what());
    }
  }

  std::vector<RunEvent> events;
  std::vector<FrontendRow> frontend;
  std::optional<TimingTable> timing;
  const auto optionalFile = [&](const char* name) -> std::string {
    const fs::path p = run / name;
    return fs::exists(p, ec) ? p.string() : std::string();
  };
  const std::string events_path = optionalFile("events.csv"), frontend_path = optionalFile("frontend.csv"),
                    timing_path = optionalFile("timing.csv");
  const auto guarded = [&](const std::string& path, auto&& read) {
    if (path.empty()) return;
    try {
      read();
    } catch (const InputError& e) {
      res.warnings.push_back(e.what());
    }
  };
  guarded(events_path, [&] { events = readEventsCsv(events_path, &res.warnings); });
  guarded(frontend_path, [&] { frontend = readFrontendCsv(frontend_path, &res.warnings); });
  guarded(timing_path, [&] { timing = readTimingCsv(timing_path, &res.warnings); });

  // A run that wrote only timing.csv with per-frame columns (features, frozen, valid, reset):
  // take the frontend rows and the init/reset events from there.
  if (timing && frontend_path.empty() && timing->other.count("features") && timing->other.count("frozen")) {
    const auto& n = timing->other.at("features");
    const auto& fz = timing->other.at("frozen");
    for (std::size_t i = 0; i < timing->t.size(); ++i)
      if (std::isfinite(n[i])) frontend.push_back({timing->t[i], static_cast<int>(n[i]), NAN, fz[i] == 1.0});
  }
  if (timing && events_path.empty() && timing->other.count("valid") && timing->other.count("reset")) {
    const auto& valid = timing->other.at("valid");
    const auto& reset = timing->other.at("reset");
    bool was_valid = false;
    for (std::size_t i = 0; i < timing->t.size(); ++i) {
      if (reset[i] == 1.0) events.push_back({timing->t[i], "reset", "estimator reset (timing.csv)"});
      const bool v = valid[i] == 1.0;
      if (v && !was_valid) events.push_back({timing->t[i], "init", "estimator initialized (timing.csv)"});
      was_valid = v && reset[i] != 1.0;
    }
  }

  // Time axis: seconds from the first pose of the estimate (or the earliest frontend row).
  Timestamp t0 = est.empty() ? 0 : est.front().t;
  if (!frontend.empty()) t0 = std::min(t0, frontend.front().t);
  const auto sec = [&](Timestamp t) { return toSeconds(t - t0); };
  const std::vector<Marker> markers = eventMarkers(events, t0);

  // Trajectory views: the estimate aligned onto ground truth (posyaw by default) when evaluated.
  std::vector<Vec3> pe, pg;
  for (const auto& p : est) pe.push_back(res.eval ? applyAlignment(res.eval->align, p.T_w_b).t : p.T_w_b.t);
  for (const auto& p : gt) pg.push_back(p.T_w_b.t);
  const std::string est_label =
      res.eval ? std::string("estimate (") + toString(res.eval->alignment) + "-aligned)" : std::string("estimate");
  for (int view = 0; view < 2; ++view) {
    Figure f;
    f.id = view == 0 ? "trajectory_top" : "trajectory_side";
    f.title = view == 0 ? "Trajectory, top view (x-y)" : "Trajectory, side view (x-z)";
    f.xlabel = "x [m]";
    f.ylabel = view == 0 ? "y [m]" : "z [m]";
    f.equal_aspect = true;
    f.height = 480;
    const auto coords = [&](const std::vector<Vec3>& p, std::vector<double>& x, std::vector<double>& y) {
      for (const auto& v : p) x.push_back(v.x()), y.push_back(view == 0 ? v.y() : v.z());
    };
    std::vector<double> x, y;
    if (!pg.empty()) {
      coords(pg, x, y);
      f.series.push_back(makeSeries("ground truth", x, y, "#444444", maxp, Series::Style::Line, 1.5));
    }
    x.clear(), y.clear();
    coords(pe, x, y);
    f.series.push_back(makeSeries(est_label, x, y, plot::color(0), maxp, Series::Style::Line, 1.8));
    if (!pe.empty())
      f.series.push_back(makeSeries("start", {x.front()}, {y.front()}, plot::color(2), 2, Series::Style::Points, 4));
    res.figures.push_back(f);
  }

  if (res.eval) {
    std::vector<double> t;
    for (Timestamp ts : res.eval->times) t.push_back(sec(ts));
    Figure fp;
    fp.id = "error_position";
    fp.title = "Position error (ATE) over time";
    fp.xlabel = "time [s]";
    fp.ylabel = "error [m]";
    fp.y_from_zero = true;
    fp.series.push_back(makeSeries("|p_gt - p_est|", t, res.eval->ate_trans_per_pose, plot::color(3), maxp));
    fp.markers = markers;
    res.figures.push_back(fp);
    Figure fr = fp;
    fr.id = "error_orientation";
    fr.title = "Orientation error over time";
    fr.ylabel = "error [deg]";
    fr.series = {makeSeries("angle(R_gt^T R_est)", t, res.eval->ate_rot_per_pose, plot::color(4), maxp)};
    res.figures.push_back(fr);
  }

  if (!frontend.empty()) {
    std::vector<double> t, n, len, ft, fz;
    for (const auto& r : frontend) {
      t.push_back(sec(r.t));
      n.push_back(r.num_features);
      len.push_back(r.mean_track_length);
      if (r.frozen) ft.push_back(sec(r.t)), fz.push_back(0.0);
    }
    Figure f;
    f.id = "features";
    f.title = "Tracked features per frame";
    f.xlabel = "time [s]";
    f.ylabel = "features";
    f.y_from_zero = true;
    f.series.push_back(makeSeries("features", t, n, plot::color(0), maxp));
    if (!ft.empty())
      f.series.push_back(makeSeries("frozen frame", ft, fz, "#ff7f0e", maxp, Series::Style::Points, 2.5));
    f.markers = markers;
    res.figures.push_back(f);
    const bool has_length = std::any_of(len.begin(), len.end(), [](double v) { return std::isfinite(v); });
    Figure g = f;
    g.id = "track_length";
    g.title = "Mean track length";
    g.ylabel = "frames";
    g.series = {makeSeries("mean track length", t, len, plot::color(2), maxp)};
    if (has_length) res.figures.push_back(g);
  }

  if (timing && !timing->t.empty()) {
    Figure f;
    f.id = "timing_histogram";
    f.title = "Per-stage time per frame";
    f.xlabel = "time [ms]";
    f.ylabel = "frames";
    double hi = 0;
    for (const auto& v : timing->ms) hi = std::max(hi, percentile(v, 0.99));
    if (!(hi > 0)) hi = 1;
    hi *= 1.05;
    for (std::size_t s = 0; s < timing->stages.size(); ++s) {
      // Sub-stages (e.g. tptio run's fe_*: the frontend's own parts) stay in the table only.
      if (timing->stages[s].rfind("fe_", 0) == 0) continue;
      std::vector<double> centers;
      const auto counts = plot::histogram(timing->ms[s], 0.0, hi, 40, &centers);
      f.series.push_back(makeSeries(timing->stages[s], centers, counts, plot::color(static_cast<int>(s)), maxp,
                                    Series::Style::Steps, 1.6));
    }
    res.figures.push_back(f);
  }

  // ---- HTML ----
  std::ostringstream h;
  std::string folder_name = fs::absolute(run, ec).lexically_normal().filename().string();
  if (folder_name.empty()) folder_name = fs::absolute(run, ec).lexically_normal().parent_path().filename().string();
  const std::string title = in.title.empty() ? "tptio run: " + folder_name : in.title;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << html(title) << "</title>\n"
    << "<script>window.__tptioErrors=[];window.addEventListener('error',function(e){window.__tptioErrors.push("
       "String(e.message||e));});</script>\n<style>"
    << kStyle << "</style></head>\n<body>\n<h1>" << html(title) << "</h1>\n";
  h << "<table class=\"summary\"><tr><th class=\"l\">run folder</th><td class=\"l\">" << html(in.run_dir)
    << "</td></tr><tr><th class=\"l\">trajectory</th><td class=\"l\">" << html(traj_path) << " (" << est.size()
    << " poses, " << fmt(est.empty() ? 0.0 : toSeconds(est.back().t - est.front().t), 1)
    << " s, T_w_b: IMU frame in the world frame)</td></tr><tr><th class=\"l\">ground truth</th><td class=\"l\">"
    << (gt_path.empty() ? std::string("none") : html(gt_path) + " (" + std::to_string(gt.size()) + " poses)")
    << "</td></tr>";
  if (!frontend.empty()) {
    long frozen = std::count_if(frontend.begin(), frontend.end(), [](const FrontendRow& r) { return r.frozen; });
    h << "<tr><th class=\"l\">frames</th><td class=\"l\">" << frontend.size() << " (" << frozen << " frozen)</td></tr>";
  }
  std::map<std::string, int> kinds;
  for (const auto& e : events) ++kinds[e.kind];
  if (!events.empty()) {
    h << "<tr><th class=\"l\">events</th><td class=\"l\">";
    bool first = true;
    for (const auto& [k, n] : kinds) h << (first ? "" : ", ") << n << " " << html(k), first = false;
    h << "</td></tr>";
  }
  h << "</table>\n";

  h << "<h2>Accuracy</h2>\n";
  if (res.eval) {
    const EvalResult& r = *res.eval;
    h << "<p class=\"note\">Alignment " << toString(r.alignment) << ", association max dt " << fmt(r.max_dt_s, 3)
      << " s: " << r.associated_poses << " of " << r.est_poses << " estimated poses associated; path length "
      << fmt(r.path_length_m, 2) << " m over " << fmt(r.duration_s, 1) << " s. ATE = "
      << fmt(r.ate_percent_of_length, 2) << " % of the path length.</p>\n";
    h << "<table class=\"ate\"><tr><th class=\"l\">ATE</th><th>rmse</th><th>mean</th><th>median</th><th>std</th>"
         "<th>max</th><th>n</th></tr>\n"
      << statsRow("translation [m]", r.ate_trans_m, 3) << statsRow("rotation [deg]", r.ate_rot_deg, 2)
      << statsRow("RPE per frame, translation [m]", r.rpe_frame_trans_m, 4)
      << statsRow("RPE per frame, rotation [deg]", r.rpe_frame_rot_deg, 3) << "</table>\n";
    h << "<table class=\"rpe\"><tr><th>RPE segment [m]</th><th>translation mean [m]</th><th>drift [%]</th>"
         "<th>translation rmse [m]</th><th>rotation mean [deg]</th><th>segments</th></tr>\n";
    for (const auto& s : r.rpe)
      h << "<tr><td>" << fmt(s.length_m, 1) << "</td><td>" << fmt(s.trans_m.mean, 3) << "</td><td>"
        << fmt(s.trans_mean_percent, 2) << "</td><td>" << fmt(s.trans_m.rmse, 3) << "</td><td>"
        << fmt(s.rot_deg.mean, 2) << "</td><td>" << s.trans_m.count << "</td></tr>\n";
    h << "</table>\n";
  } else {
    h << "<p class=\"note\">"
      << (res.has_ground_truth ? "Ground truth given, but the evaluation failed (see warnings)."
                               : "No ground truth: pass --gt FILE (EuRoC csv or TUM) for ATE/RPE and error plots.")
      << "</p>\n";
  }

  const auto section = [&](const std::string& name, const std::vector<std::string>& ids,
                           const std::vector<std::string>& captions, const std::string& missing) {
    h << "<h2>" << html(name) << "</h2>\n<div class=\"grid\">\n";
    bool any = false;
    for (std::size_t i = 0; i < ids.size(); ++i)
      for (const auto& f : res.figures)
        if (f.id == ids[i]) h << figureHtml(f, captions[i]), any = true;
    h << "</div>\n";
    if (!any) h << "<p class=\"note\">" << html(missing) << "</p>\n";
  };
  const std::string marks = events.empty() ? "" : " Dashed lines: events (nuc orange, init green, gap purple; "
                                                  "resets solid red).";
  section("Trajectory", {"trajectory_top", "trajectory_side"},
          {"Estimated trajectory" + std::string(res.eval ? " aligned onto the ground truth" : "") +
               "; equal scale on both axes.",
           "Height profile."},
          "");
  section("Error over time", {"error_position", "error_orientation"},
          {"Absolute position error per associated pose." + marks, "Absolute orientation error per associated pose."},
          "No error plots without ground truth.");
  section("Frontend", {"features", "track_length"},
          {"Features tracked in each frame; orange dots: frozen (NUC) frames." + marks,
           "Mean number of frames the features of a frame have been tracked."},
          "No frontend.csv in the run folder.");
  section("Timing", {"timing_histogram"}, {"Histogram of per-frame time by stage (0 to the 99th percentile)."},
          "No timing.csv in the run folder.");
  if (timing && !timing->t.empty()) {
    h << "<table class=\"timing\"><tr><th class=\"l\">stage</th><th>median [ms]</th><th>p90 [ms]</th>"
         "<th>max [ms]</th><th>frames</th></tr>\n";
    for (std::size_t s = 0; s < timing->stages.size(); ++s) {
      const auto& v = timing->ms[s];
      h << "<tr><td class=\"l\">" << html(timing->stages[s]) << "</td><td>" << fmt(percentile(v, 0.5), 2)
        << "</td><td>" << fmt(percentile(v, 0.9), 2) << "</td><td>" << fmt(*std::max_element(v.begin(), v.end()), 2)
        << "</td><td>" << v.size() << "</td></tr>\n";
    }
    h << "</table>\n";
  }

  h << "<h2>Events</h2>\n";
  if (events.empty()) {
    h << "<p class=\"note\">" << (events_path.empty() ? "No events.csv in the run folder." : "No events.") << "</p>\n";
  } else {
    h << "<table class=\"events\"><tr><th>time [s]</th><th class=\"l\">kind</th><th class=\"l\">message</th></tr>\n";
    const std::size_t shown = std::min<std::size_t>(events.size(), 500);
    for (std::size_t i = 0; i < shown; ++i)
      h << "<tr><td>" << fmt(sec(events[i].t), 3) << "</td><td class=\"l\">" << html(events[i].kind)
        << "</td><td class=\"l\">" << html(events[i].message) << "</td></tr>\n";
    h << "</table>\n";
    if (shown < events.size()) h << "<p class=\"note\">" << events.size() - shown << " more events in events.csv</p>\n";
  }
  if (!res.warnings.empty()) {
    h << "<h2>Warnings</h2>\n<ul class=\"warn\">\n";
    for (const auto& w : res.warnings) h << "<li>" << html(w) << "</li>\n";
    h << "</ul>\n";
  }
  h << "<p class=\"note\">Generated by tptio. Time axes: seconds since " << t0 << " ns.</p>\n";
  h << "<script>" << kCheckScript << "</script>\n</body></html>\n";
  if (html_out) *html_out = h.str();
  return res;
}

ReportResult writeReport(const ReportInputs& inputs, const std::string& out_dir) {
  std::string page;
  ReportResult res = buildReport(inputs, &page);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw InputError(out_dir + ": cannot create folder: " + ec.message());
  res.html_path = (fs::path(out_dir) / "report.html").string();
  std::ofstream out(res.html_path, std::ios::binary | std::ios::trunc);
  out << page;
  if (!out) throw InputError(res.html_path + ": cannot write");
  return res;
}

}  // namespace tptio::results

#include "tptio/results/eval.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <sstream>

#include "tptio/core/error.h"
#include "tptio/results/json.h"

namespace tptio::results {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / M_PI;

/// Rotation angle of a unit quaternion in [0, pi], accurate near 0 (no acos).
double angleOf(const Quat& q) { return 2.0 * std::atan2(q.vec().norm(), std::fabs(q.w())); }

void requireTimeOrder(const Trajectory& traj, const char* which) {
  for (std::size_t i = 1; i < traj.size(); ++i)
    if (traj[i].t < traj[i - 1].t)
      throw InputError(std::string(which) + " trajectory: pose " + std::to_string(i) +
                       " is earlier than the one before it (poses must be in time order)");
}

}  // namespace

const char* toString(Alignment a) {
  switch (a) {
    case Alignment::PosYaw: return "posyaw";
    case Alignment::SE3: return "se3";
    case Alignment::Sim3: return "sim3";
    case Alignment::None: return "none";
  }
  return "?";
}

Alignment parseAlignment(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "posyaw") return Alignment::PosYaw;
  if (n == "se3") return Alignment::SE3;
  if (n == "sim3") return Alignment::Sim3;
  if (n == "none") return Alignment::None;
  throw InputError("unknown alignment '" + name + "' (expected posyaw, se3, sim3 or none)");
}

ErrorStats computeStats(std::vector<double> v) {
  ErrorStats s;
  s.count = v.size();
  if (v.empty()) {
    s.rmse = s.mean = s.median = s.std = s.min = s.max = kNaN;
    return s;
  }
  const double n = static_cast<double>(v.size());
  double sum = 0.0, sum2 = 0.0;
  for (double x : v) {
    sum += x;
    sum2 += x * x;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum2 / n);
  double var = 0.0;  // two-pass population variance (numpy's np.std)
  for (double x : v) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / n);
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  const std::size_t m = v.size() / 2;
  s.median = v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
  return s;
}

Association associate(const Trajectory& gt, const Trajectory& est, double max_dt_s) {
  requireTimeOrder(gt, "ground-truth");
  requireTimeOrder(est, "estimated");
  // Clamped so that an absurd tolerance ("match anything") cannot overflow int64 ns.
  const Timestamp max_dt = max_dt_s * 1e9 >= 9e18 ? std::numeric_limits<Timestamp>::max()
                                                  : static_cast<Timestamp>(std::llround(max_dt_s * 1e9));
  // Candidate = nearest gt pose of each estimate. Nearest indices are non-decreasing in the
  // estimate index, so candidates competing for one gt pose are consecutive.
  struct Cand {
    std::size_t e, g;
    Timestamp d;
  };
  std::vector<Cand> cands;
  std::size_t j = 0;
  for (std::size_t i = 0; i < est.size() && !gt.empty(); ++i) {
    const Timestamp t = est[i].t;
    while (j + 1 < gt.size() && gt[j + 1].t <= t) ++j;
    std::size_t best = j;
    Timestamp d = std::llabs(gt[j].t - t);
    if (j + 1 < gt.size() && std::llabs(gt[j + 1].t - t) < d) {
      best = j + 1;
      d = std::llabs(gt[j + 1].t - t);
    }
    if (d <= max_dt) cands.push_back({i, best, d});
  }
  Association a;
  for (std::size_t k = 0; k < cands.size();) {
    std::size_t win = k, l = k;
    for (; l < cands.size() && cands[l].g == cands[k].g; ++l)
      if (cands[l].d < cands[win].d) win = l;  // ties: the earliest estimate
    a.est_index.push_back(cands[win].e);
    a.gt_index.push_back(cands[win].g);
    k = l;
  }
  return a;
}

AlignmentResult alignPositions(const std::vector<Vec3>& est, const std::vector<Vec3>& gt, Alignment method) {
  if (est.size() != gt.size()) throw std::invalid_argument("alignPositions: lists differ in length");
  AlignmentResult r;
  r.method = method;
  if (method == Alignment::None || est.empty()) return r;
  const double n = static_cast<double>(est.size());
  Vec3 mu_e = Vec3::Zero(), mu_g = Vec3::Zero();
  for (std::size_t i = 0; i < est.size(); ++i) {
    mu_e += est[i];
    mu_g += gt[i];
  }
  mu_e /= n;
  mu_g /= n;
  // C = 1/n sum (g - mu_g)(e - mu_e)^T: Umeyama's Sigma with the gt as "model".
  Mat3 C = Mat3::Zero();
  double sigma2_e = 0.0, norm_prod = 0.0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const Vec3 de = est[i] - mu_e, dg = gt[i] - mu_g;
    C.noalias() += dg * de.transpose();
    sigma2_e += de.squaredNorm();
    norm_prod += de.norm() * dg.norm();
  }
  C /= n;
  sigma2_e /= n;
  norm_prod /= n;
  Eigen::JacobiSVD<Mat3> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 U = svd.matrixU(), V = svd.matrixV();
  const Vec3 D = svd.singularValues();
  r.singular_values = D;
  Mat3 S = Mat3::Identity();
  if (U.determinant() * V.determinant() < 0.0) S(2, 2) = -1.0;
  if (method == Alignment::PosYaw) {
    // Maximize trace(Rz(yaw) H), H = C^T: yaw = atan2(H01 - H10, H00 + H11).
    const Mat3 H = C.transpose();
    const double A = H(0, 1) - H(1, 0), B = H(0, 0) + H(1, 1);
    const double yaw = std::atan2(A, B);
    r.R = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
    r.degenerate = std::hypot(A, B) <= 1e-9 * norm_prod || norm_prod == 0.0;
    r.s = 1.0;
  } else {
    r.R = U * S * V.transpose();
    r.degenerate = D(0) == 0.0 || D(1) <= 1e-9 * D(0);
    r.s = method == Alignment::Sim3 && sigma2_e > 0.0 ? (D.asDiagonal() * S).trace() / sigma2_e : 1.0;
  }
  r.t = mu_g - r.s * r.R * mu_e;
  return r;
}

SE3 applyAlignment(const AlignmentResult& a, const SE3& T) {
  return SE3(Quat(a.R) * T.q, a.s * (a.R * T.t) + a.t);
}

double pathLength(const std::vector<Vec3>& p) {
  double L = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) L += (p[i] - p[i - 1]).norm();
  return L;
}

std::vector<double> defaultSegmentLengths(double L) {
  const std::vector<double> ov_eval = {8, 16, 24, 32, 40};
  if (L >= 80.0) return ov_eval;
  std::vector<double> out;
  if (!(L > 0.0)) return out;
  for (double f : {0.1, 0.2, 0.3, 0.4, 0.5}) {
    const double x = f * L;
    const double mag = std::pow(10.0, std::floor(std::log10(x)) - 1.0);  // 2 significant digits
    const double v = std::round(x / mag) * mag;
    if (out.empty() || v > out.back()) out.push_back(v);
  }
  return out;
}

namespace {

/// Relative-pose error E = (G_i^-1 G_j)^-1 (P_i^-1 P_j): translation norm (m), angle (deg).
void relativeError(const SE3& gi, const SE3& gj, const SE3& pi, const SE3& pj, double* t_m, double* r_deg) {
  const SE3 E = (gi.inverse() * gj).inverse() * (pi.inverse() * pj);
  *t_m = E.t.norm();
  *r_deg = angleOf(E.q) * kRadToDeg;
}

}  // namespace

EvalResult evaluate(const Trajectory& gt, const Trajectory& est, const EvalOptions& opt) {
  if (!(opt.max_dt_s >= 0.0)) throw InputError("--max-dt must be >= 0, got " + std::to_string(opt.max_dt_s));
  for (double d : opt.segment_lengths_m)
    if (!(d > 0.0) || !std::isfinite(d))
      throw InputError("segment lengths must be positive, got " + std::to_string(d));
  EvalResult r;
  r.alignment = opt.alignment;
  r.max_dt_s = opt.max_dt_s;
  r.gt_poses = gt.size();
  r.est_poses = est.size();
  const Association a = associate(gt, est, opt.max_dt_s);
  r.associated_poses = a.size();
  if (a.size() < std::max<std::size_t>(opt.min_associated, 1)) {
    std::ostringstream os;
    os << "only " << a.size() << " of " << est.size() << " estimated poses have a ground-truth pose within "
       << opt.max_dt_s << " s (need " << opt.min_associated << ")";
    os.setf(std::ios::fixed);
    os.precision(3);
    if (!gt.empty() && !est.empty())
      os << "; gt spans " << toSeconds(gt.front().t) << ".." << toSeconds(gt.back().t) << " s, estimate spans "
         << toSeconds(est.front().t) << ".." << toSeconds(est.back().t)
         << " s: do both use the same clock and unit?";
    throw InputError(os.str());
  }

  const std::size_t n = a.size();
  std::vector<SE3> G(n), P(n);
  std::vector<Vec3> pg(n), pe(n);
  for (std::size_t k = 0; k < n; ++k) {
    G[k] = gt[a.gt_index[k]].T_w_b;
    P[k] = est[a.est_index[k]].T_w_b;
    pg[k] = G[k].t;
    pe[k] = P[k].t;
  }
  r.align = alignPositions(pe, pg, opt.alignment);
  if (r.align.degenerate)
    r.warnings.push_back(std::string("alignment '") + toString(opt.alignment) +
                         "' is ill-conditioned: the associated positions are (nearly) collinear or static");
  for (auto& p : P) p = applyAlignment(r.align, p);

  r.duration_s = toSeconds(est[a.est_index.back()].t - est[a.est_index.front()].t);
  r.path_length_m = pathLength(pg);

  // ATE
  r.times.resize(n);
  r.ate_trans_per_pose.resize(n);
  r.ate_rot_per_pose.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    r.times[k] = est[a.est_index[k]].t;
    r.ate_trans_per_pose[k] = (G[k].t - P[k].t).norm();
    r.ate_rot_per_pose[k] = angleOf(G[k].q.conjugate() * P[k].q) * kRadToDeg;
  }
  r.ate_trans_m = computeStats(r.ate_trans_per_pose);
  r.ate_rot_deg = computeStats(r.ate_rot_per_pose);
  r.ate_percent_of_length = r.path_length_m > 0.0 ? 100.0 * r.ate_trans_m.rmse / r.path_length_m : kNaN;

  // RPE over gt distance
  std::vector<double> acc(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) acc[k] = acc[k - 1] + (pg[k] - pg[k - 1]).norm();
  r.segments_default = opt.segment_lengths_m.empty();
  const std::vector<double> lengths =
      r.segments_default ? defaultSegmentLengths(r.path_length_m) : opt.segment_lengths_m;
  for (double d : lengths) {
    RpeSegment seg;
    seg.length_m = d;
    std::vector<double> et, er;
    std::size_t j = 0;
    for (std::size_t i = 0; i < n; ++i) {
      // First pose at least d further along the gt path (tolerance for summed rounding).
      if (j <= i) j = i + 1;
      while (j < n && acc[j] - acc[i] < d - 1e-9) ++j;
      if (j >= n) break;  // acc is non-decreasing: no later start finds an end either
      double t_m, r_deg;
      relativeError(G[i], G[j], P[i], P[j], &t_m, &r_deg);
      et.push_back(t_m);
      er.push_back(r_deg);
    }
    seg.trans_m = computeStats(et);
    seg.rot_deg = computeStats(er);
    seg.trans_mean_percent = 100.0 * seg.trans_m.mean / d;
    r.rpe.push_back(seg);
  }
  if (r.segments_default && r.path_length_m < 80.0 && !lengths.empty())
    r.warnings.push_back("gt path is shorter than 80 m: RPE segments are 10..50 % of its length");

  // Per-frame RPE (delta = 1 associated pose)
  std::vector<double> ft, fr;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    double t_m, r_deg;
    relativeError(G[k], G[k + 1], P[k], P[k + 1], &t_m, &r_deg);
    ft.push_back(t_m);
    fr.push_back(r_deg);
  }
  r.rpe_frame_trans_m = computeStats(ft);
  r.rpe_frame_rot_deg = computeStats(fr);
  return r;
}

namespace {

void statsFields(JsonWriter& w, const std::string& prefix, const std::string& unit, const ErrorStats& s,
                 bool with_std_min = true) {
  w.field(prefix + "rmse_" + unit, s.rmse);
  w.field(prefix + "mean_" + unit, s.mean);
  w.field(prefix + "median_" + unit, s.median);
  if (with_std_min) {
    w.field(prefix + "std_" + unit, s.std);
    w.field(prefix + "min_" + unit, s.min);
  }
  w.field(prefix + "max_" + unit, s.max);
}

}  // namespace

std::string toJson(const EvalResult& r) {
  JsonWriter w;
  w.beginObject();
  w.field("ate_rmse_m", r.ate_trans_m.rmse);
  w.field("ate_rmse_deg", r.ate_rot_deg.rmse);
  w.field("ate_percent_of_length", r.ate_percent_of_length);
  w.field("path_length_m", r.path_length_m);
  w.field("associated_poses", r.associated_poses);
  w.field("est_poses", r.est_poses);
  w.field("gt_poses", r.gt_poses);
  w.field("duration_s", r.duration_s);
  w.field("max_dt_s", r.max_dt_s);
  w.key("ate").beginObject();
  statsFields(w, "", "m", r.ate_trans_m);
  statsFields(w, "", "deg", r.ate_rot_deg);
  w.endObject();
  w.field("ate_mean_m", r.ate_trans_m.mean);
  w.field("ate_median_m", r.ate_trans_m.median);
  w.field("ate_max_m", r.ate_trans_m.max);
  w.field("ate_std_m", r.ate_trans_m.std);
  w.field("ate_mean_deg", r.ate_rot_deg.mean);
  w.field("ate_median_deg", r.ate_rot_deg.median);
  w.field("ate_max_deg", r.ate_rot_deg.max);

  w.key("alignment").beginObject();
  w.field("method", toString(r.align.method));
  w.field("frame", "T_gt_est: p_gt = scale * R * p_est + t");
  const Quat q(r.align.R);
  w.key("quaternion_wxyz").numbers({q.w(), q.x(), q.y(), q.z()});
  w.key("rotation_matrix").beginArray();
  for (int i = 0; i < 3; ++i) w.numbers({r.align.R(i, 0), r.align.R(i, 1), r.align.R(i, 2)});
  w.endArray();
  w.field("yaw_deg", std::atan2(r.align.R(1, 0), r.align.R(0, 0)) * kRadToDeg);
  w.key("translation_m").numbers({r.align.t.x(), r.align.t.y(), r.align.t.z()});
  w.field("scale", r.align.s);
  w.field("degenerate", r.align.degenerate);
  w.endObject();

  w.field("rpe_segments_default", r.segments_default);
  w.key("rpe").beginArray();
  for (const auto& s : r.rpe) {
    w.beginObject();
    w.field("segment_m", s.length_m);
    w.field("count", s.trans_m.count);
    statsFields(w, "trans_", "m", s.trans_m, false);
    w.field("trans_mean_percent", s.trans_mean_percent);
    statsFields(w, "rot_", "deg", s.rot_deg, false);
    w.endObject();
  }
  w.endArray();
  w.key("rpe_per_frame").beginObject();
  w.field("delta_frames", 1);
  w.field("count", r.rpe_frame_trans_m.count);
  statsFields(w, "trans_", "m", r.rpe_frame_trans_m, false);
  statsFields(w, "rot_", "deg", r.rpe_frame_rot_deg, false);
  w.endObject();
  w.key("warnings").beginArray();
  for (const auto& s : r.warnings) w.value(s);
  w.endArray();
  w.endObject();
  return w.str();
}

std::string formatTable(const EvalResult& r) {
  std::ostringstream os;
  char b[512];
  std::snprintf(b, sizeof(b), "associated %zu of %zu estimated poses with %zu gt poses (max dt %.3f s), %.2f s\n",
                r.associated_poses, r.est_poses, r.gt_poses, r.max_dt_s, r.duration_s);
  os << b;
  const Quat q(r.align.R);
  std::snprintf(b, sizeof(b),
                "alignment %-6s T_gt_est: yaw %.3f deg, rotation %.3f deg, t [%.4f %.4f %.4f] m, scale %.6f%s\n",
                toString(r.align.method), std::atan2(r.align.R(1, 0), r.align.R(0, 0)) * kRadToDeg,
                angleOf(q) * kRadToDeg, r.align.t.x(), r.align.t.y(), r.align.t.z(), r.align.s,
                r.align.degenerate ? " (ill-conditioned)" : "");
  os << b;
  std::snprintf(b, sizeof(b), "gt path length %.3f m\n\n", r.path_length_m);
  os << b;
  std::snprintf(b, sizeof(b), "%-16s %10s %10s %10s %10s %10s %10s\n", "ATE", "rmse", "mean", "median", "std",
                "min", "max");
  os << b;
  auto row = [&](const char* name, const ErrorStats& s) {
    std::snprintf(b, sizeof(b), "%-16s %10.4f %10.4f %10.4f %10.4f %10.4f %10.4f\n", name, s.rmse, s.mean, s.median,
                  s.std, s.min, s.max);
    os << b;
  };
  row("  trans [m]", r.ate_trans_m);
  row("  rot [deg]", r.ate_rot_deg);
  if (std::isfinite(r.ate_percent_of_length))
    std::snprintf(b, sizeof(b), "  ATE rmse = %.3f %% of the gt path length\n\n", r.ate_percent_of_length);
  else
    std::snprintf(b, sizeof(b), "  ATE rmse as %% of the gt path length: n/a (the gt does not move)\n\n");
  os << b;
  std::snprintf(b, sizeof(b), "%-16s %6s %9s %9s %9s %9s %8s %9s %9s %9s %9s\n", "RPE segment", "count",
                "t rmse", "t mean", "t median", "t max", "t drift", "r rmse", "r mean", "r median", "r max");
  os << b;
  std::snprintf(b, sizeof(b), "%-16s %6s %9s %9s %9s %9s %8s %9s %9s %9s %9s\n", "", "", "[m]", "[m]", "[m]", "[m]",
                "[%]", "[deg]", "[deg]", "[deg]", "[deg]");
  os << b;
  auto rpeRow = [&](const std::string& name, const ErrorStats& t, const ErrorStats& rr, double drift) {
    char drift_text[32] = "-";
    if (std::isfinite(drift)) std::snprintf(drift_text, sizeof(drift_text), "%.3f", drift);
    std::snprintf(b, sizeof(b), "%-16s %6zu %9.4f %9.4f %9.4f %9.4f %8s %9.4f %9.4f %9.4f %9.4f\n", name.c_str(),
                  t.count, t.rmse, t.mean, t.median, t.max, drift_text, rr.rmse, rr.mean, rr.median, rr.max);
    os << b;
  };
  for (const auto& s : r.rpe) {
    char name[64];
    std::snprintf(name, sizeof(name), "  %.6g m", s.length_m);
    rpeRow(name, s.trans_m, s.rot_deg, s.trans_mean_percent);
  }
  rpeRow("  per frame", r.rpe_frame_trans_m, r.rpe_frame_rot_deg, kNaN);
  for (const auto& w : r.warnings) os << "warning: " << w << "\n";
  return os.str();
}

}  // namespace tptio::results

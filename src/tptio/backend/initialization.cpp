#include "tptio/backend/initialization.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

namespace tptio::backend {

StationarityResult detectStationary(const std::deque<ImuSample>& imu, Timestamp t_end,
                                    double window_s, double max_accel_std, double max_gyro_std,
                                    double gravity) {
  StationarityResult r;
  const Timestamp t0 = t_end - fromSeconds(window_s);
  std::vector<const ImuSample*> s;
  for (const auto& x : imu)
    if (x.t >= t0 && x.t <= t_end) s.push_back(&x);
  if (s.size() < 10) return r;
  if (toSeconds(s.back()->t - s.front()->t) < 0.8 * window_s) return r;
  Vec3 ma = Vec3::Zero(), mg = Vec3::Zero();
  for (auto* x : s) {
    ma += x->accel;
    mg += x->gyro;
  }
  ma /= s.size();
  mg /= s.size();
  Vec3 va = Vec3::Zero(), vg = Vec3::Zero();
  for (auto* x : s) {
    va += (x->accel - ma).cwiseAbs2();
    vg += (x->gyro - mg).cwiseAbs2();
  }
  va /= s.size();
  vg /= s.size();
  r.mean_accel = ma;
  r.mean_gyro = mg;
  r.accel_std = std::sqrt(va.maxCoeff());
  r.gyro_std = std::sqrt(vg.maxCoeff());
  r.samples = static_cast<int>(s.size());
  r.stationary = r.accel_std < max_accel_std && r.gyro_std < max_gyro_std &&
                 std::abs(ma.norm() - gravity) < 0.1 * gravity;
  return r;
}

double yawOf(const Mat3& R) { return std::atan2(R(1, 0), R(0, 0)); }

Quat removeYaw(const Quat& q_w_b) {
  const double yaw = yawOf(q_w_b.toRotationMatrix());
  return (Quat(Eigen::AngleAxisd(-yaw, Vec3::UnitZ())) * q_w_b).normalized();
}

Quat gravityAlignedRotation(const Vec3& f_b) {
  // At rest the accelerometer measures -g in the body frame, i.e. "up": map it to +z.
  return removeYaw(Quat::FromTwoVectors(f_b.normalized(), Vec3::UnitZ()));
}

Vec3 staticAccelBias(const Vec3& f_b, double gravity) {
  const double n = f_b.norm();
  if (!(n > 0.0)) return Vec3::Zero();
  return (n - gravity) / n * f_b;
}

double maxRayAngle(const std::vector<Mat3>& R_w_c, const std::vector<Vec2>& xy) {
  if (xy.empty()) return 0.0;
  double max_angle = 0.0;
  const Vec3 d0 = (R_w_c[0] * Vec3(xy[0].x(), xy[0].y(), 1.0)).normalized();
  for (size_t k = 1; k < xy.size(); ++k) {
    const Vec3 dk = (R_w_c[k] * Vec3(xy[k].x(), xy[k].y(), 1.0)).normalized();
    max_angle = std::max(max_angle, std::acos(std::clamp(d0.dot(dk), -1.0, 1.0)));
  }
  return max_angle;
}

bool triangulate(const std::vector<Mat3>& R_w_c, const std::vector<Vec3>& p_w_c,
                 const std::vector<Vec2>& xy, Vec3* p_w, double min_angle_rad) {
  const int n = static_cast<int>(xy.size());
  if (n < 2) return false;
  Eigen::MatrixXd A(2 * n, 4);
  for (int k = 0; k < n; ++k) {
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = R_w_c[k].transpose();
    P.col(3) = -R_w_c[k].transpose() * p_w_c[k];
    A.row(2 * k) = xy[k].x() * P.row(2) - P.row(0);
    A.row(2 * k + 1) = xy[k].y() * P.row(2) - P.row(1);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  if (std::abs(X[3]) < 1e-12) return false;
  *p_w = X.head<3>() / X[3];
  for (int k = 0; k < n; ++k)
    if ((R_w_c[k].transpose() * (*p_w - p_w_c[k])).z() <= 1e-6) return false;
  return maxRayAngle(R_w_c, xy) >= min_angle_rad;
}

namespace {

struct SfmReprojection {
  explicit SfmReprojection(const Vec2& obs) : obs_(obs) {}
  template <typename T>
  bool operator()(const T* q_c_l, const T* t_c_l, const T* X, T* r) const {
    Eigen::Map<const Eigen::Quaternion<T>> q(q_c_l);
    Eigen::Matrix<T, 3, 1> p = q * Eigen::Map<const Eigen::Matrix<T, 3, 1>>(X) +
                               Eigen::Map<const Eigen::Matrix<T, 3, 1>>(t_c_l);
    r[0] = p[0] / p[2] - T(obs_.x());
    r[1] = p[1] / p[2] - T(obs_.y());
    return true;
  }
  Vec2 obs_;
};

// Known-rotation relative translation: t . ((R x_l) x x_n) = 0 for every correspondence.
bool relativeTranslation(const std::vector<Vec3>& xl, const std::vector<Vec3>& xn, const Mat3& R_n_l,
                         const SfmOptions& opt, Vec3* t_out, std::vector<int>* inliers) {
  const int n = static_cast<int>(xl.size());
  std::vector<Vec3> a(n);
  for (int i = 0; i < n; ++i) a[i] = (R_n_l * xl[i]).cross(xn[i]);
  auto inlierSet = [&](const Vec3& t, std::vector<int>* in) {
    in->clear();
    for (int i = 0; i < n; ++i) {
      const Vec3 line = t.cross(R_n_l * xl[i]);
      const double d = std::abs(xn[i].dot(line)) / std::max(1e-12, line.head<2>().norm());
      if (d < opt.ransac_threshold) in->push_back(i);
    }
  };
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> best, cur;
  Vec3 best_t = Vec3::Zero();
  for (int it = 0; it < opt.ransac_iterations; ++it) {
    const int i = pick(rng), j = pick(rng);
    if (i == j) continue;
    const Vec3 t = a[i].cross(a[j]);
    if (t.norm() < 1e-12) continue;
    inlierSet(t.normalized(), &cur);
    if (cur.size() > best.size()) {
      best = cur;
      best_t = t.normalized();
    }
  }
  if (best.size() < 8) return false;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::MatrixXd A(best.size(), 3);
    for (size_t k = 0; k < best.size(); ++k) A.row(k) = a[best[k]].normalized().transpose();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
    best_t = svd.matrixV().col(2);
    inlierSet(best_t, &cur);
    if (cur.size() < 8) return false;
    best = cur;
  }
  *t_out = best_t;
  *inliers = best;
  return true;
}

// Known-rotation PnP: [x]_x (R X + t) = 0, linear in t, two robust passes.
bool translationFromPoints(const Mat3& R_c_l, const std::vector<Vec3>& X, const std::vector<Vec3>& x,
                           double threshold, Vec3* t_c_l) {
  std::vector<int> use(X.size());
  for (size_t i = 0; i < X.size(); ++i) use[i] = static_cast<int>(i);
  for (int pass = 0; pass < 3; ++pass) {
    if (use.size() < 6) return false;
    Mat3 H = Mat3::Zero();
    Vec3 g = Vec3::Zero();
    for (int i : use) {
      const Mat3 S = hat(x[i]);
      H += S.transpose() * S;
      g += S.transpose() * (-S * (R_c_l * X[i]));
    }
    *t_c_l = H.ldlt().solve(g);
    std::vector<double> err(X.size());
    std::vector<int> next;
    for (size_t i = 0; i < X.size(); ++i) {
      const Vec3 p = R_c_l * X[i] + *t_c_l;
      err[i] = p.z() > 1e-6 ? (p.head<2>() / p.z() - x[i].head<2>()).norm() : 1e9;
      if (err[i] < threshold) next.push_back(static_cast<int>(i));
    }
    use = next;
  }
  return use.size() >= 6;
}

}  // namespace

bool solveSfm(const FeatureTable& features, int n, const std::vector<Mat3>& R_b0_bk,
              const SE3& T_i_c, const SfmOptions& opt, SfmResult* out, std::string* why) {
  const Mat3 R_ic = T_i_c.R();
  std::vector<Mat3> R_w_c(n);  // gyro-seeded camera rotations, "w" = body frame 0
  for (int k = 0; k < n; ++k) R_w_c[k] = R_b0_bk[k] * R_ic;
  const int last = n - 1;

  // Base pair (l, last): the earliest frame with enough rotation-compensated parallax.
  int l = -1;
  std::vector<Vec3> xl, xn;
  std::vector<std::int64_t> ids;
  for (int cand = 0; cand < last && l < 0; ++cand) {
    xl.clear();
    xn.clear();
    ids.clear();
    const Mat3 R_n_l = R_w_c[last].transpose() * R_w_c[cand];
    double sum = 0.0;
    for (const auto& [id, tr] : features.tracks()) {
      const auto* a = tr.at(cand);
      const auto* b = tr.at(last);
      if (!a || !b) continue;
      const Vec3 u = R_n_l * Vec3(a->xy.x(), a->xy.y(), 1.0);
      sum += (u.head<2>() / u.z() - b->xy).norm();
      xl.emplace_back(a->xy.x(), a->xy.y(), 1.0);
      xn.emplace_back(b->xy.x(), b->xy.y(), 1.0);
      ids.push_back(id);
    }
    if (static_cast<int>(xl.size()) >= opt.min_tracks && sum / xl.size() > opt.min_parallax) l = cand;
  }
  if (l < 0) {
    *why = "not enough parallax or correspondences in the window";
    return false;
  }
  const Mat3 R_n_l = R_w_c[last].transpose() * R_w_c[l];
  Vec3 t_n_l;
  std::vector<int> inl;
  if (!relativeTranslation(xl, xn, R_n_l, opt, &t_n_l, &inl)) {
    *why = "relative translation RANSAC failed";
    return false;
  }
  // Camera poses T_l_ck (l = reference). Disambiguate the sign of t by cheirality.
  std::vector<Mat3> R_l_c(n);
  std::vector<Vec3> p_l_c(n, Vec3::Zero());
  std::vector<bool> posed(n, false);
  for (int k = 0; k < n; ++k) R_l_c[k] = R_w_c[l].transpose() * R_w_c[k];
  std::map<std::int64_t, Vec3> pts;
  for (double sign : {1.0, -1.0}) {
    const Vec3 p_l_n = -R_n_l.transpose() * (sign * t_n_l);
    std::map<std::int64_t, Vec3> cand;
    for (int i : inl) {
      Vec3 X;
      if (triangulate({Mat3::Identity(), R_l_c[last]}, {Vec3::Zero(), p_l_n},
                      {xl[i].head<2>(), xn[i].head<2>()}, &X))
        cand[ids[i]] = X;
    }
    if (cand.size() > pts.size()) {
      pts = cand;
      p_l_c[last] = p_l_n;
    }
  }
  if (static_cast<int>(pts.size()) < std::max(8, opt.min_tracks / 2)) {
    *why = "too few points in front of both base cameras";
    return false;
  }
  posed[l] = posed[last] = true;

  auto triangulateAll = [&](double min_angle) {
    for (const auto& [id, tr] : features.tracks()) {
      if (pts.count(id)) continue;
      std::vector<Mat3> Rs;
      std::vector<Vec3> ps;
      std::vector<Vec2> xs;
      for (const auto& o : tr.obs)
        if (o.slot < n && posed[o.slot]) {
          Rs.push_back(R_l_c[o.slot]);
          ps.push_back(p_l_c[o.slot]);
          xs.push_back(o.xy);
        }
      Vec3 X;
      if (xs.size() >= 2 && triangulate(Rs, ps, xs, &X, min_angle)) pts[id] = X;
    }
  };
  std::vector<int> order;
  for (int k = l + 1; k < last; ++k) order.push_back(k);
  for (int k = l - 1; k >= 0; --k) order.push_back(k);
  for (int k : order) {
    std::vector<Vec3> X, x;
    for (const auto& [id, tr] : features.tracks()) {
      const auto* o = tr.at(k);
      auto it = pts.find(id);
      if (!o || it == pts.end()) continue;
      X.push_back(it->second);
      x.emplace_back(o->xy.x(), o->xy.y(), 1.0);
    }
    Vec3 t_c_l;
    const Mat3 R_c_l = R_l_c[k].transpose();
    if (!translationFromPoints(R_c_l, X, x, 3.0 * opt.reproj_threshold, &t_c_l)) {
      *why = "PnP failed for window frame " + std::to_string(k);
      return false;
    }
    p_l_c[k] = -R_l_c[k] * t_c_l;
    posed[k] = true;
    triangulateAll(0.5 * M_PI / 180.0);
  }
  triangulateAll(0.5 * M_PI / 180.0);

  // Bundle adjustment: rotations free (corrects the gyro bias), gauge fixed by frame l and the
  // translation of the last frame.
  std::vector<Eigen::Vector4d> q(n);  // x y z w of R_c_l
  std::vector<Vec3> t(n);
  for (int k = 0; k < n; ++k) {
    const Quat qc(R_l_c[k].transpose());
    q[k] = qc.coeffs();
    t[k] = -(R_l_c[k].transpose() * p_l_c[k]);
  }
  ceres::Problem problem;
  ceres::LossFunction* loss = new ceres::HuberLoss(opt.reproj_threshold);
  int nres = 0;
  for (auto& [id, X] : pts) {
    for (const auto& o : features.tracks().at(id).obs) {
      if (o.slot >= n) continue;
      auto* cost = new ceres::AutoDiffCostFunction<SfmReprojection, 2, 4, 3, 3>(new SfmReprojection(o.xy));
      problem.AddResidualBlock(cost, loss, q[o.slot].data(), t[o.slot].data(), X.data());
      ++nres;
    }
  }
  for (int k = 0; k < n; ++k)
    if (problem.HasParameterBlock(q[k].data()))
      problem.SetManifold(q[k].data(), new ceres::EigenQuaternionManifold);
  if (!problem.HasParameterBlock(q[l].data()) || !problem.HasParameterBlock(t[last].data())) {
    *why = "base frames unobserved";
    return false;
  }
  problem.SetParameterBlockConstant(q[l].data());
  problem.SetParameterBlockConstant(t[l].data());
  problem.SetParameterBlockConstant(t[last].data());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = 30;  // no wall-time limit: it made replays depend on the machine's load
  ceres::Solver::Summary sum;
  ceres::Solve(so, &problem, &sum);
  if (sum.termination_type == ceres::FAILURE) {
    *why = "SfM bundle adjustment failed";
    return false;
  }
  out->l = l;
  out->R_l_c.resize(n);
  out->p_l_c.resize(n);
  for (int k = 0; k < n; ++k) {
    if (!problem.HasParameterBlock(q[k].data())) {
      *why = "window frame without structure";
      return false;
    }
    const Mat3 R_c_l = Quat(q[k][3], q[k][0], q[k][1], q[k][2]).normalized().toRotationMatrix();
    out->R_l_c[k] = R_c_l.transpose();
    out->p_l_c[k] = -R_c_l.transpose() * t[k];
  }
  // Keep points that reproject well everywhere.
  out->points_l.clear();
  int good = 0;
  for (const auto& [id, X] : pts) {
    bool ok = true;
    for (const auto& o : features.tracks().at(id).obs) {
      if (o.slot >= n) continue;
      const Vec3 p = out->R_l_c[o.slot].transpose() * (X - out->p_l_c[o.slot]);
      if (p.z() <= 1e-6 || (p.head<2>() / p.z() - o.xy).norm() > opt.reproj_threshold) ok = false;
    }
    if (ok) {
      out->points_l[id] = X;
      ++good;
    }
  }
  if (good < std::max(8, opt.min_tracks / 2)) {
    *why = "too few consistent points after bundle adjustment (" + std::to_string(good) + ")";
    return false;
  }
  return true;
}

namespace {
void tangentBasis(const Vec3& g, Eigen::Matrix<double, 3, 2>* B) {
  const Vec3 a = g.normalized();
  Vec3 tmp(0, 0, 1);
  if (std::abs(a.dot(tmp)) > 0.9) tmp = Vec3(1, 0, 0);
  const Vec3 b = (tmp - a * a.dot(tmp)).normalized();
  B->col(0) = b;
  B->col(1) = a.cross(b);
}
}  // namespace

namespace {
// Copies of pre_in[1..n-1] repropagated with the bias prior (index 0: an unused placeholder).
std::vector<Preintegration> repropagatedCopies(const std::vector<const Preintegration*>& pre_in, int n,
                                               const Vec3& bg_prior) {
  std::vector<Preintegration> pre;
  pre.reserve(n);
  pre.push_back(*pre_in[1]);  // placeholder for index 0
  for (int k = 1; k < n; ++k) {
    pre.push_back(*pre_in[k]);
    pre.back().repropagate(Vec3::Zero(), bg_prior);
  }
  return pre;
}

// Gyro bias from the SfM rotations against the preintegrated ones (R[k] = R_x_bk, any common
// frame x); repropagates `pre` (index 0 unused) with it.
bool estimateGyroBias(std::vector<Preintegration>* pre, const std::vector<Mat3>& R, const Vec3& bg_prior,
                      Vec3* bg_out, std::string* why) {
  const int n = static_cast<int>(R.size());
  Mat3 A = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  for (int j = 1; j < n; ++j) {
    const Mat3 J = (*pre)[j].jacobian().block<3, 3>(kR, kBg);
    const Vec3 r = so3::log((*pre)[j].gamma().conjugate() * Quat(R[j - 1].transpose() * R[j]));
    A += J.transpose() * J;
    b += J.transpose() * r;
  }
  const Vec3 bg = bg_prior + A.ldlt().solve(b);
  if (!bg.allFinite() || bg.norm() > 0.5) {
    *why = "implausible gyro bias from alignment";
    return false;
  }
  for (int k = 1; k < n; ++k) (*pre)[k].repropagate(Vec3::Zero(), bg);
  *bg_out = bg;
  return true;
}
}  // namespace

bool alignWithBearings(const std::vector<const Preintegration*>& pre_in, const SfmResult& sfm,
                       const FeatureTable& features, const SE3& T_i_c, double G, const Vec3& bg_prior,
                       AlignmentResult* out, std::string* why) {
  using Mat36 = Eigen::Matrix<double, 3, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  const int n = static_cast<int>(sfm.R_l_c.size());
  const Mat3 R_ic = T_i_c.R();
  const Vec3 t_ic = T_i_c.t;
  // Body rotations in body frame 0 (the SfM's, gyro-seeded and refined by its BA).
  const Mat3 R_l_b0 = sfm.R_l_c[0] * R_ic.transpose();
  std::vector<Mat3> R(n);
  for (int k = 0; k < n; ++k) R[k] = R_l_b0.transpose() * sfm.R_l_c[k] * R_ic.transpose();
  std::vector<Preintegration> pre = repropagatedCopies(pre_in, n, bg_prior);
  Vec3 bg;
  if (!estimateGyroBias(&pre, R, bg_prior, &bg, why)) return false;

  // Body positions and velocities in frame 0, affine in theta = [v_0; g]:
  // p_k = A_k theta + c_k, v_k = B_k theta + d_k (p_0 = 0).
  std::vector<Mat36> A(n), B(n);
  std::vector<Vec3> c(n), d(n);
  Mat36 Gsel = Mat36::Zero();
  Gsel.rightCols<3>().setIdentity();
  A[0].setZero();
  B[0].setZero();
  B[0].leftCols<3>().setIdentity();
  c[0].setZero();
  d[0].setZero();
  for (int j = 1; j < n; ++j) {
    const int i = j - 1;
    const double dt = pre[j].dt();
    A[j] = A[i] + dt * B[i] + 0.5 * dt * dt * Gsel;
    c[j] = c[i] + dt * d[i] + R[i] * pre[j].alpha();
    B[j] = B[i] + dt * Gsel;
    d[j] = d[i] + R[i] * pre[j].beta();
  }
  // Observations of the SfM's inlier points.
  struct Obs {
    int k;
    Vec2 xy;
  };
  std::vector<std::vector<Obs>> tracks;
  for (const auto& [id, X] : sfm.points_l) {
    (void)X;
    auto it = features.tracks().find(id);
    if (it == features.tracks().end()) continue;
    std::vector<Obs> o;
    for (const auto& w : it->second.obs)
      if (w.slot < n) o.push_back({w.slot, w.xy});
    if (o.size() >= 2) tracks.push_back(std::move(o));
  }
  if (tracks.size() < 8) {
    *why = "bearing alignment: too few points";
    return false;
  }
  // Normal equations on theta with the points eliminated (each point's 3x3 block).
  // Row of observation (k, xy): a^T R_ck^T (p_f - C_k) = 0, a = (x e3 - e1) and (y e3 - e2),
  // C_k = A_k theta + c_k + R_k t_ic. `tangent`: theta = T theta' + [0; g0] with g on its tangent.
  std::vector<Vec3> points(tracks.size(), Vec3::Zero());
  bool have_points = false;
  auto solve = [&](const Eigen::MatrixXd& T, const Vec6& offset, Eigen::VectorXd* x) {
    const int m = static_cast<int>(T.cols());
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, m);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(m);
    std::vector<Mat3> Hff(tracks.size());
    std::vector<Eigen::MatrixXd> Hft(tracks.size());
    std::vector<Vec3> bf(tracks.size());
    std::vector<bool> use(tracks.size(), false);
    for (size_t f = 0; f < tracks.size(); ++f) {
      Mat3 hff = Mat3::Zero();
      Eigen::MatrixXd hft = Eigen::MatrixXd::Zero(3, m);
      Eigen::MatrixXd htt = Eigen::MatrixXd::Zero(m, m);
      Vec3 b_f = Vec3::Zero();
      Eigen::VectorXd b_t = Eigen::VectorXd::Zero(m);
      for (const Obs& o : tracks[f]) {
        const Mat3 Rc = R[o.k] * R_ic;
        const Vec3 c0 = c[o.k] + R[o.k] * t_ic + A[o.k] * offset;
        const Eigen::MatrixXd AT = A[o.k] * T;
        double w = 1.0;
        if (have_points) {
          const double z = (Rc.transpose() * (points[f] - (A[o.k] * (T * *x + offset) + c[o.k] + R[o.k] * t_ic))).z();
          w = 1.0 / std::max(z, 0.2);
        }
        for (int r = 0; r < 2; ++r) {
          Vec3 a = o.xy[r] * Vec3::UnitZ();
          a[r] -= 1.0;
          const Eigen::RowVector3d u = w * a.transpose() * Rc.transpose();
          const Eigen::RowVectorXd ut = -u * AT;
          const double y = u.dot(c0);
          hff += u.transpose() * u;
          hft += u.transpose() * ut;
          htt += ut.transpose() * ut;
          b_f += u.transpose() * y;
          b_t += ut.transpose() * y;
        }
      }
      Eigen::SelfAdjointEigenSolver<Mat3> es(hff);
      if (es.eigenvalues()[0] < 1e-9 * std::max(1e-12, es.eigenvalues()[2])) continue;
      const Mat3 hinv = hff.inverse();
      H += htt - hft.transpose() * hinv * hft;
      g += b_t - hft.transpose() * hinv * b_f;
      Hff[f] = hinv;
      Hft[f] = hft;
      bf[f] = b_f;
      use[f] = true;
    }
    *x = H.ldlt().solve(g);
    if (!x->allFinite()) return false;
    for (size_t f = 0; f < tracks.size(); ++f)
      if (use[f]) points[f] = Hff[f] * (bf[f] - Hft[f] * *x);
    return true;
  };
  Eigen::VectorXd x;
  const Eigen::MatrixXd I6 = Eigen::MatrixXd::Identity(6, 6);
  if (!solve(I6, Vec6::Zero(), &x)) {
    *why = "bearing alignment failed";
    return false;
  }
  have_points = true;
  for (int pass = 0; pass < 3; ++pass)
    if (!solve(I6, Vec6::Zero(), &x)) {  // reweighted by the points' inverse depths
      *why = "bearing alignment failed";
      return false;
    }
  Vec3 grav = x.tail<3>();
  out->gravity_error = grav;
  if (std::abs(grav.norm() - G) > 0.2 * G) {
    *why = "bearing alignment: |g| " + std::to_string(grav.norm());
    return false;
  }
  grav = grav.normalized() * G;
  Vec3 v0 = x.head<3>();
  for (int it = 0; it < 4; ++it) {
    Eigen::Matrix<double, 3, 2> Bt;
    tangentBasis(grav, &Bt);
    Eigen::MatrixXd T = Eigen::MatrixXd::Zero(6, 5);
    T.topLeftCorner<3, 3>().setIdentity();
    T.bottomRightCorner<3, 2>() = Bt;
    Vec6 offset = Vec6::Zero();
    offset.tail<3>() = grav;
    Eigen::VectorXd xt = Eigen::VectorXd::Zero(5);
    xt.head<3>() = v0;
    x = xt;  // for the depth weights
    if (!solve(T, offset, &x)) {
      *why = "bearing alignment: gravity refinement failed";
      return false;
    }
    v0 = x.head<3>();
    grav = (grav + Bt * x.tail<2>()).normalized() * G;
  }
  Vec6 theta;
  theta << v0, grav;
  // Gravity-aligned world: R_w_b0 maps g to (0, 0, -G); yaw of body 0 set to zero.
  Mat3 R_w_b0 = Quat::FromTwoVectors(grav.normalized(), Vec3(0, 0, -1)).toRotationMatrix();
  R_w_b0 = Eigen::AngleAxisd(-yawOf(R_w_b0), Vec3::UnitZ()).toRotationMatrix() * R_w_b0;
  out->bg = bg;
  out->q_w_b.resize(n);
  out->p_w_b.resize(n);
  out->v_w.resize(n);
  double len_metric = 0.0, len_sfm = 0.0;
  for (int k = 0; k < n; ++k) {
    out->q_w_b[k] = Quat(R_w_b0 * R[k]).normalized();
    out->p_w_b[k] = R_w_b0 * (A[k] * theta + c[k]);
    out->v_w[k] = R_w_b0 * (B[k] * theta + d[k]);
    if (k > 0) {
      len_metric += (out->p_w_b[k] - out->p_w_b[k - 1]).norm();
      len_sfm += (sfm.p_l_c[k] - sfm.p_l_c[k - 1]).norm();
    }
  }
  out->scale = len_sfm > 0.0 ? len_metric / len_sfm : 1.0;
  out->scale_rel_std = 0.0;
  for (const Vec3& v : out->v_w)
    if (!v.allFinite() || v.norm() > 50.0) {
      *why = "bearing alignment: implausible velocity";
      return false;
    }
  return true;
}

bool alignVisualInertial(const std::vector<const Preintegration*>& pre_in, const SfmResult& sfm,
                         const SE3& T_i_c, double G, const Vec3& bg_prior, AlignmentResult* out,
                         std::string* why) {
  const int n = static_cast<int>(sfm.R_l_c.size());
  const Mat3 R_ic = T_i_c.R();
  const Vec3 t_ic = T_i_c.t;
  std::vector<Mat3> R(n);  // R_l_bk
  for (int k = 0; k < n; ++k) R[k] = sfm.R_l_c[k] * R_ic.transpose();
  std::vector<Preintegration> pre = repropagatedCopies(pre_in, n, bg_prior);
  // Gyro bias: rotations of the SfM against the preintegrated ones.
  Vec3 bg;
  if (!estimateGyroBias(&pre, R, bg_prior, &bg, why)) return false;

  // Linear alignment: x = [v^b_0 .. v^b_{n-1}, g_l (3), 100 * s].
  std::vector<Vec3> pc(n);
  for (int k = 0; k < n; ++k) pc[k] = sfm.p_l_c[k];
  double scale_rel_std = 0.0;  // of the last solve
  auto solve = [&](bool refine, const Vec3& g0, Eigen::VectorXd* x) {
    const int ng = refine ? 2 : 3;
    const int dim = 3 * n + ng + 1;
    double bb = 0.0;
    Eigen::Matrix<double, 3, 2> B;
    if (refine) tangentBasis(g0, &B);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(dim);
    for (int j = 1; j < n; ++j) {
      const int i = j - 1;
      const double dt = pre[j].dt();
      const Mat3 Rit = R[i].transpose();
      Eigen::MatrixXd Aij = Eigen::MatrixXd::Zero(6, 6 + ng + 1);
      Eigen::VectorXd bij(6);
      Aij.block<3, 3>(0, 0) = -dt * Mat3::Identity();
      Aij.block<3, 1>(0, 6 + ng) = Rit * (pc[j] - pc[i]) / 100.0;
      bij.head<3>() = pre[j].alpha() + Rit * R[j] * t_ic - t_ic;
      Aij.block<3, 3>(3, 0) = -Mat3::Identity();
      Aij.block<3, 3>(3, 3) = Rit * R[j];
      bij.tail<3>() = pre[j].beta();
      const Mat3 Gp = -0.5 * dt * dt * Rit, Gv = -dt * Rit;
      if (refine) {
        Aij.block<3, 2>(0, 6) = Gp * B;
        Aij.block<3, 2>(3, 6) = Gv * B;
        bij.head<3>() -= Gp * g0;
        bij.tail<3>() -= Gv * g0;
      } else {
        Aij.block<3, 3>(0, 6) = Gp;
        Aij.block<3, 3>(3, 6) = Gv;
      }
      const Eigen::MatrixXd Hl = Aij.transpose() * Aij;
      const Eigen::VectorXd gl = Aij.transpose() * bij;
      // Velocity blocks at 3i (6 entries: v_i, v_j), gravity/scale at the end.
      H.block(3 * i, 3 * i, 6, 6) += Hl.topLeftCorner(6, 6);
      H.block(3 * n, 3 * n, ng + 1, ng + 1) += Hl.bottomRightCorner(ng + 1, ng + 1);
      H.block(3 * i, 3 * n, 6, ng + 1) += Hl.topRightCorner(6, ng + 1);
      H.block(3 * n, 3 * i, ng + 1, 6) += Hl.bottomLeftCorner(ng + 1, 6);
      g.segment(3 * i, 6) += gl.head(6);
      g.tail(ng + 1) += gl.tail(ng + 1);
      bb += bij.squaredNorm();
    }
    const auto ldlt = (H * 1000.0).ldlt();
    *x = ldlt.solve(g * 1000.0);
    // Scale uncertainty: residual variance (6 equations per pair) times (H^-1)_ss.
    const int dof = 6 * (n - 1) - dim;
    if (dof > 0 && x->allFinite()) {
      const double sigma2 = std::max(0.0, bb - x->dot(g)) / dof;
      Eigen::VectorXd e = Eigen::VectorXd::Zero(dim);
      e[dim - 1] = 1000.0;
      const double var_s = sigma2 * ldlt.solve(e)[dim - 1];
      scale_rel_std = std::sqrt(std::max(0.0, var_s)) / std::max(1e-12, std::abs((*x)[dim - 1]));
    }
    return x->allFinite();
  };
  Eigen::VectorXd x;
  if (!solve(false, Vec3::Zero(), &x)) {
    *why = "linear alignment failed";
    return false;
  }
  double s = x[3 * n + 3] / 100.0;
  Vec3 g = x.segment<3>(3 * n);
  out->gravity_error = g;
  if (s <= 0.0 || std::abs(g.norm() - G) > 0.2 * G) {
    *why = "linear alignment: scale " + std::to_string(s) + ", |g| " + std::to_string(g.norm());
    return false;
  }
  g = g.normalized() * G;
  for (int it = 0; it < 4; ++it) {
    if (!solve(true, g, &x)) {
      *why = "gravity refinement failed";
      return false;
    }
    Eigen::Matrix<double, 3, 2> B;
    tangentBasis(g, &B);
    g = (g + B * x.segment<2>(3 * n)).normalized() * G;
  }
  s = x[3 * n + 2] / 100.0;
  out->scale_rel_std = scale_rel_std;
  if (!(s > 0.0)) {
    *why = "non-positive scale after gravity refinement";
    return false;
  }
  // Gravity-aligned world: R_w_l maps g_l to (0, 0, -G); yaw of body 0 set to zero.
  Mat3 R_w_l = Quat::FromTwoVectors(g.normalized(), Vec3(0, 0, -1)).toRotationMatrix();
  const double yaw0 = yawOf(R_w_l * R[0]);
  R_w_l = Eigen::AngleAxisd(-yaw0, Vec3::UnitZ()).toRotationMatrix() * R_w_l;
  out->bg = bg;
  out->scale = s;
  out->q_w_b.resize(n);
  out->p_w_b.resize(n);
  out->v_w.resize(n);
  const Vec3 p0 = s * pc[0] - R[0] * t_ic;
  for (int k = 0; k < n; ++k) {
    out->q_w_b[k] = Quat(R_w_l * R[k]).normalized();
    out->p_w_b[k] = R_w_l * (s * pc[k] - R[k] * t_ic - p0);
    out->v_w[k] = R_w_l * R[k] * x.segment<3>(3 * k);
  }
  return true;
}

}  // namespace tptio::backend

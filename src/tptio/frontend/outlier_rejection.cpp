#include "tptio/frontend/outlier_rejection.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>

namespace tptio {

double epipolarAngularError(const Vec3& f0, const Vec3& f1, const Mat3& R_c1_c0, const Vec3& t) {
  const Vec3 n = t.cross(R_c1_c0 * f0);
  const double nn = n.norm();
  if (nn < 1e-12) return 0.0;
  return std::abs(f1.dot(n)) / (nn * f1.norm());
}

namespace {
int countInliers(const std::vector<Vec3>& f0, const std::vector<Vec3>& f1, const Mat3& R, const Vec3& t,
                 double thr, std::vector<std::uint8_t>* mask) {
  int n = 0;
  for (std::size_t i = 0; i < f0.size(); ++i) {
    const bool in = epipolarAngularError(f0[i], f1[i], R, t) < thr;
    if (mask) (*mask)[i] = in ? 1 : 0;
    n += in;
  }
  return n;
}
}  // namespace

std::vector<std::uint8_t> ransacTranslationKnownRotation(const std::vector<Vec3>& f0,
                                                         const std::vector<Vec3>& f1, const Mat3& R_c1_c0,
                                                         const RansacConfig& config, Vec3* t_out) {
  const int n = static_cast<int>(f0.size());
  std::vector<std::uint8_t> mask(n, 1);
  if (t_out) t_out->setZero();
  if (n < 3) return mask;
  // Constraint normals: t . c_i = 0 with c_i = (R f0_i) x f1_i. Their norm is the rotation-
  // compensated parallax; with no parallax at all every match is an inlier of any t.
  std::vector<Vec3> c(n);
  for (int i = 0; i < n; ++i) c[i] = (R_c1_c0 * f0[i]).cross(f1[i]);

  std::mt19937_64 rng(config.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  int best = -1;
  Vec3 best_t = Vec3::UnitZ();
  int iterations = config.max_iterations;
  for (int it = 0; it < iterations; ++it) {
    const int a = pick(rng);
    int b = pick(rng);
    if (a == b) b = (b + 1) % n;
    Vec3 t = c[a].cross(c[b]);
    const double tn = t.norm();
    if (tn < 1e-12) continue;  // degenerate pair (no parallax or parallel constraints)
    t /= tn;
    const int inl = countInliers(f0, f1, R_c1_c0, t, config.threshold, nullptr);
    if (inl > best) {
      best = inl;
      best_t = t;
      const double w = static_cast<double>(inl) / n;
      const double p_fail = 1.0 - w * w;
      if (p_fail <= 1e-12) break;
      const int needed = static_cast<int>(std::ceil(std::log(1.0 - config.confidence) / std::log(p_fail)));
      iterations = std::min(config.max_iterations, std::max(needed, 8));
    }
  }
  if (best < 0) return mask;  // no parallax anywhere: nothing to reject
  countInliers(f0, f1, R_c1_c0, best_t, config.threshold, &mask);
  // Refine t: smallest eigenvector of sum c_i c_i^T / |c_i|^2 over the inliers.
  Mat3 A = Mat3::Zero();
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const double cn = c[i].squaredNorm();
    if (!mask[i] || cn < 1e-16) continue;
    A += c[i] * c[i].transpose() / cn;
    ++m;
  }
  if (m >= 3) {
    Eigen::SelfAdjointEigenSolver<Mat3> es(A);
    Vec3 t = es.eigenvectors().col(0);
    if (t.dot(best_t) < 0) t = -t;
    std::vector<std::uint8_t> refined(n, 1);
    if (countInliers(f0, f1, R_c1_c0, t, config.threshold, &refined) >= best) {
      mask.swap(refined);
      best_t = t;
    }
  }
  if (t_out) *t_out = best_t;
  return mask;
}

std::vector<std::uint8_t> ransacEssential(const std::vector<Vec2>& xy0, const std::vector<Vec2>& xy1,
                                          const RansacConfig& config) {
  const int n = static_cast<int>(xy0.size());
  std::vector<std::uint8_t> mask(n, 1);
  if (n < 8) return mask;
  std::vector<cv::Point2d> p0(n), p1(n);
  for (int i = 0; i < n; ++i) {
    p0[i] = {xy0[i].x(), xy0[i].y()};
    p1[i] = {xy1[i].x(), xy1[i].y()};
  }
  cv::setRNGSeed(static_cast<int>(config.seed));
  cv::Mat inl;
  cv::Mat E = cv::findEssentialMat(p0, p1, 1.0, cv::Point2d(0, 0), cv::RANSAC, config.confidence,
                                   config.threshold, inl);
  if (E.empty() || inl.empty()) return mask;
  for (int i = 0; i < n; ++i) mask[i] = inl.at<uchar>(i) ? 1 : 0;
  return mask;
}

}  // namespace tptio

#include "tptio/frontend/klt_tracker.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tptio {

namespace {
constexpr int kMaxPoints = 128;
}

PatchPatternType parsePatchPattern(const std::string& name) {
  if (name == "disc52") return PatchPatternType::Disc52;
  if (name == "square9") return PatchPatternType::Square9;
  if (name == "square11") return PatchPatternType::Square11;
  throw std::invalid_argument("unknown patch pattern '" + name + "' (disc52, square9, square11)");
}
std::string toString(PatchPatternType p) {
  switch (p) {
    case PatchPatternType::Disc52: return "disc52";
    case PatchPatternType::Square9: return "square9";
    case PatchPatternType::Square11: return "square11";
  }
  return "?";
}
std::string toString(WarpModel w) { return w == WarpModel::SE2 ? "se2" : "translation"; }
std::string toString(PhotometricModel m) {
  return m == PhotometricModel::Affine ? "affine" : "mean-normalized";
}
const char* toString(TrackStatus s) {
  switch (s) {
    case TrackStatus::Ok: return "ok";
    case TrackStatus::OutOfImage: return "out_of_image";
    case TrackStatus::NotConverged: return "not_converged";
    case TrackStatus::LowZncc: return "low_zncc";
    case TrackStatus::BadTemplate: return "bad_template";
  }
  return "?";
}

std::vector<Eigen::Vector2f> makePatchPattern(PatchPatternType type, float spacing) {
  std::vector<Eigen::Vector2f> p;
  if (type == PatchPatternType::Disc52) {
    for (int iy = 0; iy < 8; ++iy)
      for (int ix = 0; ix < 8; ++ix) {
        const float x = ix - 3.5f, y = iy - 3.5f;
        if (std::abs(x) + std::abs(y) > 5.5f) continue;  // 3 points off each corner
        p.emplace_back(x * spacing, y * spacing);
      }
  } else {
    const int h = type == PatchPatternType::Square9 ? 4 : 5;
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x) p.emplace_back(x * spacing, y * spacing);
  }
  return p;
}

void PatchTemplates::reset(int slots, int levels, int points) {
  slots_ = slots;
  levels_ = levels;
  points_ = points;
  const std::size_t n = static_cast<std::size_t>(slots) * levels;
  if (values_.size() < n * points) values_.resize(n * points);
  if (jac_.size() < n * points * 3) jac_.resize(n * points * 3);
  if (hinv_.size() < n * 9) hinv_.resize(n * 9);
  if (valid_.size() < n) valid_.resize(n);
  std::fill(valid_.begin(), valid_.begin() + n, 0);
}

PatchTracker::PatchTracker(const KltConfig& config) : config_(config) {
  pattern_ = makePatchPattern(config.pattern, config.pattern_spacing);
  if (static_cast<int>(pattern_.size()) > kMaxPoints) throw std::invalid_argument("pattern too large");
  for (const auto& o : pattern_) radius_ = std::max(radius_, o.norm());
  if (config_.levels < 1) config_.levels = 1;
}

bool PatchTracker::makeTemplate(const ImagePyramid& pyr, const Eigen::Vector2f& uv,
                                PatchTemplates& out, int slot) const {
  const int n = numPoints();
  const bool se2 = config_.warp == WarpModel::SE2;
  const int levels = std::min(pyr.levels(), out.levels());
  for (int l = 0; l < out.levels(); ++l) out.setValid(slot, l, false);
  std::array<float, kMaxPoints> a;
  std::array<float, kMaxPoints * 3> G;
  for (int l = 0; l < levels; ++l) {
    const cv::Mat& img = pyr.level(l);
    const float* data = img.ptr<float>();
    const int stride = static_cast<int>(img.step1());
    const float s = ImagePyramid::levelScale(l);
    const float cx = uv.x() * s, cy = uv.y() * s;
    // Central differences of the bilinear image need one extra pixel on each side.
    const float xmin = 1.0f, ymin = 1.0f, xmax = img.cols - 2.001f, ymax = img.rows - 2.001f;
    bool inside = true;
    double sum = 0;
    float gsum[3] = {0, 0, 0};
    for (int i = 0; i < n && inside; ++i) {
      const float ox = pattern_[i].x(), oy = pattern_[i].y();
      const float x = cx + ox, y = cy + oy;
      if (!(x >= xmin && y >= ymin && x <= xmax && y <= ymax)) {
        inside = false;
        break;
      }
      a[i] = sampleBilinear(data, stride, x, y);
      const float gx = 0.5f * (sampleBilinear(data, stride, x + 1, y) - sampleBilinear(data, stride, x - 1, y));
      const float gy = 0.5f * (sampleBilinear(data, stride, x, y + 1) - sampleBilinear(data, stride, x, y - 1));
      // d x_i / d(v, theta) at identity = [1 0 -oy; 0 1 ox].
      G[3 * i] = gx;
      G[3 * i + 1] = gy;
      G[3 * i + 2] = -oy * gx + ox * gy;
      sum += a[i];
      for (int k = 0; k < 3; ++k) gsum[k] += G[3 * i + k];
    }
    if (!inside) continue;
    const float mean = static_cast<float>(sum / n);
    float* v = out.values(slot, l);
    float* J = out.jacobian(slot, l);
    const float gbar[3] = {gsum[0] / n, gsum[1] / n, gsum[2] / n};
    if (config_.photometric == PhotometricModel::Affine) {
      double var = 0;
      for (int i = 0; i < n; ++i) var += double(a[i] - mean) * double(a[i] - mean);
      if (var < 1e-6 * n) continue;  // flat patch (counts are >= 1 apart when textured)
      const float inv_norm = static_cast<float>(1.0 / std::sqrt(var));
      float tg[3] = {0, 0, 0};
      for (int i = 0; i < n; ++i) {
        v[i] = (a[i] - mean) * inv_norm;
        for (int k = 0; k < 3; ++k) tg[k] += v[i] * G[3 * i + k];
      }
      // d t_i = (dG_i - dGbar)/s - t_i (sum_j t_j dG_j)/s.
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) J[3 * i + k] = (G[3 * i + k] - gbar[k] - v[i] * tg[k]) * inv_norm;
    } else {
      if (!(mean > 1e-6f)) continue;
      const float inv_mean = 1.0f / mean;
      // t_i = a_i / m:  d t_i = dG_i / m - t_i dGbar / m.
      for (int i = 0; i < n; ++i) {
        v[i] = a[i] * inv_mean;
        for (int k = 0; k < 3; ++k) J[3 * i + k] = (G[3 * i + k] - v[i] * gbar[k]) * inv_mean;
      }
    }
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d j(J[3 * i], J[3 * i + 1], J[3 * i + 2]);
      H.noalias() += j * j.transpose();
    }
    float* hi = out.hessianInverse(slot, l);
    Eigen::Map<Eigen::Matrix<float, 3, 3, Eigen::RowMajor>> Hi(hi);
    Hi.setZero();
    if (se2) {
      // Scale the rotation column by the pattern radius so that the conditioning test compares
      // like units (pixels of motion at the patch rim).
      Eigen::Matrix3d D = Eigen::Vector3d(1, 1, radius_).asDiagonal();
      const Eigen::Matrix3d Hs = D.inverse() * H * D.inverse();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Hs);
      const auto ev = es.eigenvalues();
      if (!(ev(0) > 1e-4 * ev(2)) || !(ev(2) > 0)) continue;
      Hi = H.inverse().cast<float>();
    } else {
      const Eigen::Matrix2d H2 = H.topLeftCorner<2, 2>();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(H2);
      const auto ev = es.eigenvalues();
      if (!(ev(0) > 1e-4 * ev(1)) || !(ev(1) > 0)) continue;
      Hi.topLeftCorner<2, 2>() = H2.inverse().cast<float>();
    }
    out.setValid(slot, l, true);
  }
  return out.valid(slot, 0);
}

TrackResult PatchTracker::track(const ImagePyramid& target, const PatchTemplates& templates, int slot,
                                const Eigen::Vector2f& guess_uv, float guess_angle,
                                int coarsest_level) const {
  TrackResult res;
  const int n = numPoints();
  const bool se2 = config_.warp == WarpModel::SE2;
  const bool affine = config_.photometric == PhotometricModel::Affine;
  const int top = std::max(0, std::min({coarsest_level, target.levels() - 1, templates.levels() - 1}));
  if (!templates.valid(slot, 0)) return res;  // BadTemplate

  float angle = guess_angle;
  float c = std::cos(angle), s = std::sin(angle);
  const float s_top = ImagePyramid::levelScale(top);
  float tx = guess_uv.x() * s_top, ty = guess_uv.y() * s_top;
  float last_step = std::numeric_limits<float>::infinity();
  std::array<float, kMaxPoints> a;

  for (int l = top; l >= 0; --l) {
    if (l < top) {
      tx *= 2.0f;
      ty *= 2.0f;
    }
    if (!templates.valid(slot, l)) continue;
    const cv::Mat& img = target.level(l);
    const float* data = img.ptr<float>();
    const int stride = static_cast<int>(img.step1());
    const float xmax = img.cols - 1.001f, ymax = img.rows - 1.001f;
    const float* tv = templates.values(slot, l);
    const float* J = templates.jacobian(slot, l);
    const float* Hi = templates.hessianInverse(slot, l);
    last_step = std::numeric_limits<float>::infinity();
    const float tol = l == 0 ? config_.step_tolerance : config_.coarse_step_tolerance;
    for (int it = 0; it < config_.max_iterations; ++it) {
      bool inside = true;
      float sum = 0;
      for (int i = 0; i < n; ++i) {
        const float ox = pattern_[i].x(), oy = pattern_[i].y();
        const float x = c * ox - s * oy + tx, y = s * ox + c * oy + ty;
        if (!(x >= 0.f && y >= 0.f && x <= xmax && y <= ymax)) {
          inside = false;
          break;
        }
        a[i] = sampleBilinear(data, stride, x, y);
        sum += a[i];
      }
      if (!inside) {
        if (l == 0) {
          res.status = TrackStatus::OutOfImage;
          res.uv = {tx, ty};
          res.angle = angle;
          return res;
        }
        break;  // a coarse level that does not fit: refine at the finer levels
      }
      const float mean = sum / n;
      float scale;
      float offset;
      if (affine) {
        float var = 0;
        for (int i = 0; i < n; ++i) var += (a[i] - mean) * (a[i] - mean);
        if (!(var > 0.f)) break;
        scale = 1.0f / std::sqrt(var);
        offset = -mean * scale;
      } else {
        if (!(mean > 0.f)) break;
        scale = 1.0f / mean;
        offset = 0.f;
      }
      float b0 = 0, b1 = 0, b2 = 0;
      for (int i = 0; i < n; ++i) {
        const float r = a[i] * scale + offset - tv[i];
        b0 += J[3 * i] * r;
        b1 += J[3 * i + 1] * r;
        b2 += J[3 * i + 2] * r;
      }
      // inc = -H^-1 b ; T <- T * exp(inc)
      const float vx = -(Hi[0] * b0 + Hi[1] * b1 + Hi[2] * b2);
      const float vy = -(Hi[3] * b0 + Hi[4] * b1 + Hi[5] * b2);
      const float w = se2 ? -(Hi[6] * b0 + Hi[7] * b1 + Hi[8] * b2) : 0.f;
      float dx = vx, dy = vy;
      if (se2 && std::abs(w) > 1e-6f) {
        // SE(2) exp: t = V(w) v.
        const float sw = std::sin(w), cw = std::cos(w);
        const float A = sw / w, B = (1.0f - cw) / w;
        dx = A * vx - B * vy;
        dy = B * vx + A * vy;
      }
      tx += c * dx - s * dy;
      ty += s * dx + c * dy;
      if (se2) {
        angle += w;
        c = std::cos(angle);
        s = std::sin(angle);
      }
      ++res.iterations;
      last_step = std::sqrt(vx * vx + vy * vy) + std::abs(w) * radius_;
      if (!std::isfinite(last_step)) {
        res.status = TrackStatus::NotConverged;
        return res;
      }
      if (last_step < tol) break;
    }
  }
  res.uv = {tx, ty};
  res.angle = angle;

  // Final check at level 0: ZNCC of the aligned patch against the template.
  const cv::Mat& img = target.level(0);
  const float* data = img.ptr<float>();
  const int stride = static_cast<int>(img.step1());
  const float xmax = img.cols - 1.001f, ymax = img.rows - 1.001f;
  float sum = 0;
  for (int i = 0; i < n; ++i) {
    const float ox = pattern_[i].x(), oy = pattern_[i].y();
    const float x = c * ox - s * oy + tx, y = s * ox + c * oy + ty;
    if (!(x >= 0.f && y >= 0.f && x <= xmax && y <= ymax)) {
      res.status = TrackStatus::OutOfImage;
      return res;
    }
    a[i] = sampleBilinear(data, stride, x, y);
    sum += a[i];
  }
  const float* tv = templates.values(slot, 0);
  float tmean = 0;
  if (!affine) {
    for (int i = 0; i < n; ++i) tmean += tv[i];
    tmean /= n;
  }
  const float mean = sum / n;
  float saa = 0, stt = 0, sat = 0;
  for (int i = 0; i < n; ++i) {
    const float da = a[i] - mean, dt = tv[i] - tmean;
    saa += da * da;
    stt += dt * dt;
    sat += da * dt;
  }
  res.zncc = (saa > 0 && stt > 0) ? sat / std::sqrt(saa * stt) : 0.f;
  if (!(last_step <= config_.max_final_step)) {
    res.status = TrackStatus::NotConverged;
  } else if (res.zncc < config_.min_zncc) {
    res.status = TrackStatus::LowZncc;
  } else {
    res.status = TrackStatus::Ok;
  }
  return res;
}

}  // namespace tptio

#include "tptio/sim/render.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

namespace tptio::sim {

void parallelFor(int n, int threads, const std::function<void(int)>& fn) {
  if (threads <= 1 || n <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) fn(i);
  };
  std::vector<std::thread> pool;
  const int extra = std::min(threads, n) - 1;
  pool.reserve(extra);
  for (int t = 0; t < extra; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

namespace {
constexpr int kTile = 16;
}

Renderer::Renderer(const Scene* scene, const CameraModel& camera, int threads)
    : scene_(scene), camera_(camera), threads_(std::max(1, threads)), w_(camera.width()), h_(camera.height()) {
  bearing_.assign(static_cast<size_t>(w_) * h_, Vec3f::Zero());
  radius2_.resize(bearing_.size());
  const double cx = 0.5 * (w_ - 1), cy = 0.5 * (h_ - 1);
  const double rmax2 = cx * cx + cy * cy;
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      const auto b = camera_.unproject(Vec2(x, y));
      if (b) bearing_[y * w_ + x] = b->normalized().cast<float>();
      radius2_[y * w_ + x] = static_cast<float>(((x - cx) * (x - cx) + (y - cy) * (y - cy)) / rmax2);
    }
  pixel_angle_ = static_cast<float>(1.0 / std::max(camera_.fx(), camera_.fy()));
  for (int y0 = 0; y0 < h_; y0 += kTile)
    for (int x0 = 0; x0 < w_; x0 += kTile) {
      Tile t;
      t.x0 = x0;
      t.y0 = y0;
      t.x1 = std::min(w_, x0 + kTile);
      t.y1 = std::min(h_, y0 + kTile);
      Vec3f sum = Vec3f::Zero();
      for (int y = t.y0; y < t.y1; ++y)
        for (int x = t.x0; x < t.x1; ++x) sum += bearing_[y * w_ + x];
      t.axis = sum.norm() > 0 ? Vec3f(sum.normalized()) : Vec3f::UnitZ();
      float worst = 0.f;
      for (int y = t.y0; y < t.y1; ++y)
        for (int x = t.x0; x < t.x1; ++x) {
          const Vec3f& b = bearing_[y * w_ + x];
          if (b.squaredNorm() == 0) continue;
          worst = std::max(worst, std::acos(std::clamp(b.dot(t.axis), -1.0f, 1.0f)));
        }
      t.half_angle = worst + 2.0f * pixel_angle_;
      t.cos_half_angle = std::cos(t.half_angle);
      tiles_.push_back(t);
    }
  tile_prims_.resize(tiles_.size());
}

void Renderer::cull(const SE3& T_w_c) {
  const auto& prims = scene_->prims;
  const Mat3f R_c_w = T_w_c.R().transpose().cast<float>();
  const Vec3f o = T_w_c.t.cast<float>();
  origin_local_.resize(prims.size());
  near_.resize(prims.size());
  order_.resize(prims.size());
  for (auto& l : tile_prims_) l.clear();
  for (size_t i = 0; i < prims.size(); ++i) {
    const Primitive& p = prims[i];
    origin_local_[i] = p.rotated ? Vec3f(p.R_w_l.transpose() * (o - p.center)) : Vec3f(o - p.center);
    // No ray can hit the primitive before its bounding sphere.
    near_[i] = std::isfinite(p.bound_radius) ? std::max(0.0f, (p.center - o).norm() - p.bound_radius) : 0.0f;
    order_[i] = static_cast<std::uint16_t>(i);
  }
  // Nearest first: a pixel stops testing once the next primitive starts beyond its closest hit.
  std::stable_sort(order_.begin(), order_.end(), [&](std::uint16_t a, std::uint16_t b) { return near_[a] < near_[b]; });
  for (std::uint16_t i : order_) {
    const Primitive& p = prims[i];
    const Vec3f c = R_c_w * (p.center - o);
    const float dist = c.norm();
    if (!std::isfinite(p.bound_radius) || dist <= p.bound_radius * 1.001f + 1e-3f) {
      for (auto& l : tile_prims_) l.push_back(i);
      continue;
    }
    const Vec3f dir = c / dist;
    const float beta = std::asin(p.bound_radius / dist);
    for (size_t k = 0; k < tiles_.size(); ++k) {
      const float lim = tiles_[k].half_angle + beta;
      if (lim >= 3.14159f || dir.dot(tiles_[k].axis) >= std::cos(lim)) tile_prims_[k].push_back(i);
    }
  }
}

template <typename PixelFn>
void Renderer::forEachTile(PixelFn&& fn) {
  parallelFor(static_cast<int>(tiles_.size()), threads_, [&](int k) {
    const Tile& t = tiles_[k];
    const auto& list = tile_prims_[k];
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x) fn(x, y, list);
  });
}

void Renderer::render(const SE3& T_w_c, const SE3* T_w_c_lag, const RenderOptions& opt, RenderBuffers* out) {
  cull(T_w_c);
  const size_t n = bearing_.size();
  out->width = w_;
  out->height = h_;
  out->temperature.resize(n);
  out->depth.resize(n);
  out->flow.resize(T_w_c_lag ? 2 * n : 0);
  // Bound of the image motion between now and the lag pose: rotation angle and baseline.
  float lag_rot_px = 0.f, lag_baseline = 0.f;
  if (T_w_c_lag) {
    const SE3 d = T_w_c.inverse() * *T_w_c_lag;
    lag_rot_px = static_cast<float>(so3::log(d.q).norm() / pixel_angle_) * 1.2f;
    lag_baseline = static_cast<float>(d.t.norm() / pixel_angle_) * 1.2f;
  }
  out->visible.resize(opt.visible ? n : 0);
  const Mat3f R_w_c = T_w_c.R().cast<float>();
  const Vec3f o = T_w_c.t.cast<float>();
  SE3 T_cl_w;
  if (T_w_c_lag) T_cl_w = T_w_c_lag->inverse();
  const Mat3f R_cl_w = T_cl_w.R().cast<float>();
  const Vec3f t_cl_w = T_cl_w.t.cast<float>();
  const Scene& scene = *scene_;
  const float plume_t = static_cast<float>(opt.time_s * 0.05);
  // Smoke between the camera and a surface at `range` (m) along the ray of pixel (x, y).
  auto smoke = [&](float T, float range, float x, float y, float* visible) {
    if (!(opt.smoke_extinction_per_m > 0 || opt.visible_extinction_per_m > 0)) return T;
    const float plume = 1.0f + opt.smoke_plume_amp * valueNoise(x / 160.0f + plume_t, y / 160.0f - 0.6f * plume_t, 0x5a0e);
    if (opt.smoke_extinction_per_m > 0) {
      const float tau = std::exp(-opt.smoke_extinction_per_m * plume * range);
      T = tau * T + (1.0f - tau) * opt.smoke_K;
    }
    if (visible && opt.visible_extinction_per_m > 0) {
      const float tau = std::exp(-opt.visible_extinction_per_m * plume * range);
      // Back-scattered headlamp light: smoke glows grey in front of the camera.
      *visible = tau * *visible + (1.0f - tau) * 0.35f * opt.headlamp;
    }
    return T;
  };
  auto trace = [&](const Vec3f& d, const std::vector<std::uint16_t>& list, Hit* hit) {
    const Vec3f inv_d = d.cwiseInverse();
    for (std::uint16_t pi : list) {
      if (near_[pi] >= hit->t) break;
      scene.intersectPrimitive(pi, origin_local_[pi], d, inv_d, hit);
    }
    if (hit->prim < 0) return false;
    hit->p_w = o + hit->t * d;
    scene.finishHit(d, hit);
    return true;
  };
  surface_.resize(n);
  forEachTile([&](int x, int y, const std::vector<std::uint16_t>& list) {
    const size_t i = static_cast<size_t>(y) * w_ + x;
    const Vec3f& b = bearing_[i];
    if (T_w_c_lag) out->flow[2 * i] = out->flow[2 * i + 1] = 0.0f;
    if (b.squaredNorm() == 0) {
      out->temperature[i] = opt.housing_K;
      out->depth[i] = 0;
      surface_[i] = -2;
      if (opt.visible) out->visible[i] = 0;
      return;
    }
    Hit hit;
    float T = scene.ambient_K, depth = 0.f;
    float range = 1e3f;
    surface_[i] = -1;
    if (trace(R_w_c * b, list, &hit)) {
      surface_[i] = hit.prim * 8 + hit.face;
      const float fp = hit.t * pixel_angle_ / std::max(hit.cos_incidence, 0.15f);
      T = scene.temperature(hit, fp);
      depth = hit.t * b.z();
      range = hit.t;
      if (T_w_c_lag) {
        // Only where the smear can reach 0.2 px (the lag gather ignores less).
        if (lag_rot_px + lag_baseline / std::max(depth, 0.05f) > 0.2f) {
          const Vec3f pl = R_cl_w * hit.p_w + t_cl_w;
          Vec2 uv;
          if (camera_.project(pl.cast<double>(), &uv)) {
            out->flow[2 * i] = static_cast<float>(uv.x() - x);
            out->flow[2 * i + 1] = static_cast<float>(uv.y() - y);
          }
        }
      }
      if (opt.visible) {
        const float a = scene.albedo(hit, fp);
        const float lit = opt.headlamp * hit.cos_incidence / (1.0f + 0.08f * hit.t * hit.t) + opt.ambient_light;
        out->visible[i] = a * lit;
      }
    }
    out->temperature[i] = smoke(T, range, x, y, opt.visible ? &out->visible[i] : nullptr);
    out->depth[i] = depth;
  });
  // Anti-aliasing of geometric edges: a pixel whose surface (primitive and face) differs from a
  // 4-neighbor's sees an occlusion boundary or a crease; point-sampling it would pin the edge
  // to the pixel grid (its image position would move in whole pixels). Such pixels average 4
  // rotated-grid sub-rays (a box filter over the pixel) -- typically a few % of the image.
  // Sub-ray bearings are interpolated between the precomputed pixel rays (the distortion is
  // smooth at that scale). Depth and lag flow stay those of the pixel center.
  static constexpr float kSub[4][2] = {{-0.125f, -0.375f}, {0.375f, -0.125f}, {0.125f, 0.375f}, {-0.375f, 0.125f}};
  const int w = w_, h = h_;
  auto edge = [&](int x, int y) {
    const std::int32_t s0 = surface_[static_cast<size_t>(y) * w + x];
    if (s0 == -2) return false;
    const std::int32_t nb[4] = {x > 0 ? surface_[static_cast<size_t>(y) * w + x - 1] : s0,
                                x + 1 < w ? surface_[static_cast<size_t>(y) * w + x + 1] : s0,
                                y > 0 ? surface_[static_cast<size_t>(y - 1) * w + x] : s0,
                                y + 1 < h ? surface_[static_cast<size_t>(y + 1) * w + x] : s0};
    for (std::int32_t v : nb)
      if (v != s0 && v != -2) return true;
    return false;
  };
  forEachTile([&](int x, int y, const std::vector<std::uint16_t>& list) {
    if (!edge(x, y)) return;
    float sum = 0.f;
    for (const auto& sub : kSub) {
      // Bilinear interpolation of the 4 pixel rays around the sub-pixel position.
      const float fx = x + sub[0], fy = y + sub[1];
      const int x0 = std::clamp(static_cast<int>(std::floor(fx)), 0, w - 2);
      const int y0 = std::clamp(static_cast<int>(std::floor(fy)), 0, h - 2);
      const float ax = fx - x0, ay = fy - y0;
      const size_t i00 = static_cast<size_t>(y0) * w + x0;
      const Vec3f& b00 = bearing_[i00];
      const Vec3f& b10 = bearing_[i00 + 1];
      const Vec3f& b01 = bearing_[i00 + w];
      const Vec3f& b11 = bearing_[i00 + w + 1];
      Vec3f b = (1 - ay) * ((1 - ax) * b00 + ax * b10) + ay * ((1 - ax) * b01 + ax * b11);
      if (b00.squaredNorm() == 0 || b10.squaredNorm() == 0 || b01.squaredNorm() == 0 || b11.squaredNorm() == 0)
        b = bearing_[static_cast<size_t>(y) * w + x];
      b.normalize();
      Hit hit;
      float T = scene.ambient_K, range = 1e3f;
      if (trace(R_w_c * b, list, &hit)) {
        T = scene.temperature(hit, hit.t * pixel_angle_ / std::max(hit.cos_incidence, 0.15f));
        range = hit.t;
      }
      sum += smoke(T, range, fx, fy, nullptr);
    }
    out->temperature[static_cast<size_t>(y) * w + x] = 0.25f * sum;  // the pass reads only surface_
  });
  for (size_t i = 0; i < n; ++i)
    out->temperature[i] = opt.housing_K + (out->temperature[i] - opt.housing_K) * (1.0f - opt.vignetting * radius2_[i]);
}

void Renderer::renderDepth(const SE3& T_w_c, std::vector<float>* depth) {
  cull(T_w_c);
  depth->assign(bearing_.size(), 0.0f);
  const Mat3f R_w_c = T_w_c.R().cast<float>();
  const Scene& scene = *scene_;
  forEachTile([&](int x, int y, const std::vector<std::uint16_t>& list) {
    const size_t i = static_cast<size_t>(y) * w_ + x;
    const Vec3f& b = bearing_[i];
    if (b.squaredNorm() == 0) return;
    const Vec3f d = R_w_c * b;
    const Vec3f inv_d = d.cwiseInverse();
    Hit hit;
    for (std::uint16_t pi : list) {
      if (near_[pi] >= hit.t) break;
      scene.intersectPrimitive(pi, origin_local_[pi], d, inv_d, &hit);
    }
    if (hit.prim >= 0) (*depth)[i] = hit.t * b.z();
  });
}

std::optional<Vec3> Renderer::raycast(const SE3& T_w_c, const Vec2& uv) const {
  const auto b = camera_.unproject(uv);
  if (!b) return std::nullopt;
  const Vec3f d = (T_w_c.R() * b->normalized()).cast<float>();
  Hit hit;
  if (!scene_->intersect(T_w_c.t.cast<float>(), d, &hit)) return std::nullopt;
  // Refine in double: t from the float hit, position recomputed from the double ray.
  return T_w_c.t + static_cast<double>(hit.t) * (T_w_c.R() * b->normalized());
}

}  // namespace tptio::sim

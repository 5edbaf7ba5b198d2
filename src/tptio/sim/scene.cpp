#include "tptio/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tptio/core/error.h"
#include "tptio/sim/rng.h"

namespace tptio::sim {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kEps = 1e-4f;
constexpr float kTwoPi = 6.28318530718f;

inline std::uint32_t hash32(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  // lowbias32 on a combination of the lattice coordinates (fast; quality is ample for texture).
  std::uint32_t h = static_cast<std::uint32_t>(x) * 0x8da6b343u ^ static_cast<std::uint32_t>(y) * 0xd8163841u ^ seed;
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}
inline float fade(float t) { return t * t * (3.0f - 2.0f * t); }
inline float clamp01(float x) { return x < 0.f ? 0.f : (x > 1.f ? 1.f : x); }
/// Weight of a texture component of this wavelength: 1 when it spans >= 4 pixels, 0 at <= 2.
inline float lod(float wavelength, float footprint) { return clamp01(0.5f * wavelength / footprint - 1.0f); }
/// Approximately standard normal from a 32-bit hash (sum of two uniforms, scaled: std 1).
inline float hashNormal(std::uint32_t h) {
  const float a = static_cast<float>(h & 0xffffu) * (1.0f / 65536.0f);
  const float b = static_cast<float>(h >> 16) * (1.0f / 65536.0f);
  return (a + b - 1.0f) * 2.449f;
}
inline float boxWeight(float x, float lo, float hi, float soft) {
  return clamp01((x - lo) / soft + 0.5f) * clamp01((hi - x) / soft + 0.5f);
}
}  // namespace

namespace {
/// 256 x 256 lattice of uniform values in [-1, 1], shared by all noise: a seed selects an offset
/// into it (the period, 256 lattice cells, is far beyond any visible repetition).
struct NoiseLattice {
  float v[256 * 256];
  NoiseLattice() {
    for (int i = 0; i < 256 * 256; ++i) v[i] = static_cast<float>(mix64(0x1a771ce0ULL + i) >> 40) * (2.0f / 16777216.0f) - 1.0f;
  }
};
const NoiseLattice& lattice256() {
  static const NoiseLattice l;
  return l;
}
}  // namespace

namespace {
inline __attribute__((always_inline)) float noiseAt(const float* L, float x, float y, std::uint64_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const std::uint32_t s = static_cast<std::uint32_t>(seed * 0x9e3779b1u);
  const std::uint32_t ix = static_cast<std::uint32_t>(static_cast<std::int32_t>(fx)) + (s & 255u);
  const std::uint32_t iy = static_cast<std::uint32_t>(static_cast<std::int32_t>(fy)) + ((s >> 8) & 255u);
  const float tx = fade(x - fx), ty = fade(y - fy);
  const std::uint32_t x0 = ix & 255u, x1 = (ix + 1) & 255u, y0 = (iy & 255u) << 8, y1 = ((iy + 1) & 255u) << 8;
  const float a = L[y0 | x0], b = L[y0 | x1], c = L[y1 | x0], d = L[y1 | x1];
  const float ab = a + (b - a) * tx, cd = c + (d - c) * tx;
  return ab + (cd - ab) * ty;
}
}  // namespace

float valueNoise(float x, float y, std::uint64_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const std::uint32_t s = static_cast<std::uint32_t>(seed * 0x9e3779b1u);
  const std::uint32_t ix = static_cast<std::uint32_t>(static_cast<std::int32_t>(fx)) + (s & 255u);
  const std::uint32_t iy = static_cast<std::uint32_t>(static_cast<std::int32_t>(fy)) + ((s >> 8) & 255u);
  const float tx = fade(x - fx), ty = fade(y - fy);
  const float* L = lattice256().v;
  const std::uint32_t x0 = ix & 255u, x1 = (ix + 1) & 255u, y0 = (iy & 255u) << 8, y1 = ((iy + 1) & 255u) << 8;
  const float a = L[y0 | x0], b = L[y0 | x1], c = L[y1 | x0], d = L[y1 | x1];
  const float ab = a + (b - a) * tx, cd = c + (d - c) * tx;
  return ab + (cd - ab) * ty;
}

float Texture::sample(float u, float v, float footprint_px) const {
  int l = 0;
  float fp = footprint_px;
  while (fp > 1.5f && l + 1 < static_cast<int>(levels.size())) {
    fp *= 0.5f;
    u *= 0.5f;
    v *= 0.5f;
    ++l;
  }
  const int w = widths[l], h = heights[l];
  const float fu = std::floor(u), fv = std::floor(v);
  const float tu = u - fu, tv = v - fv;
  auto wrap = [](long a, int n) { a %= n; return static_cast<int>(a < 0 ? a + n : a); };
  const int x0 = wrap(static_cast<long>(fu), w), x1 = wrap(static_cast<long>(fu) + 1, w);
  const int y0 = wrap(static_cast<long>(fv), h), y1 = wrap(static_cast<long>(fv) + 1, h);
  const std::vector<float>& im = levels[l];
  const float a = im[y0 * w + x0], b = im[y0 * w + x1], c = im[y1 * w + x0], d = im[y1 * w + x1];
  return (a + (b - a) * tu) * (1 - tv) + (c + (d - c) * tu) * tv;
}

std::vector<Texture> loadThermalTextures(const std::string& dir, int max_images) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw InputError(where(dir, 0, "texture folder does not exist"));
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".tif" || ext == ".tiff" || ext == ".png") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  std::vector<Texture> out;
  // Spread the picks over the folder (consecutive frames of a drive look alike).
  const size_t step = std::max<size_t>(1, files.size() / std::max(1, max_images));
  for (size_t i = 0; i < files.size() && static_cast<int>(out.size()) < max_images; i += step) {
    cv::Mat im = cv::imread(files[i], cv::IMREAD_UNCHANGED);
    if (im.empty() || im.channels() != 1) continue;
    cv::Mat f;
    im.convertTo(f, CV_32F);
    // Robust normalization: median and the 16..84 percentile half-range.
    std::vector<float> vals(f.begin<float>(), f.end<float>());
    std::nth_element(vals.begin(), vals.begin() + vals.size() / 2, vals.end());
    const float med = vals[vals.size() / 2];
    std::nth_element(vals.begin(), vals.begin() + vals.size() * 16 / 100, vals.end());
    const float p16 = vals[vals.size() * 16 / 100];
    std::nth_element(vals.begin(), vals.begin() + vals.size() * 84 / 100, vals.end());
    const float p84 = vals[vals.size() * 84 / 100];
    const float scale = std::max(1e-3f, 0.5f * (p84 - p16));
    f = (f - med) / scale;
    cv::min(f, 4.0, f);
    cv::max(f, -4.0, f);
    Texture t;
    while (true) {
      t.levels.emplace_back(f.begin<float>(), f.end<float>());
      t.widths.push_back(f.cols);
      t.heights.push_back(f.rows);
      if (f.cols < 8 || f.rows < 8) break;
      cv::Mat g;
      cv::pyrDown(f, g);
      f = g;
    }
    out.push_back(std::move(t));
  }
  if (out.empty()) throw InputError(where(dir, 0, "no readable single-channel .tif/.tiff/.png images"));
  return out;
}

// ---------------------------------------------------------------------------------------------
int Scene::addMaterial(const Material& m) {
  materials.push_back(m);
  if (materials.back().seed == 0) materials.back().seed = 0x5eed0000ULL + materials.size() * 7919ULL;
  return static_cast<int>(materials.size()) - 1;
}

int Scene::addRoom(const Vec3f& lo, const Vec3f& hi, const int material[6], const std::string& n) {
  Primitive p;
  p.shape = Shape::Room;
  p.center = 0.5f * (lo + hi);
  p.half = 0.5f * (hi - lo);
  for (int i = 0; i < 6; ++i) p.material[i] = material[i];
  p.bound_radius = kInf;
  p.name = n;
  prims.push_back(p);
  return static_cast<int>(prims.size()) - 1;
}

int Scene::addBox(const Vec3f& lo, const Vec3f& hi, int material, const std::string& n) {
  Primitive p;
  p.shape = Shape::Box;
  p.center = 0.5f * (lo + hi);
  p.half = 0.5f * (hi - lo);
  for (int i = 0; i < 6; ++i) p.material[i] = material;
  p.bound_radius = p.half.norm();
  p.name = n;
  prims.push_back(p);
  return static_cast<int>(prims.size()) - 1;
}

int Scene::addBoxRotated(const Vec3f& center, const Vec3f& half, float yaw, int material, const std::string& n) {
  const int i = addBox(center - half, center + half, material, n);
  prims[i].R_w_l = Eigen::AngleAxisf(yaw, Vec3f::UnitZ()).toRotationMatrix();
  prims[i].rotated = true;
  return i;
}

namespace {
Mat3f axisFrame(int axis) {
  // Local z along the world axis; a right-handed frame.
  Mat3f R = Mat3f::Identity();
  if (axis == 0) R << 0, 0, 1, 1, 0, 0, 0, 1, 0;  // columns: local x = world y, y = z, z = x
  if (axis == 1) R << 0, 1, 0, 0, 0, 1, 1, 0, 0;  // local x = world z, y = x, z = y
  return R;
}
}  // namespace

int Scene::addCylinder(const Vec3f& center, int axis, float radius, float half_length, int side,
                       int cap, const std::string& n) {
  Primitive p;
  p.shape = Shape::Cylinder;
  p.center = center;
  p.R_w_l = axisFrame(axis);
  p.rotated = axis != 2;
  p.half = Vec3f(radius, radius, half_length);
  for (int i = 0; i < 6; ++i) p.material[i] = cap;
  p.material[0] = side;
  p.bound_radius = std::sqrt(radius * radius + half_length * half_length);
  p.name = n;
  prims.push_back(p);
  return static_cast<int>(prims.size()) - 1;
}

int Scene::addTube(const Vec3f& center, int axis, float radius, float half_length, int material,
                   const std::string& n) {
  const int i = addCylinder(center, axis, radius, half_length, material, material, n);
  prims[i].shape = Shape::Tube;
  return i;
}

int Scene::addSphere(const Vec3f& center, float radius, int material, const std::string& n) {
  Primitive p;
  p.shape = Shape::Sphere;
  p.center = center;
  p.half = Vec3f(radius, radius, radius);
  for (int i = 0; i < 6; ++i) p.material[i] = material;
  p.bound_radius = radius;
  p.name = n;
  prims.push_back(p);
  return static_cast<int>(prims.size()) - 1;
}

int Scene::addRing(const Vec3f& center, int axis, float r_in, float r_out, float half_width, int material,
                   const std::string& n) {
  const int i = addCylinder(center, axis, r_in, half_width, material, material, n);
  prims[i].shape = Shape::Ring;
  prims[i].half = Vec3f(r_in, r_out, half_width);
  prims[i].bound_radius = std::sqrt(r_out * r_out + half_width * half_width);
  return i;
}

void Scene::reseed(std::uint64_t seed) {
  for (size_t i = 0; i < materials.size(); ++i) materials[i].seed = hash64(seed, kStreamTexture, materials[i].seed, i);
  prepare();
}

void Scene::prepare() {
  for (Material& m : materials) {
    std::stable_sort(m.decals.begin(), m.decals.end(), [](const Decal& a, const Decal& b) { return a.u0 < b.u0; });
    m.decal_max_width_m = 0;
    m.decal_max_soft_m = 0;
    for (const Decal& d : m.decals) {
      m.decal_max_width_m = std::max(m.decal_max_width_m, d.u1 - d.u0);
      m.decal_max_soft_m = std::max(m.decal_max_soft_m, d.soft_m);
    }
  }
}

// ---------------------------------------------------------------------------------------------
bool Scene::intersectPrimitive(int idx, const Vec3f& o, const Vec3f& d_world, const Vec3f& inv_world, Hit* hit) const {
  // Only t, prim, face and the local point are set here; surface coordinates are computed once
  // for the final hit (finishHit), not for every candidate.
  const Primitive& p = prims[idx];
  const Vec3f d = p.rotated ? Vec3f(p.R_w_l.transpose() * d_world) : d_world;
  const Vec3f inv_d = p.rotated ? Vec3f(d.cwiseInverse()) : inv_world;
  const Vec3f& h = p.half;
  switch (p.shape) {
    case Shape::Room: {
      float best = kInf;
      int axis = 0;
      for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.f) continue;
        const float t = ((d[a] > 0 ? h[a] : -h[a]) - o[a]) * inv_d[a];
        if (t < best) {
          best = t;
          axis = a;
        }
      }
      if (!(best > kEps && best < hit->t)) return false;
      hit->t = best;
      hit->prim = idx;
      hit->face = 2 * axis + (d[axis] > 0 ? 1 : 0);
      hit->q = o + best * d;
      return true;
    }
    case Shape::Box: {
      float tn = -kInf, tf = kInf;
      int axis = 0;
      for (int a = 0; a < 3; ++a) {
        const float inv = inv_d[a];
        float t1 = (-h[a] - o[a]) * inv, t2 = (h[a] - o[a]) * inv;
        if (t1 > t2) std::swap(t1, t2);
        if (t1 > tn) {
          tn = t1;
          axis = a;
        }
        tf = std::min(tf, t2);
      }
      if (!(tn <= tf && tn > kEps && tn < hit->t)) return false;
      hit->t = tn;
      hit->prim = idx;
      hit->face = 2 * axis + (d[axis] > 0 ? 0 : 1);
      hit->q = o + tn * d;
      return true;
    }
    case Shape::Cylinder:
    case Shape::Tube:
    case Shape::Ring: {
      const float r = h.x();
      const float L = h.z();
      const float a = d.x() * d.x() + d.y() * d.y();
      const float b = o.x() * d.x() + o.y() * d.y();
      const float c = o.x() * o.x() + o.y() * o.y() - r * r;
      float best = hit->t;
      int face = -1;  // 0 side, 4/5 caps
      if (a > 1e-12f) {
        const float disc = b * b - a * c;
        if (disc >= 0) {
          const float sq = std::sqrt(disc);
          const float roots[2] = {(-b - sq) / a, (-b + sq) / a};
          for (int k = 0; k < 2; ++k) {
            const float t = roots[k];
            if (p.shape == Shape::Cylinder && k == 1) break;  // solid: entry root only
            if (t > kEps && t < best && std::abs(o.z() + t * d.z()) <= L) {
              best = t;
              face = 0;
              break;
            }
          }
        }
      }
      if (p.shape != Shape::Tube && std::abs(d.z()) > 1e-12f) {
        const float r_out = p.shape == Shape::Ring ? h.y() : r;
        const float r_min = p.shape == Shape::Ring ? r : 0.0f;
        for (int s = 0; s < 2; ++s) {
          const float zc = s ? L : -L;
          const float t = (zc - o.z()) / d.z();
          if (!(t > kEps && t < best)) continue;
          const float x = o.x() + t * d.x(), y = o.y() + t * d.y();
          const float rho2 = x * x + y * y;
          if (rho2 <= r_out * r_out && rho2 >= r_min * r_min) {
            best = t;
            face = 4 + s;
          }
        }
      }
      if (face < 0) return false;
      hit->t = best;
      hit->prim = idx;
      hit->face = face;
      hit->q = o + best * d;
      return true;
    }
    case Shape::Sphere: {
      const float r = h.x();
      const float b = o.dot(d);
      const float c = o.squaredNorm() - r * r;
      const float disc = b * b - c;
      if (disc < 0) return false;
      const float t = -b - std::sqrt(disc);
      if (!(t > kEps && t < hit->t)) return false;
      hit->t = t;
      hit->prim = idx;
      hit->face = 0;
      hit->q = o + t * d;
      return true;
    }
  }
  return false;
}

void Scene::finishHit(const Vec3f& d_world, Hit* hit) const {
  const Primitive& p = prims[hit->prim];
  const Vec3f d = p.rotated ? Vec3f(p.R_w_l.transpose() * d_world) : d_world;
  const Vec3f& q = hit->q;
  const Vec3f& h = p.half;
  hit->material = p.material[hit->face];
  switch (p.shape) {
    case Shape::Room:
    case Shape::Box: {
      const int axis = hit->face / 2;
      const Vec3f w = p.rotated ? q : Vec3f(q + p.center);  // world-aligned coordinates on faces
      hit->u = axis == 0 ? w.y() : w.x();
      hit->v = axis == 2 ? w.y() : w.z();
      hit->cos_incidence = std::abs(d[axis]);
      return;
    }
    case Shape::Cylinder:
    case Shape::Tube:
    case Shape::Ring: {
      const float r = h.x();
      if (hit->face == 0) {
        hit->u = std::atan2(q.y(), q.x()) * r;
        hit->v = q.z();
        hit->cos_incidence = std::abs(q.x() * d.x() + q.y() * d.y()) / r;
      } else {
        hit->u = q.x();
        hit->v = q.y();
        hit->cos_incidence = std::abs(d.z());
      }
      return;
    }
    case Shape::Sphere: {
      const float r = h.x();
      hit->u = std::atan2(q.y(), q.x()) * r;
      hit->v = std::asin(std::clamp(q.z() / r, -1.0f, 1.0f)) * r;
      hit->cos_incidence = std::abs(q.dot(d)) / r;
      return;
    }
  }
}

bool Scene::intersect(const Vec3f& o, const Vec3f& d, Hit* hit, float t_max) const {
  hit->t = t_max;
  hit->prim = -1;
  for (int i = 0; i < static_cast<int>(prims.size()); ++i) {
    const Primitive& p = prims[i];
    const Vec3f ol = p.rotated ? Vec3f(p.R_w_l.transpose() * (o - p.center)) : Vec3f(o - p.center);
    intersectPrimitive(i, ol, d, d.cwiseInverse(), hit);
  }
  if (hit->prim < 0) return false;
  hit->p_w = o + hit->t * d;
  finishHit(d, hit);
  return true;
}

namespace {
/// Edge weights of a coordinate x (in cell units) whose footprint is `soft` cells wide: a point
/// within soft/2 of a cell boundary blends the two cells linearly (a box filter over the pixel
/// footprint), so panel edges move continuously with sub-pixel motion instead of snapping to the
/// pixel grid (a point-sampled step aliases: its image position is quantized to whole pixels).
struct CellBlend {
  float cell;      ///< floor(x)
  int neighbor;    ///< -1, 0 (none) or +1
  float weight;    ///< of the neighbor cell, 0..0.5
};
inline CellBlend cellBlend(float x, float soft) {
  const float c = std::floor(x), f = x - c, h = 0.5f * soft;
  if (h > 0.f && f < h) return {c, -1, 0.5f * (1.0f - f / h)};
  if (h > 0.f && f > 1.0f - h) return {c, +1, 0.5f * (1.0f - (1.0f - f) / h)};
  return {c, 0, 0.f};
}
}  // namespace

float Scene::panelValue(const Material& m, float u, float v, float fp) const {
  const std::uint32_t seed = static_cast<std::uint32_t>(m.seed * 31 + 7);
  const CellBlend bv = cellBlend(v / m.patch_v_m, std::min(1.0f, fp / m.patch_v_m));
  auto row = [&](float cv) {
    const float shift = (m.patch_stagger && (static_cast<long>(cv) & 1)) ? 0.5f : 0.0f;
    const CellBlend bu = cellBlend(u / m.patch_u_m + shift, std::min(1.0f, fp / m.patch_u_m));
    auto cell = [&](float cu) {
      return hashNormal(hash32(static_cast<std::int32_t>(cu), static_cast<std::int32_t>(cv), seed));
    };
    const float own = cell(bu.cell);
    return bu.neighbor == 0 ? own : (1.0f - bu.weight) * own + bu.weight * cell(bu.cell + bu.neighbor);
  };
  const float own = row(bv.cell);
  return bv.neighbor == 0 ? own : (1.0f - bv.weight) * own + bv.weight * row(bv.cell + bv.neighbor);
}

float Scene::temperature(const Hit& hit, float fp) const {
  const Material& m = materials[hit.material];
  const float u = hit.u, v = hit.v;
  const float* L = lattice256().v;
  float T = m.base_K + m.grad_z_K_per_m * hit.p_w.z() + m.grad_u_K_per_m * u;
  if (m.low_amp_K > 0) {
    const float s = 1.0f / m.low_scale_m;
    T += m.low_amp_K * 1.6f *
         (0.7f * noiseAt(L, u * s, v * s, m.seed) +
          0.3f * lod(m.low_scale_m / 2.7f, fp) * noiseAt(L, u * s * 2.7f, v * s * 2.7f, m.seed + 1));
  }
  if (m.patch_amp_K > 0) {
    const float w = lod(std::min(m.patch_u_m, m.patch_v_m), fp);
    if (w > 0) T += w * m.patch_amp_K * panelValue(m, u, v, fp);
  }
  if (m.fine_amp_K > 0) {
    const float s = 1.0f / m.fine_scale_m;
    const float w1 = lod(m.fine_scale_m, fp);
    if (w1 > 0) {
      T += m.fine_amp_K * 1.6f *
           (0.65f * w1 * noiseAt(L, u * s, v * s, m.seed + 2) +
            0.35f * lod(m.fine_scale_m / 2.3f, fp) * noiseAt(L, u * s * 2.3f + 17.1f, v * s * 2.3f, m.seed + 3));
    }
  }
  if (m.stripe_amp_K > 0) T += m.stripe_amp_K * lod(m.stripe_period_m, fp) * std::sin(kTwoPi * u / m.stripe_period_m);
  if (m.texture >= 0 && m.texture < static_cast<int>(textures.size()))
    T += m.texture_amp_K *
         textures[m.texture].sample(u / m.texture_m_per_px, -v / m.texture_m_per_px, fp / m.texture_m_per_px);
  if (!m.decals.empty()) {
    // Decals are sorted by u0 (Scene::prepare): visit only those that can reach u.
    const float reach = std::max(m.decal_max_soft_m, fp);
    auto it = std::upper_bound(m.decals.begin(), m.decals.end(), u + reach,
                               [](float x, const Decal& d) { return x < d.u0; });
    while (it != m.decals.begin()) {
      const Decal& d = *--it;
      if (d.u0 < u - m.decal_max_width_m - reach) break;
      const float soft = std::max(d.soft_m, fp);
      if (u < d.u0 - soft || u > d.u1 + soft || v < d.v0 - soft || v > d.v1 + soft) continue;
      T += d.delta_K * boxWeight(u, d.u0, d.u1, soft) * boxWeight(v, d.v0, d.v1, soft);
    }
  }
  const float g = 1.0f - hit.cos_incidence;
  const float g2 = g * g;
  const float e = m.emissivity * (1.0f - g2 * g2 * g);
  return e * T + (1.0f - e) * ambient_K;
}

float Scene::albedo(const Hit& hit, float fp) const {
  const Material& m = materials[hit.material];
  const float s = 1.0f / std::max(0.02f, m.fine_scale_m * 4.0f);
  float a = m.albedo + m.albedo_var * 0.8f * valueNoise(hit.u * s, hit.v * s, m.seed + 9) * lod(1.0f / s, fp);
  for (const Decal& d : m.decals)
    if (hit.u > d.u0 && hit.u < d.u1 && hit.v > d.v0 && hit.v < d.v1) a *= d.delta_K > 0 ? 0.7f : 1.3f;
  return clamp01(a);
}

float Scene::distance(const Vec3f& pw) const {
  float best = kInf;
  for (const Primitive& p : prims) {
    const Vec3f q = p.rotated ? Vec3f(p.R_w_l.transpose() * (pw - p.center)) : Vec3f(pw - p.center);
    const Vec3f& h = p.half;
    float dist = kInf;
    switch (p.shape) {
      case Shape::Room:
        dist = std::min({h.x() - std::abs(q.x()), h.y() - std::abs(q.y()), h.z() - std::abs(q.z())});
        break;
      case Shape::Box: {
        const Vec3f e = q.cwiseAbs() - h;
        dist = e.cwiseMax(0.f).norm() + std::min(e.maxCoeff(), 0.0f);
        break;
      }
      case Shape::Cylinder: {
        const float dr = std::hypot(q.x(), q.y()) - h.x(), dz = std::abs(q.z()) - h.z();
        dist = std::hypot(std::max(dr, 0.f), std::max(dz, 0.f)) + std::min(std::max(dr, dz), 0.f);
        break;
      }
      case Shape::Tube: {
        const float dr = std::abs(std::hypot(q.x(), q.y()) - h.x()), dz = std::abs(q.z()) - h.z();
        dist = dz <= 0 ? dr : std::hypot(dr, dz);
        break;
      }
      case Shape::Sphere: dist = q.norm() - h.x(); break;
      case Shape::Ring: {
        const float rho = std::hypot(q.x(), q.y());
        const float cr = 0.5f * (h.x() + h.y()), hr = 0.5f * (h.y() - h.x());
        const float ex = std::abs(rho - cr) - hr, ez = std::abs(q.z()) - h.z();
        dist = std::hypot(std::max(ex, 0.f), std::max(ez, 0.f)) + std::min(std::max(ex, ez), 0.f);
        break;
      }
    }
    best = std::min(best, dist);
  }
  return best;
}

float Scene::smokeDensity(const Vec3f& c) const {
  float d = smoke.uniform;
  if (smoke.x1 != smoke.x0) d += clamp01((c.x() - smoke.x0) / (smoke.x1 - smoke.x0));
  return clamp01(d);
}

}  // namespace tptio::sim

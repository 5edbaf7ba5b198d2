#pragma once
// Ray-cast renderer: for a camera pose it produces per-pixel apparent temperature (K, after smoke
// and vignetting), z-depth, the image motion needed for the microbolometer's lag, and optionally
// a visible-light radiance. Rays through every pixel center (of the distorted image) are computed
// once from the camera model; per frame, primitives are culled per 16x16 tile against a cone
// around the tile's rays, so each pixel tests only the few primitives that can cover it.
// Every pixel is computed independently, so the output does not depend on the thread count.
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "tptio/camera/camera.h"
#include "tptio/core/lie.h"
#include "tptio/sim/scene.h"

namespace tptio::sim {

struct RenderOptions {
  float smoke_extinction_per_m = 0.0f;  ///< LWIR extinction (1/m) of the smoke around the camera
  float smoke_K = 295.0f;               ///< temperature of the smoke's own emission
  float smoke_plume_amp = 0.3f;         ///< relative density modulation (slowly drifting plumes)
  float visible_extinction_per_m = 0.0f;
  float vignetting = 0.08f;  ///< corner loss of the scene flux: T' = Th + (T - Th)(1 - v r^2)
  float housing_K = 303.15f;  ///< what a vignetted pixel sees instead (the warm lens housing)
  bool visible = false;      ///< also render the visible-light image (cam1)
  double time_s = 0.0;       ///< for plume drift
  float headlamp = 1.0f, ambient_light = 0.03f;  ///< visible-light illumination
};

struct RenderBuffers {
  int width = 0, height = 0;
  std::vector<float> temperature;  ///< K
  std::vector<float> depth;        ///< z in the camera frame, m (0: no surface)
  std::vector<float> flow;         ///< 2 per pixel: image position at the lag time minus now (px)
  std::vector<float> visible;      ///< 0..1 radiance (cam1)
};

class Renderer {
 public:
  Renderer(const Scene* scene, const CameraModel& camera, int threads);

  /// Renders at camera pose T_w_c (camera frame: x right, y down, z forward). T_w_c_lag, if set,
  /// is the pose a short time earlier: flow is then filled for the lag smear.
  void render(const SE3& T_w_c, const SE3* T_w_c_lag, const RenderOptions& options, RenderBuffers* out);
  /// z-depth only (m, CV-free float buffer), e.g. for ground-truth correspondences.
  void renderDepth(const SE3& T_w_c, std::vector<float>* depth);

  /// World point seen at pixel uv (distorted pixel coordinates), by casting one ray.
  std::optional<Vec3> raycast(const SE3& T_w_c, const Vec2& uv) const;
  const CameraModel& camera() const { return camera_; }
  int threads() const { return threads_; }

 private:
  struct Tile {
    int x0, y0, x1, y1;
    Vec3f axis;
    float cos_half_angle, half_angle;
  };
  void cull(const SE3& T_w_c);
  template <typename PixelFn>
  void forEachTile(PixelFn&& fn);

  const Scene* scene_;
  CameraModel camera_;
  int threads_;
  int w_, h_;
  std::vector<Vec3f> bearing_;  ///< unit ray per pixel, camera frame (zero when invalid)
  std::vector<float> radius2_;  ///< squared normalized distance from the image center
  std::vector<std::int32_t> surface_;  ///< per pixel: primitive * 8 + face, -1 none, -2 no ray (per frame)
  std::vector<Tile> tiles_;
  std::vector<std::vector<std::uint16_t>> tile_prims_;
  std::vector<Vec3f> origin_local_;  ///< camera center in each primitive's frame (per frame)
  std::vector<float> near_;          ///< distance from the camera to each bounding sphere (per frame)
  std::vector<std::uint16_t> order_;  ///< primitives sorted by near_ (per frame)
  float pixel_angle_;
};

/// Runs fn(i) for i in [0, n) on `threads` threads with dynamic scheduling. Deterministic when
/// fn(i) writes only its own outputs.
void parallelFor(int n, int threads, const std::function<void(int)>& fn);

}  // namespace tptio::sim

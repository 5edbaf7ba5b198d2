#pragma once
// Analytic 3D worlds with temperature on their surfaces, for the thermal simulator.
//
// A Scene is a small set of primitives (room interiors, boxes, cylinders, open tubes, spheres,
// rings) that rays are cast against exactly, and materials that give every surface point an
// apparent temperature in kelvin: a base value, a vertical gradient (warm air under ceilings),
// smooth blotches, material panels with slightly different temperatures (their edges are most of
// the real texture indoors), fine texture near the noise level, rectangular decals (windows,
// posters, sockets) and, optionally, real thermal images as textures. Texture components finer
// than the pixel footprint fade out (analytic level of detail), so distant surfaces do not alias.
// Frames: every primitive has a local frame (center, R_w_l); the world is z up, floor at z = 0.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "tptio/core/lie.h"

namespace tptio::sim {

using Vec3f = Eigen::Vector3f;
using Mat3f = Eigen::Matrix3f;

/// Rectangle in a surface's (u, v) coordinates (m) that is `delta_K` warmer, with soft edges.
struct Decal {
  float u0, v0, u1, v1;
  float delta_K;
  float soft_m = 0.01f;
};

/// A real thermal image used as a surface texture: normalized to zero median and unit robust
/// std, kept as a mip pyramid (level 0 = full resolution), tiled over the surface.
struct Texture {
  std::vector<std::vector<float>> levels;
  std::vector<int> widths, heights;
  float sample(float u_px, float v_px, float footprint_px) const;
};

struct Material {
  float base_K = 294.0f;
  float grad_z_K_per_m = 0.0f;  ///< along world z (stratification)
  float grad_u_K_per_m = 0.0f;  ///< along the surface u coordinate
  float low_amp_K = 0.2f, low_scale_m = 2.0f;    ///< smooth blotches (2 octaves)
  float patch_amp_K = 0.0f, patch_u_m = 1.0f, patch_v_m = 1.0f;  ///< panels (std)
  bool patch_stagger = false;                     ///< brick-like offset rows
  float fine_amp_K = 0.05f, fine_scale_m = 0.05f;  ///< fine texture (2 octaves)
  float stripe_amp_K = 0.0f, stripe_period_m = 0.05f;  ///< fins (radiators), along u
  float emissivity = 0.95f;  ///< the rest reflects the ambient; less at grazing angles
  int texture = -1;          ///< index into Scene::textures, -1 = none
  float texture_m_per_px = 0.01f, texture_amp_K = 0.5f;
  float albedo = 0.5f, albedo_var = 0.25f;  ///< visible-light reflectance (cam1)
  std::vector<Decal> decals;  ///< sorted by u0 by Scene::prepare()
  float decal_max_width_m = 0, decal_max_soft_m = 0;  ///< set by Scene::prepare()
  std::uint64_t seed = 0;  ///< texture randomness; the scene mixes in the scenario seed
};

enum class Shape : std::uint8_t { Room, Box, Cylinder, Tube, Sphere, Ring };

/// Room: interior of a box (the enclosing surfaces, seen from inside). Box: solid box.
/// Cylinder: solid, axis local z, half = (radius, -, half length). Tube: open thin-walled
/// cylinder seen from inside or outside. Sphere: half.x = radius. Ring: a steel arch, the solid
/// between radii half.x and half.y for |z| <= half.z. material[face]: faces 0..5 = -x, +x, -y,
/// +y, -z, +z for boxes and rooms; [0] = curved side and [4], [5] = caps for cylinders.
struct Primitive {
  Shape shape = Shape::Box;
  Vec3f center = Vec3f::Zero();
  Mat3f R_w_l = Mat3f::Identity();
  bool rotated = false;
  Vec3f half = Vec3f::Ones();
  int material[6] = {0, 0, 0, 0, 0, 0};
  float bound_radius = 0.0f;  ///< bounding sphere around center (infinite for rooms)
  std::string name;
};

struct Hit {
  float t = std::numeric_limits<float>::infinity();  ///< ray parameter (m along a unit ray)
  int prim = -1;
  int face = 0;                ///< primitive face (see Primitive::material)
  Vec3f q = Vec3f::Zero();     ///< hit point in the primitive's frame
  int material = 0;
  float u = 0, v = 0;       ///< surface coordinates, m
  float cos_incidence = 1;  ///< |cos| between ray and surface normal
  Vec3f p_w = Vec3f::Zero();
};

/// Where smoke or dust is: density 0..1 as a function of the camera position.
struct SmokeZone {
  float x0 = 0, x1 = 0;  ///< density ramps from 0 at x0 to 1 at x1 (x1 < x0 ramps the other way)
  float uniform = 0;     ///< density added everywhere
};

class Scene {
 public:
  std::string name;
  float ambient_K = 294.0f;  ///< reflected by surfaces with emissivity < 1
  SmokeZone smoke;
  std::vector<Primitive> prims;
  std::vector<Material> materials;
  std::vector<Texture> textures;

  int addMaterial(const Material& m);
  /// Helpers that fill in the bounding radius.
  int addRoom(const Vec3f& lo, const Vec3f& hi, const int material[6], const std::string& name = "room");
  int addBox(const Vec3f& lo, const Vec3f& hi, int material, const std::string& name = "box");
  int addBoxRotated(const Vec3f& center, const Vec3f& half, float yaw, int material, const std::string& name);
  /// Solid cylinder between two points on an axis parallel to x, y or z (axis 0, 1, 2).
  int addCylinder(const Vec3f& center, int axis, float radius, float half_length, int side_material,
                  int cap_material, const std::string& name = "cylinder");
  int addTube(const Vec3f& center, int axis, float radius, float half_length, int material,
              const std::string& name = "tube");
  int addSphere(const Vec3f& center, float radius, int material, const std::string& name = "sphere");
  int addRing(const Vec3f& center, int axis, float r_in, float r_out, float half_width, int material,
              const std::string& name = "ring");

  /// Mixes `seed` into every material's texture seed and calls prepare() (once, after building).
  void reseed(std::uint64_t seed);
  /// Sorts decals for lookup; call after editing materials.
  void prepare();

  /// Nearest hit of the ray o + t d (d unit), t in (1e-4, t_max). False if nothing is hit.
  bool intersect(const Vec3f& o, const Vec3f& d, Hit* hit,
                 float t_max = std::numeric_limits<float>::infinity()) const;
  /// Intersection with one primitive, with the ray origin already in its local frame.
  /// inv_d_world = 1 / d_world per component (shared by the axis-aligned primitives). Sets only
  /// t, prim, face and q; call finishHit on the final hit for material and surface coordinates.
  bool intersectPrimitive(int i, const Vec3f& o_local, const Vec3f& d_world, const Vec3f& inv_d_world, Hit* hit) const;
  void finishHit(const Vec3f& d_world, Hit* hit) const;
  /// Apparent temperature (K) of a hit; footprint_m = size of a pixel on the surface.
  float temperature(const Hit& hit, float footprint_m) const;
  /// Visible-light reflectance 0..1 (cam1).
  float albedo(const Hit& hit, float footprint_m) const;
  /// Material panel offset (unit std) at (u, v), edges box-filtered over the footprint.
  float panelValue(const Material& m, float u, float v, float footprint_m) const;
  /// Distance from p to the nearest surface (for clearance checks); negative inside solids.
  float distance(const Vec3f& p) const;
  float smokeDensity(const Vec3f& camera_position) const;
};

/// Loads up to `max_images` 16-bit thermal images (TIFF/PNG) from a folder as textures.
/// Throws InputError when the folder has none.
std::vector<Texture> loadThermalTextures(const std::string& dir, int max_images = 8);

/// Procedural value noise in [-1, 1], smooth (C1), on a unit lattice.
float valueNoise(float x, float y, std::uint64_t seed);

}  // namespace tptio::sim

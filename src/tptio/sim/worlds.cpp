#include "tptio/sim/worlds.h"

#include <algorithm>
#include <cmath>

#include "tptio/sim/rng.h"

namespace tptio::sim {

namespace {

// ---- material presets (apparent temperatures in K; indoor ambient ~294 K) -------------------
Material wallPaint(float base) {
  Material m;
  m.base_K = base;
  m.grad_z_K_per_m = 0.25f;  // warm air collects under the ceiling
  m.low_amp_K = 0.22f;
  m.low_scale_m = 2.5f;
  m.patch_amp_K = 0.10f;  // plasterboard panels
  m.patch_u_m = 1.2f;
  m.patch_v_m = 2.6f;
  m.fine_amp_K = 0.05f;
  m.fine_scale_m = 0.06f;
  m.emissivity = 0.93f;
  m.albedo = 0.7f;
  m.albedo_var = 0.1f;
  return m;
}
Material floorTiles(float base) {
  Material m;
  m.base_K = base;
  m.low_amp_K = 0.2f;
  m.low_scale_m = 3.0f;
  m.patch_amp_K = 0.14f;
  m.patch_u_m = m.patch_v_m = 0.6f;
  m.fine_amp_K = 0.05f;
  m.fine_scale_m = 0.04f;
  m.albedo = 0.35f;
  return m;
}
Material ceilingPanels(float base) {
  Material m;
  m.base_K = base;
  m.low_amp_K = 0.15f;
  m.patch_amp_K = 0.22f;
  m.patch_u_m = m.patch_v_m = 0.6f;
  m.fine_amp_K = 0.04f;
  m.fine_scale_m = 0.05f;
  m.albedo = 0.8f;
  return m;
}
Material plain(float base, float low = 0.1f, float fine = 0.05f, float fine_scale = 0.04f) {
  Material m;
  m.base_K = base;
  m.low_amp_K = low;
  m.low_scale_m = 0.6f;
  m.fine_amp_K = fine;
  m.fine_scale_m = fine_scale;
  m.albedo = 0.45f;
  return m;
}

float uni(Rng& r, float a, float b) { return static_cast<float>(r.uniform(a, b)); }

/// Places furniture along the walls of a room and decorates the walls with decals.
class Furnisher {
 public:
  Furnisher(Scene* s, const Vec3f& lo, const Vec3f& hi, const int wall_mat[4], std::uint64_t layout_seed)
      : s_(*s), lo_(lo), hi_(hi), rng_(layout_seed, 1) {
    for (int i = 0; i < 4; ++i) wall_[i] = wall_mat[i];
    const float amb = s_.ambient_K;
    desk_ = s_.addMaterial(plain(amb - 0.4f, 0.12f, 0.07f, 0.03f));
    monitor_ = s_.addMaterial(plain(amb + 12.0f, 0.8f, 0.1f, 0.05f));
    Material pc = plain(amb + 8.0f, 0.5f, 0.05f);
    pc.patch_amp_K = 0.8f;
    pc.patch_u_m = 0.04f;
    pc.patch_v_m = 0.03f;
    computer_ = s_.addMaterial(pc);
    Material cab = plain(amb + 0.3f, 0.08f, 0.03f);
    cab.emissivity = 0.45f;  // painted/bare metal: partly reflects the room
    cab.patch_amp_K = 0.25f;
    cab.patch_u_m = 0.45f;
    cab.patch_v_m = 0.9f;
    cabinet_ = s_.addMaterial(cab);
    Material rad = plain(amb + 24.0f, 0.8f, 0.05f);
    rad.stripe_amp_K = 2.5f;
    rad.stripe_period_m = 0.06f;
    radiator_ = s_.addMaterial(rad);
    Material rack = plain(amb + 5.0f, 0.5f, 0.05f);
    rack.patch_amp_K = 1.6f;
    rack.patch_u_m = 0.6f;
    rack.patch_v_m = 0.045f;  // 1U units
    rack_ = s_.addMaterial(rack);
    Material books = plain(amb - 0.2f, 0.1f, 0.04f);
    books.patch_amp_K = 0.35f;
    books.patch_u_m = 0.035f;
    books.patch_v_m = 0.3f;
    shelf_ = s_.addMaterial(books);
    bin_ = s_.addMaterial(plain(amb - 0.8f, 0.1f, 0.05f));
    pot_ = s_.addMaterial(plain(amb - 0.3f, 0.1f, 0.05f));
    Material leaves = plain(amb - 1.8f, 0.2f, 0.35f, 0.03f);  // evaporation cools leaves
    leaves_ = s_.addMaterial(leaves);
    bench_ = s_.addMaterial(plain(amb - 0.2f, 0.1f, 0.05f));
    oven_ = s_.addMaterial(plain(amb + 30.0f, 1.5f, 0.1f, 0.05f));
    lamp_ = s_.addMaterial(plain(amb + 22.0f, 2.0f, 0.1f));
    pipe_hot_ = s_.addMaterial(plain(amb + 30.0f, 0.5f, 0.05f));
    pipe_cold_ = s_.addMaterial(plain(amb - 8.0f, 0.3f, 0.05f));
    clothes_ = s_.addMaterial(plain(amb + 8.5f, 0.9f, 0.15f, 0.06f));
    skin_ = s_.addMaterial(plain(amb + 13.0f, 0.6f, 0.1f, 0.04f));
    pillar_ = s_.addMaterial(wallPaint(amb + 0.2f));
  }

  /// Wall i: 0 = -x, 1 = +x, 2 = -y, 3 = +y. Along-wall coordinate range and inward direction.
  void furnishWall(int i, bool windows) {
    const bool along_x = i >= 2;
    const float a0 = along_x ? lo_.x() : lo_.y(), a1 = along_x ? hi_.x() : hi_.y();
    float s = a0 + uni(rng_, 0.3f, 1.0f);
    while (true) {
      const int type = static_cast<int>(rng_.uniform() * 9.0);
      float w = 1.0f;
      switch (type) {
        case 0: case 1: w = uni(rng_, 1.2f, 1.8f); break;  // desk
        case 2: w = uni(rng_, 0.8f, 1.2f); break;          // cabinet
        case 3: w = uni(rng_, 1.0f, 1.6f); break;          // radiator (+window)
        case 4: w = 0.6f; break;                           // rack
        case 5: w = uni(rng_, 0.8f, 1.2f); break;          // shelf
        case 6: w = 0.4f; break;                           // bin
        case 7: w = 0.8f; break;                           // plant
        default: w = uni(rng_, 1.0f, 1.6f); break;         // bench with instrument
      }
      if (s + w > a1 - 0.3f) break;
      place(i, type, s, s + w, windows);
      s += w + uni(rng_, 0.3f, 1.6f);
    }
    decorate(i, a0, a1);
  }

  void ceilingLamps(float spacing) {
    const float z1 = hi_.z();
    for (float x = lo_.x() + 0.5f * spacing; x < hi_.x() - 0.5f; x += spacing)
      for (float y = lo_.y() + 0.5f * spacing; y < hi_.y() - 0.5f; y += spacing)
        s_.addBox(Vec3f(x - 0.6f, y - 0.15f, z1 - 0.07f), Vec3f(x + 0.6f, y + 0.15f, z1 - 0.01f), lamp_, "lamp");
  }

  void pipes(int wall) {
    const float z = hi_.z() - 0.35f;
    if (wall >= 2) {
      const float y = wall == 2 ? lo_.y() + 0.15f : hi_.y() - 0.15f;
      const float half = 0.5f * (hi_.x() - lo_.x()) - 0.01f, cx = 0.5f * (lo_.x() + hi_.x());
      s_.addCylinder(Vec3f(cx, y, z), 0, 0.05f, half, pipe_hot_, pipe_hot_, "hot pipe");
      s_.addCylinder(Vec3f(cx, y + (wall == 2 ? 0.05f : -0.05f), z - 0.18f), 0, 0.035f, half, pipe_cold_, pipe_cold_, "cold pipe");
    } else {
      const float x = wall == 0 ? lo_.x() + 0.15f : hi_.x() - 0.15f;
      const float half = 0.5f * (hi_.y() - lo_.y()) - 0.01f, cy = 0.5f * (lo_.y() + hi_.y());
      s_.addCylinder(Vec3f(x, cy, z), 1, 0.05f, half, pipe_hot_, pipe_hot_, "hot pipe");
    }
  }

  void person(float x, float y) {
    s_.addCylinder(Vec3f(x, y, 0.45f), 2, 0.13f, 0.45f, clothes_, clothes_, "person legs");
    s_.addCylinder(Vec3f(x, y, 1.2f), 2, 0.2f, 0.32f, clothes_, clothes_, "person torso");
    s_.addSphere(Vec3f(x, y, 1.66f), 0.11f, skin_, "person head");
  }

  void pillar(float x, float y, float r) {
    const float h = 0.5f * (hi_.z() - lo_.z());
    s_.addCylinder(Vec3f(x, y, lo_.z() + h), 2, r, h - 0.001f, pillar_, pillar_, "pillar");
  }

 private:
  /// Box from along-wall [s0, s1], depth from the wall [d0, d1], height [z0, z1].
  int box(int i, float s0, float s1, float d0, float d1, float z0, float z1, int mat, const char* name) {
    Vec3f lo, hi;
    if (i >= 2) {
      const float yw = i == 2 ? lo_.y() : hi_.y(), sg = i == 2 ? 1.f : -1.f;
      lo = Vec3f(s0, std::min(yw + sg * d0, yw + sg * d1), z0);
      hi = Vec3f(s1, std::max(yw + sg * d0, yw + sg * d1), z1);
    } else {
      const float xw = i == 0 ? lo_.x() : hi_.x(), sg = i == 0 ? 1.f : -1.f;
      lo = Vec3f(std::min(xw + sg * d0, xw + sg * d1), s0, z0);
      hi = Vec3f(std::max(xw + sg * d0, xw + sg * d1), s1, z1);
    }
    return s_.addBox(lo, hi, mat, name);
  }
  Vec3f point(int i, float s, float d, float z) const {
    if (i >= 2) return Vec3f(s, i == 2 ? lo_.y() + d : hi_.y() - d, z);
    return Vec3f(i == 0 ? lo_.x() + d : hi_.x() - d, s, z);
  }
  void decal(int i, float s0, float s1, float z0, float z1, float dK, float soft = 0.01f) {
    s_.materials[wall_[i]].decals.push_back({s0, z0, s1, z1, dK, soft});
  }

  void place(int i, int type, float s0, float s1, bool windows) {
    const float z0 = lo_.z();
    switch (type) {
      case 0:
      case 1: {  // desk: top, two side panels, monitor, computer under the desk
        box(i, s0, s1, 0.0f, 0.75f, z0 + 0.72f, z0 + 0.76f, desk_, "desk top");
        box(i, s0, s0 + 0.03f, 0.05f, 0.72f, z0, z0 + 0.72f, desk_, "desk side");
        box(i, s1 - 0.03f, s1, 0.05f, 0.72f, z0, z0 + 0.72f, desk_, "desk side");
        const float m = 0.5f * (s0 + s1) + uni(rng_, -0.2f, 0.2f);
        box(i, m - 0.28f, m + 0.28f, 0.3f, 0.35f, z0 + 0.9f, z0 + 1.25f, monitor_, "monitor");
        if (rng_.uniform() < 0.7) box(i, s1 - 0.3f, s1 - 0.08f, 0.15f, 0.6f, z0, z0 + 0.45f, computer_, "computer");
        break;
      }
      case 2: box(i, s0, s1, 0.0f, 0.5f, z0, z0 + uni(rng_, 1.8f, 2.1f), cabinet_, "cabinet"); break;
      case 3: {
        box(i, s0, s1, 0.03f, 0.12f, z0 + 0.15f, z0 + 0.75f, radiator_, "radiator");
        if (windows) {
          decal(i, s0 - 0.1f, s1 + 0.1f, z0 + 1.0f, z0 + 2.3f, -3.0f);          // cold glass
          decal(i, s0 - 0.16f, s1 + 0.16f, z0 + 0.94f, z0 + 2.36f, 0.6f, 0.005f);  // frame
        }
        break;
      }
      case 4: box(i, s0, s1, 0.0f, 0.8f, z0, z0 + 1.9f, rack_, "server rack"); break;
      case 5: box(i, s0, s1, 0.0f, 0.35f, z0, z0 + 1.8f, shelf_, "shelf"); break;
      case 6: {
        const Vec3f c = point(i, 0.5f * (s0 + s1), 0.3f, z0 + 0.225f);
        s_.addCylinder(c, 2, 0.17f, 0.225f, bin_, bin_, "bin");
        break;
      }
      case 7: {
        const Vec3f c = point(i, 0.5f * (s0 + s1), 0.4f, z0 + 0.2f);
        s_.addCylinder(c, 2, 0.2f, 0.2f, pot_, pot_, "pot");
        s_.addSphere(c + Vec3f(0, 0, 0.55f), 0.36f, leaves_, "plant");
        break;
      }
      default: {
        box(i, s0, s1, 0.0f, 0.7f, z0, z0 + 0.9f, bench_, "bench");
        const float m = 0.5f * (s0 + s1);
        box(i, m - 0.2f, m + 0.2f, 0.2f, 0.5f, z0 + 0.9f, z0 + 1.2f, oven_, "instrument");
        break;
      }
    }
  }

  void decorate(int i, float a0, float a1) {
    const float z0 = lo_.z();
    for (float s = a0 + uni(rng_, 0.5f, 2.0f); s < a1 - 0.5f; s += uni(rng_, 1.5f, 3.5f)) {
      decal(i, s, s + 0.08f, z0 + 0.28f, z0 + 0.36f, 0.8f, 0.004f);  // socket
      if (rng_.uniform() < 0.4) decal(i, s + 0.3f, s + 0.38f, z0 + 1.05f, z0 + 1.13f, -0.3f, 0.004f);  // switch
    }
    for (float s = a0 + uni(rng_, 1.0f, 4.0f); s < a1 - 1.5f; s += uni(rng_, 4.0f, 9.0f)) {
      const float w = uni(rng_, 0.5f, 1.8f), h = uni(rng_, 0.6f, 1.1f), z = uni(rng_, 1.3f, 1.7f);
      decal(i, s, s + w, z0 + z, z0 + z + h, uni(rng_, -0.5f, 0.5f), 0.01f);  // poster/whiteboard
    }
  }

  Scene& s_;
  Vec3f lo_, hi_;
  Rng rng_;
  int wall_[4];
  int desk_, monitor_, computer_, cabinet_, radiator_, rack_, shelf_, bin_, pot_, leaves_, bench_, oven_;
  int lamp_, pipe_hot_, pipe_cold_, clothes_, skin_, pillar_;
};

int roomMaterials(Scene* s, int out[6], float amb) {
  for (int i = 0; i < 4; ++i) out[i] = s->addMaterial(wallPaint(amb + 0.3f * (i - 1.5f) * 0.5f));
  out[4] = s->addMaterial(floorTiles(amb - 1.0f));
  out[5] = s->addMaterial(ceilingPanels(amb + 1.5f));
  return 0;
}

}  // namespace

Scene buildLabRoom(const Vec3f& lo, const Vec3f& hi, const std::vector<Vec2>& people, bool pillars) {
  Scene s;
  s.name = "lab room";
  s.ambient_K = 294.0f;
  int mats[6];
  roomMaterials(&s, mats, s.ambient_K);
  s.addRoom(lo, hi, mats, "room");
  Furnisher f(&s, lo, hi, mats, 0x1ab);
  f.furnishWall(0, false);
  f.furnishWall(1, false);
  f.furnishWall(2, false);
  f.furnishWall(3, true);
  f.ceilingLamps(3.0f);
  f.pipes(2);
  for (const auto& p : people) f.person(static_cast<float>(p.x()), static_cast<float>(p.y()));
  if (pillars)
    for (float x = lo.x() + 4.0f; x < hi.x() - 2.0f; x += 8.0f) {
      f.pillar(x, lo.y() + 1.5f, 0.25f);
      f.pillar(x, hi.y() - 1.5f, 0.25f);
    }
  return s;
}

Scene buildLabHall() {
  // 100 m x 10 m x 4.5 m; the walk runs along y = 0 from x = 0 to x = 85 and back.
  const std::vector<Vec2> people = {{12, 3.0}, {31, -2.6}, {47, 3.2}, {66, -3.0}, {80, 2.8}};
  Scene s = buildLabRoom(Vec3f(-6, -5, 0), Vec3f(94, 5, 4.5f), people, true);
  s.name = "lab hall";
  return s;
}

Scene buildCorridor() {
  // Room A: x in [-6, 0], y in [-3, 3]. Door 1 (0.67 m) in the wall x in [-0.2, 0].
  // Corridor: x in [0, 30], y in [-1, 1]. Door 2 (0.67 m) in the wall x in [30, 30.2].
  // Smoke room: x in [30.2, 38], y in [-4, 4]. Ceiling 3 m everywhere.
  Scene s;
  s.name = "corridor";
  s.ambient_K = 294.0f;
  const float amb = s.ambient_K;
  int mats[6];
  roomMaterials(&s, mats, amb);
  s.addRoom(Vec3f(-6, -4, 0), Vec3f(38, 4, 3), mats, "outer");
  const int corr_wall = s.addMaterial(wallPaint(amb - 0.3f));
  Material concrete = wallPaint(amb - 0.5f);
  concrete.patch_u_m = 1.5f;
  concrete.patch_v_m = 0.5f;
  concrete.patch_stagger = true;  // block wall
  concrete.patch_amp_K = 0.18f;
  const int block_wall = s.addMaterial(concrete);
  const float door = 0.335f, door_h = 2.05f;
  // Room A's side walls (fill between room A and the outer box).
  s.addBox(Vec3f(-6.01f, 3, -0.01f), Vec3f(0, 4.01f, 3.01f), block_wall, "room A wall +y");
  s.addBox(Vec3f(-6.01f, -4.01f, -0.01f), Vec3f(0, -3, 3.01f), block_wall, "room A wall -y");
  // Partition with door 1.
  const int frame = s.addMaterial(plain(amb + 0.8f, 0.1f, 0.03f));
  s.addBox(Vec3f(-0.2f, -3, -0.01f), Vec3f(0, -door, 3.01f), corr_wall, "partition 1");
  s.addBox(Vec3f(-0.2f, door, -0.01f), Vec3f(0, 3, 3.01f), corr_wall, "partition 1");
  s.addBox(Vec3f(-0.2f, -door, door_h), Vec3f(0, door, 3.01f), corr_wall, "lintel 1");
  s.addBox(Vec3f(-0.25f, -door - 0.06f, 0), Vec3f(0.05f, -door, door_h), frame, "door frame");
  s.addBox(Vec3f(-0.25f, door, 0), Vec3f(0.05f, door + 0.06f, door_h), frame, "door frame");
  // Corridor walls (thick, to the outer box).
  s.addBox(Vec3f(0, 1, -0.01f), Vec3f(30.2f, 4.01f, 3.01f), corr_wall, "corridor wall +y");
  s.addBox(Vec3f(0, -4.01f, -0.01f), Vec3f(30.2f, -1, 3.01f), corr_wall, "corridor wall -y");
  // Partition with door 2.
  s.addBox(Vec3f(30, -1, -0.01f), Vec3f(30.2f, -door, 3.01f), block_wall, "partition 2");
  s.addBox(Vec3f(30, door, -0.01f), Vec3f(30.2f, 1, 3.01f), block_wall, "partition 2");
  s.addBox(Vec3f(30, -door, door_h), Vec3f(30.2f, door, 3.01f), block_wall, "lintel 2");
  s.addBox(Vec3f(29.95f, -door - 0.06f, 0), Vec3f(30.25f, -door, door_h), frame, "door frame");
  s.addBox(Vec3f(29.95f, door, 0), Vec3f(30.25f, door + 0.06f, door_h), frame, "door frame");
  // Corridor furniture: lamps, radiators, doors to other rooms, a pipe run, an extinguisher.
  Material lampm = plain(amb + 20.0f, 1.5f, 0.1f);
  const int lamp = s.addMaterial(lampm);
  Material radm = plain(amb + 22.0f, 0.8f, 0.05f);
  radm.stripe_amp_K = 2.0f;
  radm.stripe_period_m = 0.06f;
  const int rad = s.addMaterial(radm);
  const int pipe = s.addMaterial(plain(amb + 28.0f, 0.4f, 0.05f));
  const int ext = s.addMaterial(plain(amb - 0.6f, 0.1f, 0.03f));
  for (float x = 2.0f; x < 29.0f; x += 3.0f)
    s.addBox(Vec3f(x - 0.5f, -0.15f, 2.93f), Vec3f(x + 0.5f, 0.15f, 2.99f), lamp, "corridor lamp");
  for (float x = 4.0f; x < 28.0f; x += 7.5f) {
    s.addBox(Vec3f(x, 0.88f, 0.15f), Vec3f(x + 1.0f, 0.97f, 0.7f), rad, "radiator");
    s.materials[corr_wall].decals.push_back({x + 3.0f, 0.0f, x + 3.9f, 2.05f, 0.4f, 0.01f});    // door (on the +-y walls: u = x)
    s.materials[corr_wall].decals.push_back({x + 3.0f, 0.0f, x + 3.9f, 2.05f, 0.4f, 0.01f});
    s.materials[corr_wall].decals.push_back({x - 1.5f, 0.28f, x - 1.42f, 0.36f, 0.8f, 0.004f});  // socket
    s.materials[corr_wall].decals.push_back({x + 1.4f, 1.3f, x + 2.2f, 1.9f, -0.35f, 0.01f});   // notice board
  }
  s.addCylinder(Vec3f(15.0f, -0.85f, 2.7f), 0, 0.05f, 15.0f, pipe, pipe, "pipe");
  s.addCylinder(Vec3f(12.5f, -0.85f, 0.3f), 2, 0.08f, 0.3f, ext, ext, "extinguisher");
  // Room A furniture (desk and cabinet) and the smoke room's contents.
  const int desk = s.addMaterial(plain(amb - 0.4f, 0.12f, 0.07f, 0.03f));
  const int monitor = s.addMaterial(plain(amb + 12.0f, 0.8f, 0.1f));
  s.addBox(Vec3f(-5.9f, 1.6f, 0.72f), Vec3f(-4.3f, 2.9f, 0.76f), desk, "desk");
  s.addBox(Vec3f(-5.4f, 2.5f, 0.9f), Vec3f(-4.8f, 2.55f, 1.25f), monitor, "monitor");
  s.addBox(Vec3f(-3.0f, -2.95f, 0.0f), Vec3f(-1.8f, -2.45f, 2.0f), desk, "cabinet");
  s.addBox(Vec3f(-5.95f, -1.0f, 0.15f), Vec3f(-5.85f, 0.4f, 0.75f), rad, "radiator");
  s.materials[mats[0]].decals.push_back({-1.1f, 1.0f, 0.5f, 2.2f, -3.0f, 0.01f});  // window on -x wall
  const int machine = s.addMaterial(plain(amb + 16.0f, 2.0f, 0.2f, 0.05f));
  s.addBox(Vec3f(36.6f, -3.6f, 0), Vec3f(37.6f, -2.6f, 0.9f), machine, "smoke machine");
  const int clothes = s.addMaterial(plain(amb + 8.5f, 0.9f, 0.15f, 0.06f));
  const int skin = s.addMaterial(plain(amb + 13.0f, 0.6f, 0.1f, 0.04f));
  s.addCylinder(Vec3f(36.5f, 2.8f, 0.45f), 2, 0.13f, 0.45f, clothes, clothes, "person legs");
  s.addCylinder(Vec3f(36.5f, 2.8f, 1.2f), 2, 0.2f, 0.32f, clothes, clothes, "person torso");
  s.addSphere(Vec3f(36.5f, 2.8f, 1.66f), 0.11f, skin, "person head");
  s.addBox(Vec3f(31.0f, 3.3f, 0), Vec3f(33.5f, 3.95f, 0.9f), desk, "bench");
  s.addBox(Vec3f(31.5f, 3.5f, 0.9f), Vec3f(32.0f, 3.8f, 1.2f), machine, "heater");
  for (float x = 32.0f; x < 38.0f; x += 3.0f)
    for (float y = -2.5f; y < 3.0f; y += 3.0f)
      s.addBox(Vec3f(x - 0.5f, y - 0.15f, 2.93f), Vec3f(x + 0.5f, y + 0.15f, 2.99f), lamp, "lamp");
  s.addBox(Vec3f(33.5f, -3.95f, 0), Vec3f(35.5f, -3.45f, 1.9f), desk, "shelf");
  // Smoke: none in room A, rising along the corridor, dense in the smoke room.
  s.smoke.x0 = 2.0f;
  s.smoke.x1 = 31.0f;
  return s;
}

Scene buildMine() {
  // Tunnel along x in [-5, 95], axis at (y, z) = (0, 1.3), radius 2.4, flat floor at z = 0.
  Scene s;
  s.name = "mine";
  s.ambient_K = 290.0f;
  const float amb = s.ambient_K;
  Material rock;
  rock.base_K = amb;
  rock.low_amp_K = 0.5f;
  rock.low_scale_m = 1.2f;
  rock.patch_amp_K = 0.08f;  // faint strata
  rock.patch_u_m = 2.5f;
  rock.patch_v_m = 0.3f;
  rock.patch_stagger = true;
  rock.fine_amp_K = 0.2f;  // rough, damp rock surface
  rock.fine_scale_m = 0.07f;
  rock.emissivity = 0.95f;
  rock.albedo = 0.25f;
  const int rock_m = s.addMaterial(rock);
  Material ground = rock;
  ground.base_K = amb - 0.6f;
  ground.patch_amp_K = 0.1f;
  ground.fine_amp_K = 0.2f;
  ground.fine_scale_m = 0.03f;
  const int ground_m = s.addMaterial(ground);
  const int m6[6] = {rock_m, rock_m, rock_m, rock_m, ground_m, rock_m};
  s.addRoom(Vec3f(-6, -3, -0.5f), Vec3f(96, 3, 3.9f), m6, "outer rock");
  s.addTube(Vec3f(45, 0, 1.3f), 0, 2.4f, 51.0f, rock_m, "tunnel wall");
  s.addBox(Vec3f(-6, -3, -0.5f), Vec3f(96, 3, 0), ground_m, "floor");
  Material steel = plain(amb - 0.4f, 0.15f, 0.05f);
  steel.emissivity = 0.5f;
  const int steel_m = s.addMaterial(steel);
  for (float x = 0.0f; x < 92.0f; x += 2.5f) s.addRing(Vec3f(x, 0, 1.3f), 0, 2.26f, 2.45f, 0.07f, steel_m, "arch");
  Material boulder = rock;
  boulder.base_K = amb + 0.3f;
  boulder.patch_amp_K = 0.15f;
  boulder.fine_amp_K = 0.2f;
  const int boulder_m = s.addMaterial(boulder);
  Rng rng(0x5ca1e, 2);
  for (float x = -3.0f; x < 93.0f; x += static_cast<float>(rng.uniform(0.6, 1.8))) {
    // Boulders embedded in the wall (angle from the axis; keep clear of the duct at ~45 deg).
    const float ang = static_cast<float>(rng.uniform() < 0.5 ? rng.uniform(-0.9, 0.2) : rng.uniform(2.6, 3.9));
    const float r = static_cast<float>(rng.uniform(0.25, 0.6));
    const float rc = 2.4f + r * static_cast<float>(rng.uniform(-0.1, 0.5));
    const Vec3f c(x, rc * std::cos(ang), 1.3f + rc * std::sin(ang));
    if (c.z() - r < -0.3f) continue;
    s.addSphere(c, r, boulder_m, "boulder");
  }
  for (float x = 1.0f; x < 92.0f; x += static_cast<float>(rng.uniform(2.0, 5.0))) {
    // Rubble along the floor edges.
    const float side = rng.uniform() < 0.5 ? -1.0f : 1.0f;
    const float r = static_cast<float>(rng.uniform(0.1, 0.25));
    s.addSphere(Vec3f(x, side * static_cast<float>(rng.uniform(1.5, 1.8)), 0.0f), r, boulder_m, "rubble");
  }
  const int duct = s.addMaterial(plain(amb - 4.0f, 0.3f, 0.05f));  // fresh air from the surface
  s.addCylinder(Vec3f(45, 1.3f, 2.75f), 0, 0.3f, 50.0f, duct, duct, "ventilation duct");
  const int cable = s.addMaterial(plain(amb + 6.0f, 0.3f, 0.02f));
  s.addCylinder(Vec3f(45, -2.0f, 1.9f), 0, 0.025f, 50.0f, cable, cable, "power cable");
  s.addCylinder(Vec3f(45, -2.02f, 1.75f), 0, 0.02f, 50.0f, cable, cable, "data cable");
  const int lamp = s.addMaterial(plain(amb + 35.0f, 2.0f, 0.1f));
  for (float x = 4.0f; x < 92.0f; x += 9.0f) s.addSphere(Vec3f(x, 0.5f, 3.45f), 0.07f, lamp, "lamp");
  const int machine = s.addMaterial(plain(amb + 18.0f, 3.0f, 0.3f, 0.05f));
  s.addBox(Vec3f(38.0f, -1.95f, 0), Vec3f(41.0f, -1.05f, 1.3f), machine, "machine");
  const int cart = s.addMaterial(plain(amb + 1.0f, 0.3f, 0.1f));
  s.addBox(Vec3f(62.0f, 1.0f, 0), Vec3f(64.0f, 1.75f, 1.0f), cart, "ore cart");
  s.smoke.uniform = 0.3f;  // dust
  return s;
}

Scene buildLowContrastHall() {
  Scene s;
  s.name = "hall";
  s.ambient_K = 293.0f;
  const float amb = s.ambient_K;
  Material wall;
  wall.base_K = amb + 0.1f;
  wall.grad_z_K_per_m = 0.04f;
  wall.low_amp_K = 0.07f;
  wall.low_scale_m = 4.0f;
  wall.patch_amp_K = 0.04f;  // precast concrete panels, nearly equal
  wall.patch_u_m = 3.0f;
  wall.patch_v_m = 3.0f;
  wall.fine_amp_K = 0.03f;
  wall.fine_scale_m = 0.08f;
  wall.albedo = 0.5f;
  Material floor = wall;
  floor.base_K = amb - 0.1f;
  floor.grad_z_K_per_m = 0;
  floor.patch_u_m = floor.patch_v_m = 6.0f;
  Material ceil = wall;
  ceil.base_K = amb + 0.4f;
  ceil.grad_z_K_per_m = 0;
  const int w = s.addMaterial(wall), f = s.addMaterial(floor), c = s.addMaterial(ceil);
  const int m6[6] = {w, w, w, w, f, c};
  s.addRoom(Vec3f(-20, -15, 0), Vec3f(20, 15, 10), m6, "hall");
  const int pil = s.addMaterial(plain(amb + 0.2f, 0.05f, 0.03f, 0.06f));
  for (float x : {-8.0f, 8.0f})
    for (float y : {-6.0f, 6.0f}) s.addCylinder(Vec3f(x, y, 5.0f), 2, 0.4f, 4.999f, pil, pil, "pillar");
  const int rack = s.addMaterial(plain(amb + 0.3f, 0.08f, 0.04f));
  s.addBox(Vec3f(-15, 11, 0), Vec3f(-5, 12.2f, 2.5f), rack, "shelving");
  s.addBox(Vec3f(4, -12.5f, 0), Vec3f(12, -11.3f, 2.5f), rack, "shelving");
  const int crate = s.addMaterial(plain(amb - 0.2f, 0.05f, 0.03f));
  s.addBox(Vec3f(14, 5, 0), Vec3f(15.2f, 6.2f, 1.2f), crate, "crate");
  s.addBox(Vec3f(-14, -7, 0), Vec3f(-12.8f, -5.8f, 1.0f), crate, "crate");
  const int vent = s.addMaterial(plain(amb + 1.2f, 0.1f, 0.03f));
  s.addBox(Vec3f(19.8f, -2, 6), Vec3f(20, 0, 7), vent, "air vent");
  return s;
}

}  // namespace tptio::sim

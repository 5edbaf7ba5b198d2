#include "tptio/backend/feature_table.h"

namespace tptio::backend {

Vec2 rotationalImageVelocity(const Vec2& xy, const Vec3& omega_c) {
  const Vec3 m(xy.x(), xy.y(), 1.0);
  const Vec3 u = -omega_c.cross(m);
  return Vec2(u.x() - xy.x() * u.z(), u.y() - xy.y() * u.z());
}

int FeatureTable::addFrame(int slot, Timestamp t, Timestamp t_prev, const FrameFeatures& frame,
                           const FrameMotion* motion) {
  int continued = 0;
  const double dt = toSeconds(t - t_prev);
  for (const auto& f : frame.features) {
    WindowObservation o;
    o.slot = slot;
    o.xy = f.xy;
    if (motion) o.vel = rotationalImageVelocity(o.xy, motion->omega_c);
    auto it = tracks_.find(f.id);
    if (it == tracks_.end()) {
      FeatureTrack tr;
      tr.id = f.id;
      tr.obs.push_back(o);
      tracks_.emplace(f.id, std::move(tr));
      continue;
    }
    auto& tr = it->second;
    if (tr.lastSlot() >= slot) continue;  // duplicate id in one frame: keep the first
    if (tr.lastSlot() == slot - 1 && dt > 0.0) {
      if (motion) {
        const Vec2& xp = tr.obs.back().xy;
        const Vec3 m = motion->R_c_cprev * Vec3(xp.x(), xp.y(), 1.0);
        if (m.z() > 1e-6) {
          const Vec2 translational = (o.xy - m.head<2>() / m.z()) / dt;
          o.vel += translational;
          if (tr.obs.size() == 1) tr.obs.back().vel += translational;
        }
      } else {
        o.vel = (o.xy - tr.obs.back().xy) / dt;
        if (tr.obs.size() == 1) tr.obs.back().vel = o.vel;
      }
    }
    tr.obs.push_back(o);
    ++continued;
  }
  return continued;
}

double FeatureTable::parallax(int a, int b, int* count) const {
  double sum = 0.0;
  int n = 0;
  for (const auto& [id, tr] : tracks_) {
    if (tr.outlier) continue;
    const auto* oa = tr.at(a);
    const auto* ob = tr.at(b);
    if (!oa || !ob) continue;
    sum += (oa->xy - ob->xy).norm();
    ++n;
  }
  if (count) *count = n;
  return n > 0 ? sum / n : 0.0;
}

void FeatureTable::removeSlot(int slot, const CameraPoses* poses) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto& tr = it->second;
    const bool was_anchor = tr.anchor() == slot;
    Vec3 p_w = Vec3::Zero();
    // A prior depth is not moved: in the new anchor it would be a prior of another point's
    // depth; the track is triangulated (or given a prior) again.
    const bool move_depth = was_anchor && tr.inv_depth > 0.0 && !(tr.assumed_inv_depth > 0.0) && poses && tr.obs.size() > 1;
    if (move_depth) {
      const auto& o = tr.obs.front();
      p_w = poses->R_w_c[o.slot] * (Vec3(o.xy.x(), o.xy.y(), 1.0) / tr.inv_depth) + poses->p_w_c[o.slot];
    }
    for (size_t k = 0; k < tr.obs.size(); ++k)
      if (tr.obs[k].slot == slot) {
        tr.obs.erase(tr.obs.begin() + static_cast<long>(k));
        break;
      }
    if (tr.obs.empty()) {
      it = tracks_.erase(it);
      continue;
    }
    if (was_anchor) {
      tr.inv_depth = -1.0;
      tr.assumed_inv_depth = 0.0;
      if (move_depth) {
        const int s = tr.obs.front().slot;
        const Vec3 p_c = poses->R_w_c[s].transpose() * (p_w - poses->p_w_c[s]);
        if (p_c.z() > 1e-3) tr.inv_depth = 1.0 / p_c.z();
      }
    }
    for (auto& o : tr.obs)
      if (o.slot > slot) --o.slot;
    ++it;
  }
}

void FeatureTable::keepFrom(int keep_from) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto& obs = it->second.obs;
    std::vector<WindowObservation> kept;
    for (auto o : obs)
      if (o.slot >= keep_from) {
        o.slot -= keep_from;
        kept.push_back(o);
      }
    if (kept.empty()) {
      it = tracks_.erase(it);
      continue;
    }
    if (kept.front().slot != obs.front().slot - keep_from) it->second.inv_depth = -1.0;
    obs = std::move(kept);
    ++it;
  }
}

}  // namespace tptio::backend

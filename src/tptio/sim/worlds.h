#pragma once
// The simulator's worlds. Geometry is fixed per world (the layouts use their own fixed seeds), so
// that every trajectory stays clear of every surface for any scenario seed; the seed changes the
// surface textures (Scene::reseed) and all sensor randomness.
//
//  lab room   a furnished laboratory/office (desks with warm monitors and computers, cabinets,
//             radiators under cold windows, server racks, shelves, plants, ceiling lamps, pipes,
//             people); any size, so that it can also be fitted around a given trajectory.
//  lab hall   the same furnishing along a 100 m x 10 m hall with two rows of pillars: the setting
//             of the paper's 85 m walk-and-return (Table I).
//  corridor   room A -> 0.67 m door -> 30 m x 2 m corridor -> 0.67 m door -> smoke room.
//  mine       a 100 m rough rock tunnel (r = 2.4 m) with boulders, steel arches, a ventilation
//             duct, cables, lamps and a warm machine.
//  hall       a 40 m x 30 m x 10 m nearly isothermal hall: very low contrast.
#include "tptio/sim/scene.h"

namespace tptio::sim {

/// Furnished room spanning [lo, hi] (floor at lo.z). `people` adds standing persons at these
/// floor positions (x, y).
Scene buildLabRoom(const Vec3f& lo, const Vec3f& hi, const std::vector<Vec2>& people = {},
                   bool pillars = false);
Scene buildLabHall();
Scene buildCorridor();
Scene buildMine();
Scene buildLowContrastHall();

}  // namespace tptio::sim

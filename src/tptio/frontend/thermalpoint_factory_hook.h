#pragma once
// Hook read by detector_factory.cpp (owned by the tracker module): makes "thermalpoint"
// available through makeDetector(). Defined in thermalpoint.cpp.
#include <memory>

#include "tptio/frontend/detector_factory.h"

namespace tptio {
std::unique_ptr<Detector> makeThermalPointDetector(const DetectorFactoryOptions& options);
}  // namespace tptio

#include "tptio/frontend/detector_factory.h"

#include <stdexcept>

#include "tptio/frontend/shi_tomasi.h"

// HOOK for ThermalPoint (issue 5): the ThermalPoint module adds the header
// src/tptio/frontend/thermalpoint_factory_hook.h declaring
//   namespace tptio { std::unique_ptr<Detector> makeThermalPointDetector(const DetectorFactoryOptions&); }
// (defined in its own thermalpoint*.cpp); this factory then offers "thermalpoint" automatically.
#if __has_include("tptio/frontend/thermalpoint_factory_hook.h")
#include "tptio/frontend/thermalpoint_factory_hook.h"
#define TPTIO_HAVE_THERMALPOINT 1
#endif

namespace tptio {

std::vector<std::string> detectorNames() {
  std::vector<std::string> names{"shi-tomasi"};
#ifdef TPTIO_HAVE_THERMALPOINT
  names.push_back("thermalpoint");
#endif
  return names;
}

std::unique_ptr<Detector> makeDetector(const std::string& name, const DetectorFactoryOptions& options) {
  if (name == "shi-tomasi" || name == "shitomasi" || name == "gftt") return std::make_unique<ShiTomasiDetector>(options.shi_tomasi);
#ifdef TPTIO_HAVE_THERMALPOINT
  if (name == "thermalpoint") return makeThermalPointDetector(options);
#endif
  std::string known;
  for (const auto& n : detectorNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown detector '" + name + "' (known: " + known + ")");
}

}  // namespace tptio

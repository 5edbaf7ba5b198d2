#pragma once
// Detector selection by name, for the frontend and the CLI.
#include <memory>
#include <string>
#include <vector>

#include "tptio/frontend/detector.h"
#include "tptio/frontend/shi_tomasi.h"

namespace tptio {

/// Options for detectors that need files (the ThermalPoint ONNX model). Empty: defaults.
struct DetectorFactoryOptions {
  std::string model_path;  ///< ThermalPoint .onnx (empty: the detector's default location)
  ShiTomasiConfig shi_tomasi;  ///< the Shi-Tomasi detector's parameters
  bool thermalpoint_half_resolution = false;  ///< ThermalPoint: infer on the image downsampled by 2
  int thermalpoint_threads = 0;  ///< ThermalPoint: cv::setNumThreads before inference (<= 0: keep)
};

/// "shi-tomasi" (default) and, once the ThermalPoint module provides it, "thermalpoint".
/// Throws std::invalid_argument for unknown names (listing the known ones).
std::unique_ptr<Detector> makeDetector(const std::string& name, const DetectorFactoryOptions& options = {});
std::vector<std::string> detectorNames();

}  // namespace tptio

#pragma once
// ThermalPoint (paper III-A) inference on cv::dnn: the ONNX graph ends at the 65 cell logits;
// the channel softmax, dustbin removal and depth-to-space are done here (OpenCV 4.6 cannot
// import DepthToSpace with dynamic sizes), then the shared nmsTopK (radius 8 by default),
// border removal, confidence threshold and top-k.
#include <string>

#include <opencv2/dnn.hpp>

#include "tptio/frontend/detector.h"

namespace tptio {

struct ThermalPointConfig {
  /// The .onnx model. Empty: defaultThermalPointModelPath() (models/thermalpoint.onnx found
  /// next to or above the executable, or in the working directory).
  std::string model_path;
  /// cv::setNumThreads() before each inference (a process-wide OpenCV setting); <= 0 keeps it.
  int threads = 0;
  /// Infer on the image downsampled by 2 (INTER_AREA); keypoints are mapped back to full size.
  bool half_resolution = false;
  /// Pixels with a probability below this are not candidates (keeps NMS cheap; the per-call
  /// DetectorOptions::threshold applies on top).
  float candidate_threshold = 1e-4f;
};

/// Searches models/thermalpoint.onnx in the directory of the running executable and up to five
/// of its parents, then in the current directory and its parents. Returns "" if not found.
std::string defaultThermalPointModelPath();

class ThermalPointDetector : public Detector {
 public:
  /// Throws InputError if the model file is missing or cannot be loaded.
  explicit ThermalPointDetector(const ThermalPointConfig& config = {});
  std::string name() const override { return "thermalpoint"; }

  /// image: CV_16UC1 or CV_8UC1, any size (padded to a multiple of 8 internally).
  /// Score = pixel probability in [0, 1]. opts.threshold is a minimum probability.
  std::vector<Keypoint> detect(const cv::Mat& image, const cv::Mat& mask,
                               const DetectorOptions& opts) override;

  /// Raw network output for a normalized CV_32FC1 input whose size is a multiple of 8:
  /// a 3-d CV_32F blob 65 x H/8 x W/8.
  cv::Mat logits(const cv::Mat& normalized);

  /// Probability heatmap (CV_32FC1) of the network input size (image size, or half of it with
  /// half_resolution), before NMS.
  cv::Mat heatmap(const cv::Mat& image);

  const std::string& modelPath() const { return model_path_; }
  const ThermalPointConfig& config() const { return config_; }

 private:
  ThermalPointConfig config_;
  std::string model_path_;
  cv::dnn::Net net_;
};

/// Softmax over the 65 channels of each cell, dustbin dropped, depth-to-space (channel k is
/// pixel (k / 8, k % 8) of the cell): logits 65 x Hc x Wc -> CV_32FC1 (8 Hc) x (8 Wc).
cv::Mat cellLogitsToHeatmap(const cv::Mat& logits);

}  // namespace tptio

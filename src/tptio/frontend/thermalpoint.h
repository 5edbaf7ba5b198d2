#pragma once
// ThermalPoint (paper III-A) inference on cv::dnn: the ONNX graph ends at the 65 cell logits;
// the channel softmax, dustbin removal and depth-to-space are done here (OpenCV 4.6 cannot
// import DepthToSpace with dynamic sizes), then the shared nmsTopK (radius 8 by default),
// border removal, confidence threshold and top-k.
//
// detect() decodes sparsely: a cell whose probability bound 1 / (1 + exp(dustbin - max of the
// 64 pixel logits)) is below the threshold cannot hold a candidate and is skipped (exact, the
// threshold test is on the probability); only the other cells get the softmax, and only their
// pixels above the threshold become candidates, in the row-major order of the dense heatmap so
// that equal scores tie the same way. The dense path (heatmap(), reference_postprocess) gives
// the same keypoints and is kept as the reference.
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
  /// The previous dense post-processing: the whole heatmap, a scan of every pixel and
  /// nmsTopKOccupancyMap. Same keypoints, slower; for tests and `tptio bench detectors`.
  bool reference_postprocess = false;
  /// Run the first layer (3x3 convolution of the 1-channel input + ReLU) in C++ and the rest
  /// of the graph, rebuilt layer by layer from the same ONNX file, in cv::dnn: OpenCV 4.6's
  /// convolution is ~4x less efficient with one input channel (a third of the forward time at
  /// 640x512). Logits equal to the whole graph's within float rounding (~1e-6). Used only when
  /// the graph is the expected chain of convolutions / ReLUs, else the whole graph runs.
  bool split_stem = true;
  /// Sub-pixel keypoints: after NMS each kept point moves to the centre of its peak's
  /// probability mass, by this many mean-shift steps over a window of half the NMS radius
  /// (ALIKE's keypoint soft-argmax, without its temperature); a point that lands within 1 px of a
  /// better one is dropped (the same peak). Off (0) or NMS radius < 2: the brightest pixel's
  /// centre. The Eq. 1 heatmap is a blob ~3 px wide whose brightest pixel moves when the view
  /// warps. A point moves at most ~half the NMS radius, which can take it out of the detection
  /// mask or into the border band; the feature manager checks its free mask again.
  int subpixel_iterations = 3;
};

/// Stage times of the last detect() call and how much the decoder skipped (decode and NMS
/// summed over the top-k threshold ladder of detect(); cells / candidates of its last step). Stages: 0 half-
/// resolution resize + percentile normalization + padding, 1 cv::dnn forward to the 65 cell
/// logits, 2 decode (softmax, dustbin, depth-to-space, threshold -> candidates), 3 NMS + top-k
/// + the sub-pixel refinement.
struct ThermalPointTimings {
  enum Stage { kNormalize = 0, kForward, kDecode, kNms, kStages };
  double wall_ms[kStages] = {0, 0, 0, 0};  ///< steady clock
  double cpu_ms[kStages] = {0, 0, 0, 0};   ///< process CPU time (sums the threads of cv::dnn)
  int cells = 0;            ///< cells of the network output
  int cells_decoded = 0;    ///< cells not skipped by the probability bound (all in the reference)
  int candidates = 0;       ///< pixels at or above the threshold, input to NMS
};

/// Searches models/thermalpoint.onnx in the directory of the running executable and up to five
/// of its parents, then in the current directory and its parents. Returns "" if not found.
std::string defaultThermalPointModelPath();

class ThermalPointDetector : public Detector {
 public:
  /// Throws InputError if the model file is missing or cannot be loaded.
  explicit ThermalPointDetector(const ThermalPointConfig& config = {});
  std::string name() const override { return "thermalpoint"; }

  /// image: CV_16UC1 or CV_8UC1, or CV_32FC1 counts (normalized as normalizeForNetwork does),
  /// any size (padded to a multiple of 8 internally).
  /// Score = pixel probability in [0, 1]. opts.threshold is a minimum probability.
  std::vector<Keypoint> detect(const cv::Mat& image, const cv::Mat& mask,
                               const DetectorOptions& opts) override;
  bool takesFloat() const override { return true; }

  /// Raw network output for a normalized CV_32FC1 input whose size is a multiple of 8:
  /// a 3-d CV_32F blob 65 x H/8 x W/8.
  cv::Mat logits(const cv::Mat& normalized);

  /// Probability heatmap (CV_32FC1) of the network input size (image size, or half of it with
  /// half_resolution), before NMS.
  cv::Mat heatmap(const cv::Mat& image);

  const std::string& modelPath() const { return model_path_; }
  /// True when the stem runs in C++ and the rest of the graph in a second cv::dnn net.
  bool stemSplit() const { return !body_.empty(); }
  const ThermalPointConfig& config() const { return config_; }
  const ThermalPointTimings& lastTimings() const { return timings_; }

 private:
  /// Network input: resized (half resolution), normalized, padded to a multiple of 8.
  /// *valid = the size before padding.
  cv::Mat networkInput(const cv::Mat& image, cv::Size* valid);
  /// Forward pass; the returned blob (1 x 65 x Hc x Wc) is owned by the network until the next call.
  cv::Mat forward(const cv::Mat& padded);
  /// Candidates >= thr from the logits (m64_ filled), skipping cells by the probability bound;
  /// returns the number of cells evaluated.
  int decodeCandidates(const float* L, int hc, int wc, cv::Size valid, float thr, std::vector<Keypoint>* cand);
  /// Sub-pixel refinement of `kept` from the logits L (65 x hc x wc; see subpixel_iterations).
  void refineSubpixel(const float* L, int hc, int wc, cv::Size valid, int nms_radius, int image_width,
                      int image_height, std::vector<Keypoint>* kept);
  std::vector<Keypoint> detectReference(const cv::Mat& image, const cv::Mat& mask, const DetectorOptions& opts);
  /// Reads the stem weights and builds body_ when the graph allows it (see split_stem).
  bool splitStem();
  void stemForward(const cv::Mat& padded);
  /// The stem and the following depthwise stride-2 convolution + ReLU fused (fused_dw_).
  void stemDepthwiseForward(const cv::Mat& padded);

  ThermalPointConfig config_;
  std::string model_path_;
  cv::dnn::Net net_;
  ThermalPointTimings timings_;
  int stem_channels_ = 0;
  std::vector<float> stem_w_, stem_b_;  // channels x 9 (3x3, row-major), channels
  bool fused_dw_ = false;               // the depthwise conv after the stem runs in C++ too
  std::vector<float> dw_w_, dw_b_;      // its weights (channels x 9) and biases
  cv::dnn::Net body_;                   // the graph after the stem; empty: net_ runs it all
  cv::Mat stem_in_, stem_out_;          // padded (deinterleaved) input, body input 1 x C x h x w
  cv::Mat half_, norm_, padded_;        // input buffers, reused across calls
  std::vector<float> m64_, probs_;  // decoder scratch, reused across calls
  std::vector<int> live_;
  std::vector<float> cell_probs_;          // refineSubpixel: 64 probabilities per cell, filled lazily
  std::vector<unsigned char> cell_done_;   // ... and which cells are filled
};

/// Softmax over the 65 channels of each cell, dustbin dropped, depth-to-space (channel k is
/// pixel (k / 8, k % 8) of the cell): logits 65 x Hc x Wc -> CV_32FC1 (8 Hc) x (8 Wc).
cv::Mat cellLogitsToHeatmap(const cv::Mat& logits);

}  // namespace tptio

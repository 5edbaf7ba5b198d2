// `tptio detect --image FILE [--detector NAME] [--max N] [--nms R] [--out kps.csv] [--viz out.png]`
//
// Detects keypoints on one 8- or 16-bit image of any size with ThermalPoint or a classical
// baseline (all through the shared nmsTopK). The csv has the header `x,y,score`, pixel
// coordinates of the input image, best first. `--nms 1 --max 5000` returns (nearly) every
// candidate so that an external evaluation can apply its own NMS and top-k. Without --out the
// csv goes to stdout. Exit code 2 on a missing/unreadable image, a bad option or model.
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/image_io.h"
#include "tptio/frontend/baseline_detectors.h"
#include "tptio/frontend/image_normalization.h"
#include "tptio/frontend/thermalpoint.h"

namespace tptio::app {
namespace {

struct DetectArgs {
  std::string image, detector = "thermalpoint", out, viz, model;
  int max_keypoints = 500, nms = 8, border = 4, threads = 0;
  float threshold = 0.f;
  bool half = false;
};

std::unique_ptr<Detector> makeNamedDetector(const DetectArgs& a) {
  if (a.detector == "thermalpoint") {
    ThermalPointConfig c;
    c.model_path = a.model;
    c.threads = a.threads;
    c.half_resolution = a.half;
    return std::make_unique<ThermalPointDetector>(c);
  }
  try {
    return makeBaselineDetector(a.detector);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--detector: ") + e.what() + " or thermalpoint");
  }
}

int runDetect(const DetectArgs& a) {
  LoadedImage li = loadImage(a.image, /*to_gray=*/true);
  if (!li.ok()) throw InputError(li.error);
  if (li.image.depth() != CV_8U && li.image.depth() != CV_16U)
    throw InputError(where(a.image, 0, "expected an 8- or 16-bit image, got " + imageFormatOf(li.image, a.image).describe()));
  if (li.converted_to_gray) TPTIO_LOG(Info) << a.image << ": converted to one channel";
  auto det = makeNamedDetector(a);
  DetectorOptions opts;
  opts.max_keypoints = a.max_keypoints;
  opts.nms_radius = a.nms;
  opts.border = a.border;
  opts.threshold = a.threshold;
  const auto kps = det->detect(li.image, cv::Mat(), opts);
  TPTIO_LOG(Info) << det->name() << ": " << kps.size() << " keypoints on " << imageFormatOf(li.image, a.image).describe();

  std::ofstream file;
  if (!a.out.empty()) {
    file.open(a.out);
    if (!file) throw InputError(where(a.out, 0, "cannot write"));
  }
  std::ostream& os = a.out.empty() ? std::cout : file;
  os << "x,y,score\n";
  for (const auto& k : kps) os << k.x << ',' << k.y << ',' << k.score << '\n';

  if (!a.viz.empty()) {
    // Visualization only: the documented 8-bit stretch of the input (image_normalization.h).
    cv::Mat v;
    cv::cvtColor(to8BitStretch(li.image), v, cv::COLOR_GRAY2BGR);
    for (const auto& k : kps) cv::circle(v, cv::Point(cvRound(k.x), cvRound(k.y)), 3, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
    if (!cv::imwrite(a.viz, v)) throw InputError(where(a.viz, 0, "cannot write image"));
  }
  return kExitOk;
}

}  // namespace

void addDetect(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<DetectArgs>();
  auto* sub = app.add_subcommand("detect", "detect keypoints on one 8- or 16-bit image");
  sub->add_option("--image", a->image, "input image (8- or 16-bit, any size)")->required();
  sub->add_option("--detector", a->detector, "thermalpoint | harris | gftt | fast | orb | sift")->capture_default_str();
  sub->add_option("--max", a->max_keypoints, "top-k after NMS (<= 0: all)")->capture_default_str();
  sub->add_option("--nms", a->nms, "NMS radius in pixels (1: keep nearly every candidate)")->capture_default_str();
  sub->add_option("--border", a->border, "drop keypoints closer than this to the edge")->capture_default_str();
  sub->add_option("--threshold", a->threshold, "minimum score (ThermalPoint: probability)")->capture_default_str();
  sub->add_option("--model", a->model, "ThermalPoint ONNX model (default: models/thermalpoint.onnx)");
  sub->add_option("--threads", a->threads, "OpenCV threads for inference (0: OpenCV default)")->capture_default_str();
  sub->add_flag("--half", a->half, "ThermalPoint: infer at half resolution");
  sub->add_option("--out", a->out, "csv output (x,y,score; default stdout)");
  sub->add_option("--viz", a->viz, "write a visualization PNG");
  reg.push_back({sub, [a] { return runDetect(*a); }});
}

}  // namespace tptio::app

// `tptio bench detectors --images DIR | --scenario NAME`: detector repeatability, FPN hit rate
// and inference time, one table row per detector.
//
// Repeatability follows SuperPoint's protocol: image A (a frame resized to 320x240) and B = A
// warped by a random homography H, each with its own photometric change (gain/offset jump,
// contrast, Gaussian noise, NUC-like level jump) plus the SAME column fixed-pattern noise (FPN
// is fixed to the sensor, so it does not move with the scene). Each detector keeps its top-k
// among the points visible in both images (masks), keypoints are warped by H (resp. H^-1), and
// a point counts as repeated when its nearest warped point of the other image is within eps:
// rep = (correct_A + correct_B) / (n_A + n_B). Setting (a), the paper's: top 500, NMS 8, eps 3;
// setting (b), SuperPoint/HPatches-like: top 300, NMS 4, eps 3.
// FPN hit rate (the paper's Fig. 7 test): strong column stripes are added to A, and the fraction
// of the top-500 detections within 2 px of a stripe is reported, next to the chance level (the
// fraction of the image's columns that lie within 2 px of a stripe).
// Equal count ("rep(a=)"): per pair, every detector's best k_common points of setting (a), k_common
// the fewest any detector delivered on that pair (A or B): a detector whose own threshold leaves
// it few points is then compared at the same count as the others (repeatability grows as the
// count shrinks).
// Frames: a folder (--images), or --scenario: --frames raw frames of a simulator scenario, evenly
// spaced over its default duration (frozen ones skipped), rendered in the process.
// Time: median ms of detect() (including normalization / 8-bit conversion, NMS) at 240x320
// and 640x512, single-threaded by default (--threads): wall time, and the process CPU time of
// the call ("cpu ms"), which on a loaded machine is close to the unloaded single-thread time
// (with --threads > 1 it sums over threads). The timing repetitions interleave the detectors, so
// a load change on the shared machine hits them alike. For ThermalPoint rows a second table
// gives the median stage CPU times of detect() (normalization, cv::dnn forward, decode = softmax /
// dustbin / depth-to-space / threshold, NMS + top-k) and how many cells the decoder evaluated;
// `thermalpoint-ref` runs the previous code (dense post-processing, the whole graph in cv::dnn;
// the same keypoints), `thermalpoint-nostem` the new post-processing without the C++ stem.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <random>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/image_io.h"
#include "tptio/frontend/baseline_detectors.h"
#include "tptio/frontend/thermalpoint.h"
#include "tptio/sim/scenario.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {
namespace {

namespace fs = std::filesystem;

struct BenchArgs {
  std::string images, scenario, detectors = "thermalpoint,thermalpoint-half,harris,gftt,fast,orb,sift", model, csv;
  int pairs_per_image = 1, max_images = 0, holdout_every = 0, time_reps = 15, threads = 1;
  int frames = 24;         ///< --scenario: frames rendered
  unsigned sim_seed = 1;   ///< --scenario: simulator seed
  int top_a = 500, top_b = 300;  ///< top-k of settings (a) and (b)
  unsigned seed = 1;
  double eps = 3.0;
  float tp_threshold = 0.01f;
};

struct Setting {
  const char* name;
  int top_k, nms;
};

struct Row {
  std::string label;
  std::unique_ptr<Detector> det;
  double rep[2] = {0, 0};
  int rep_n[2] = {0, 0};
  double kp_sum[2] = {0, 0};  ///< keypoints per image (A and B), for each setting
  double rep_equal = 0;       ///< setting (a) at the pair's common count
  int rep_equal_n = 0;
  double kp_equal_sum = 0;
  std::vector<Keypoint> last_a, last_b;  ///< this pair's setting-(a) points (best first)
  double fpn_hits = 0, fpn_total = 0, chance = 0;
  int chance_n = 0;
  std::vector<double> ms240, ms512, cpu240, cpu512;
  /// ThermalPoint stage CPU times per size (0: 240x320, 1: 640x512): normalize, forward, decode, nms
  std::vector<double> stage[2][4];
  std::vector<double> decoded_frac[2], candidates[2];
};

cv::Mat randomHomography(std::mt19937& g, int w, int h) {
  std::uniform_real_distribution<double> u(-1, 1);
  const double s = std::exp(u(g) * std::log(1.15)), a = u(g) * 15.0 * CV_PI / 180.0;
  const double tx = u(g) * 0.08 * w, ty = u(g) * 0.08 * h;
  std::vector<cv::Point2f> src{{0, 0}, {float(w), 0}, {float(w), float(h)}, {0, float(h)}}, dst;
  for (const auto& p : src) dst.emplace_back(p.x + float(u(g) * 0.08 * w), p.y + float(u(g) * 0.08 * h));
  cv::Mat P = cv::getPerspectiveTransform(src, dst);
  const double cx = w / 2.0, cy = h / 2.0;
  cv::Mat C = (cv::Mat_<double>(3, 3) << 1, 0, -cx, 0, 1, -cy, 0, 0, 1);
  cv::Mat R = (cv::Mat_<double>(3, 3) << s * std::cos(a), -s * std::sin(a), 0, s * std::sin(a), s * std::cos(a), 0, 0, 0, 1);
  cv::Mat T = (cv::Mat_<double>(3, 3) << 1, 0, cx + tx, 0, 1, cy + ty, 0, 0, 1);
  return T * R * C * P;
}

double robustContrast(const cv::Mat& f) {
  cv::Mat v = f.reshape(1, 1).clone();
  std::vector<float> x(v.begin<float>(), v.end<float>());
  std::nth_element(x.begin(), x.begin() + x.size() / 100, x.end());
  const double lo = x[x.size() / 100];
  std::nth_element(x.begin(), x.begin() + x.size() * 99 / 100, x.end());
  return std::max(1.0, x[x.size() * 99 / 100] - lo);
}

/// Column FPN fixed to the sensor: weak per-column offsets + a few stronger stripes.
cv::Mat columnFpn(std::mt19937& g, int w, int h, double contrast) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  cv::Mat col(1, w, CV_32F);
  for (int x = 0; x < w; ++x) col.at<float>(x) = float(n(g) * 0.01 * contrast);
  for (int k = 0; k < 8; ++k) {
    const int c = int(u(g) * w), wd = 1 + int(u(g) * 2);
    const double amp = (u(g) < 0.5 ? -1 : 1) * (0.02 + 0.04 * u(g)) * contrast;
    for (int x = c; x < std::min(w, c + wd); ++x) col.at<float>(x) += float(amp);
  }
  return cv::repeat(col, h, 1);
}

/// Photometric change in raw counts: gain/offset jump around the mean, optional NUC-like level
/// jump, Gaussian noise; then the sensor's FPN; back to 16 bit.
cv::Mat photometric(const cv::Mat& f, const cv::Mat& fpn, std::mt19937& g, double contrast, double strength) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n(0, 1);
  const double mean = cv::mean(f)[0];
  const double gain = std::exp((u(g) * 2 - 1) * std::log(1.4) * strength);
  const double offset = (u(g) * 2 - 1) * 0.3 * contrast * strength;
  cv::Mat out = (f - mean) * gain + mean + offset;
  if (u(g) < 0.3 * strength) {
    const int x0 = int(u(g) * f.cols);
    out.colRange(x0, f.cols) += (u(g) * 2 - 1) * 0.05 * contrast;
  }
  cv::Mat noise(f.size(), CV_32F);
  cv::randn(noise, 0, (0.005 + 0.015 * u(g)) * contrast * strength);
  out += noise + fpn;
  cv::Mat o16;
  out.convertTo(o16, CV_16U);
  return o16;
}

std::vector<cv::Point2f> warp(const std::vector<Keypoint>& k, const cv::Mat& H) {
  std::vector<cv::Point2f> p, q;
  for (const auto& x : k) p.emplace_back(x.x, x.y);
  if (!p.empty()) cv::perspectiveTransform(p, q, H);
  return q;
}

int countCorrect(const std::vector<cv::Point2f>& warped, const std::vector<Keypoint>& other, double eps) {
  int c = 0;
  for (const auto& p : warped) {
    double best = 1e30;
    for (const auto& o : other) best = std::min(best, double((p.x - o.x) * (p.x - o.x) + (p.y - o.y) * (p.y - o.y)));
    if (best <= eps * eps) ++c;
  }
  return c;
}

/// SuperPoint's repeatability of one pair: the points of each image whose nearest point of the
/// other, warped by H (B = H A), is within eps, over all points; ka and kb not both empty.
double repeatability(const std::vector<Keypoint>& ka, const std::vector<Keypoint>& kb, const cv::Mat& H,
                     const cv::Mat& Hinv, double eps) {
  const int ca = countCorrect(warp(ka, H), kb, eps), cb = countCorrect(warp(kb, Hinv), ka, eps);
  return double(ca + cb) / double(ka.size() + kb.size());
}

std::vector<fs::path> listImages(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(where(dir, 0, "--images: not a directory"));
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".tif" || ext == ".tiff" || ext == ".png" || ext == ".pgm" || ext == ".jpg") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(where(dir, 0, "--images: no .tif/.tiff/.png/.pgm/.jpg images"));
  return files;
}

double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

std::unique_ptr<Detector> makeRow(const std::string& token, const BenchArgs& a) {
  if (token.rfind("thermalpoint", 0) == 0) {
    ThermalPointConfig c;
    c.model_path = a.model;
    c.threads = a.threads;
    c.candidate_threshold = a.tp_threshold;
    std::string rest = token.substr(12);
    if (rest.rfind("-half", 0) == 0) {
      c.half_resolution = true;
      rest = rest.substr(5);
    }
    if (rest.rfind("-ref", 0) == 0) {
      c.reference_postprocess = true;
      rest = rest.substr(4);
    }
    if (rest.rfind("-nostem", 0) == 0) {
      c.split_stem = false;
      rest = rest.substr(7);
    }
    if (rest.rfind("-pix", 0) == 0) {
      c.subpixel_iterations = 0;
      rest = rest.substr(4);
    }
    if (rest.rfind("@", 0) == 0) c.model_path = rest.substr(1);
    else if (!rest.empty())
      throw InputError("--detectors: bad entry '" + token + "' (thermalpoint[-half][-ref|-nostem][-pix][@MODEL.onnx])");
    return std::make_unique<ThermalPointDetector>(c);
  }
  try {
    return makeBaselineDetector(token);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--detectors: ") + e.what());
  }
}

int runBench(const BenchArgs& a) {
  if (a.scenario.empty() == a.images.empty()) throw InputError("give either --images DIR or --scenario NAME");
  // The frames: files of a folder (loaded one at a time) or renders of a scenario.
  std::vector<fs::path> files;
  std::vector<cv::Mat> rendered;
  std::string source = a.images;
  if (!a.scenario.empty()) {
    if (a.frames < 1) throw InputError("--frames: at least 1");
    sim::SimConfig cfg = sim::scenarioConfig(a.scenario);
    cfg.seed = a.sim_seed;
    sim::Simulator simulator(cfg);
    const int n = simulator.frameCount();
    for (int i = 0; i < a.frames; ++i) {
      sim::SimFrame fr = simulator.frame(std::min(n - 1, static_cast<int>((i + 0.5) * n / a.frames)));
      if (!fr.frozen) rendered.push_back(fr.image);
    }
    source = "scenario " + a.scenario + " (seed " + std::to_string(a.sim_seed) + ")";
    TPTIO_LOG(Info) << "bench detectors: rendered " << rendered.size() << " frames of " << a.scenario;
  } else {
    files = listImages(a.images);
  }
  if (a.holdout_every > 1) {
    std::vector<fs::path> kept;
    for (size_t i = 0; i < files.size(); ++i)
      if (int(i % a.holdout_every) == a.holdout_every - 1) kept.push_back(files[i]);
    files = kept;
  }
  if (a.max_images > 0 && int(files.size()) > a.max_images) files.resize(a.max_images);
  if (a.threads > 0) cv::setNumThreads(a.threads);

  std::vector<Row> rows;
  std::stringstream ss(a.detectors);
  for (std::string tok; std::getline(ss, tok, ',');)
    if (!tok.empty()) {
      Row r;
      r.label = tok;
      r.det = makeRow(tok, a);
      rows.push_back(std::move(r));
    }

  const Setting settings[2] = {{"a", a.top_a, 8}, {"b", a.top_b, 4}};
  std::mt19937 g(a.seed);
  cv::Mat first640;
  int used = 0;
  const std::size_t n_sources = rendered.empty() ? files.size() : rendered.size();
  for (std::size_t src = 0; src < n_sources; ++src) {
    LoadedImage li;
    if (!rendered.empty()) {
      li.image = rendered[src];
    } else {
      li = loadImage(files[src].string(), true);
      if (!li.ok() || (li.image.depth() != CV_16U && li.image.depth() != CV_8U)) {
        TPTIO_LOG(Warn) << "skipping " << files[src] << ": " << (li.ok() ? "not 8/16-bit" : li.error);
        continue;
      }
    }
    ++used;
    if (first640.empty()) cv::resize(li.image, first640, cv::Size(640, 512), 0, 0, cv::INTER_AREA);
    cv::Mat img16, f;
    cv::resize(li.image, img16, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
    img16.convertTo(f, CV_32F);
    const double contrast = robustContrast(f);
    const int W = f.cols, Hh = f.rows;
    for (int pair = 0; pair < a.pairs_per_image; ++pair) {
      const cv::Mat H = randomHomography(g, W, Hh), Hinv = H.inv();
      cv::Mat fb;
      cv::warpPerspective(f, fb, H, f.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      const cv::Mat fpn = columnFpn(g, W, Hh, contrast);
      const cv::Mat A = photometric(f, fpn, g, contrast, 0.5), B = photometric(fb, fpn, g, contrast, 1.0);
      // visible-in-both masks: A pixels that land inside B, B pixels that come from inside A
      cv::Mat ones(f.size(), CV_8U, cv::Scalar(255)), maskB, maskA;
      cv::warpPerspective(ones, maskB, H, f.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
      cv::warpPerspective(ones, maskA, Hinv, f.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
      cv::erode(maskA, maskA, cv::Mat(), cv::Point(-1, -1), 2);
      cv::erode(maskB, maskB, cv::Mat(), cv::Point(-1, -1), 2);
      for (auto& r : rows) {
        for (int s = 0; s < 2; ++s) {
          DetectorOptions o;
          o.max_keypoints = settings[s].top_k;
          o.nms_radius = settings[s].nms;
          o.border = 4;
          const auto ka = r.det->detect(A, maskA, o), kb = r.det->detect(B, maskB, o);
          r.kp_sum[s] += 0.5 * double(ka.size() + kb.size());
          if (s == 0) {
            r.last_a = ka;
            r.last_b = kb;
          }
          if (ka.empty() && kb.empty()) {
            r.rep_n[s] += 1;  // counts as 0
            continue;
          }
          r.rep[s] += repeatability(ka, kb, H, Hinv, a.eps);
          r.rep_n[s] += 1;
        }
      }
      // Setting (a) at the pair's common count.
      std::size_t k_common = std::numeric_limits<std::size_t>::max();
      for (const auto& r : rows) k_common = std::min({k_common, r.last_a.size(), r.last_b.size()});
      for (auto& r : rows) {
        r.rep_equal_n += 1;
        r.kp_equal_sum += double(k_common);
        if (k_common == 0) continue;  // counts as 0
        const std::vector<Keypoint> ka(r.last_a.begin(), r.last_a.begin() + k_common),
            kb(r.last_b.begin(), r.last_b.begin() + k_common);
        r.rep_equal += repeatability(ka, kb, H, Hinv, a.eps);
      }
    }
    // FPN hit rate on A + strong column stripes
    {
      std::uniform_real_distribution<double> u(0, 1);
      cv::Mat stripes(1, W, CV_32F, cv::Scalar(0));
      std::vector<char> near(W, 0);
      for (int k = 0; k < 12; ++k) {
        const int c = 6 + int(u(g) * (W - 12)), wd = 1 + int(u(g) * 2);
        const double amp = (u(g) < 0.5 ? -1 : 1) * (0.04 + 0.06 * u(g)) * contrast;
        for (int x = c; x < std::min(W, c + wd); ++x) stripes.at<float>(x) += float(amp);
        for (int x = std::max(0, c - 2); x <= std::min(W - 1, c + wd - 1 + 2); ++x) near[x] = 1;
      }
      cv::Mat noisy = f + cv::repeat(stripes, Hh, 1), n16;
      noisy.convertTo(n16, CV_16U);
      int near_cols = 0;
      for (int x = 4; x < W - 4; ++x) near_cols += near[x];
      for (auto& r : rows) {
        DetectorOptions o;
        o.max_keypoints = 500;
        o.nms_radius = 8;
        o.border = 4;
        const auto k = r.det->detect(n16, cv::Mat(), o);
        for (const auto& p : k) r.fpn_hits += near[std::clamp(int(std::lround(p.x)), 0, W - 1)];
        r.fpn_total += double(k.size());
        r.chance += double(near_cols) / double(W - 8);
        r.chance_n += 1;
      }
    }
  }
  if (used == 0) throw InputError(rendered.empty() ? where(a.images, 0, "no readable 8/16-bit image")
                                                  : "--scenario: every rendered frame was frozen");
  // timing: repetitions interleave the detectors (load changes hit all alike); 2 warm-up rounds
  // per size
  {
    cv::Mat small;
    cv::resize(first640, small, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
    DetectorOptions o;
    o.max_keypoints = 500;
    o.nms_radius = 8;
    // sizes one after the other: a cv::dnn net re-plans its buffers when the input size changes
    for (int s = 0; s < 2; ++s) {
      for (int i = 0; i < a.time_reps + 2; ++i) {
        for (auto& r : rows) {
          const cv::Mat& im = s == 0 ? small : first640;
          const double c0 = processCpuMs();
          const auto t0 = std::chrono::steady_clock::now();
          r.det->detect(im, cv::Mat(), o);
          const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
          const double cpu = processCpuMs() - c0;
          if (i < 2) continue;
          (s == 0 ? r.ms240 : r.ms512).push_back(ms);
          (s == 0 ? r.cpu240 : r.cpu512).push_back(cpu);
          if (const auto* tp = dynamic_cast<const ThermalPointDetector*>(r.det.get())) {
            const ThermalPointTimings& t = tp->lastTimings();
            for (int k = 0; k < 4; ++k) r.stage[s][k].push_back(t.cpu_ms[k]);
            r.decoded_frac[s].push_back(double(t.cells_decoded) / std::max(1, t.cells));
            r.candidates[s].push_back(t.candidates);
          }
        }
      }
    }
  }
  std::ostringstream table;
  table << "detector benchmark: " << used << " images from " << source << ", " << a.pairs_per_image
        << " pair(s) each, seed " << a.seed << ", top-k (a) " << a.top_a << " / (b) " << a.top_b << ", eps " << a.eps << ", threads " << a.threads
        << ", ThermalPoint threshold " << a.tp_threshold << "\n";
  table << std::left << std::setw(34) << "detector" << std::right << std::setw(10) << "rep(a)" << std::setw(10)
        << "rep(b)" << std::setw(10) << "FPN hit" << std::setw(10) << "chance" << std::setw(12) << "ms 240x320"
        << std::setw(12) << "ms 640x512" << std::setw(12) << "cpu 240x320" << std::setw(12) << "cpu 640x512"
        << std::setw(9) << "kp(a)" << std::setw(9) << "kp(b)" << std::setw(10) << "rep(a=)" << std::setw(9) << "kp(a=)"
        << "\n";
  std::ofstream csv;
  if (!a.csv.empty()) {
    csv.open(a.csv);
    if (!csv) throw InputError(where(a.csv, 0, "cannot write"));
    csv << "detector,rep_a,rep_b,fpn_hit_rate,fpn_chance,ms_240x320,ms_640x512,cpu_ms_240x320,cpu_ms_640x512,kp_a,kp_b,"
           "rep_a_equal_count,kp_equal_count\n";
  }
  for (const auto& r : rows) {
    const double ra = r.rep[0] / std::max(1, r.rep_n[0]), rb = r.rep[1] / std::max(1, r.rep_n[1]);
    const double hit = r.fpn_hits / std::max(1.0, r.fpn_total), ch = r.chance / std::max(1, r.chance_n);
    const double m240 = median(r.ms240), m512 = median(r.ms512), c240 = median(r.cpu240), c512 = median(r.cpu512);
    table << std::left << std::setw(34) << r.label << std::right << std::fixed << std::setprecision(3)
          << std::setw(10) << ra << std::setw(10) << rb << std::setw(10) << hit << std::setw(10) << ch
          << std::setprecision(2) << std::setw(12) << m240 << std::setw(12) << m512 << std::setw(12) << c240
          << std::setw(12) << c512 << std::setprecision(0)
          << std::setw(9) << r.kp_sum[0] / std::max(1, r.rep_n[0]) << std::setw(9) << r.kp_sum[1] / std::max(1, r.rep_n[1])
          << std::setprecision(3) << std::setw(10) << r.rep_equal / std::max(1, r.rep_equal_n) << std::setprecision(0)
          << std::setw(9) << r.kp_equal_sum / std::max(1, r.rep_equal_n) << "\n";
    if (csv) csv << r.label << ',' << ra << ',' << rb << ',' << hit << ',' << ch << ',' << m240 << ',' << m512 << ',' << c240
                 << ',' << c512 << ','
                 << r.kp_sum[0] / std::max(1, r.rep_n[0]) << ',' << r.kp_sum[1] / std::max(1, r.rep_n[1]) << ','
                 << r.rep_equal / std::max(1, r.rep_equal_n) << ',' << r.kp_equal_sum / std::max(1, r.rep_equal_n) << '\n';
  }
  bool any_stage = false;
  for (const auto& r : rows) any_stage = any_stage || !r.stage[0][0].empty();
  if (any_stage) {
    table << "\nThermalPoint stages of detect() (median process CPU ms, top 500, NMS 8; decoded = share of cells "
             "the decoder evaluated, cand = candidates into NMS)\n";
    table << std::left << std::setw(34) << "detector / size" << std::right << std::setw(11) << "normalize"
          << std::setw(11) << "forward" << std::setw(11) << "decode" << std::setw(11) << "nms" << std::setw(11)
          << "total" << std::setw(10) << "decoded" << std::setw(9) << "cand" << "\n";
    for (const auto& r : rows) {
      if (r.stage[0][0].empty()) continue;
      for (int s = 0; s < 2; ++s) {
        table << std::left << std::setw(34) << (r.label + (s == 0 ? " 240x320" : " 640x512")) << std::right
              << std::fixed << std::setprecision(2);
        for (int k = 0; k < 4; ++k) table << std::setw(11) << median(r.stage[s][k]);
        table << std::setw(11) << median(s == 0 ? r.cpu240 : r.cpu512) << std::setw(10) << median(r.decoded_frac[s])
              << std::setprecision(0) << std::setw(9) << median(r.candidates[s]) << "\n";
      }
    }
  }
  std::cout << table.str();
  return kExitOk;
}

}  // namespace

void addBenchDetectors(CLI::App& bench, Registry& reg) {
  auto a = std::make_shared<BenchArgs>();
  auto* sub = bench.add_subcommand("detectors", "detector repeatability / FPN hit rate / time");
  sub->add_option("--images", a->images, "folder of 8/16-bit frames (e.g. ../shared/data/flir_adas_16bit)");
  sub->add_option("--scenario", a->scenario, "simulator scenario (tptio simulate --list): its frames instead of --images");
  sub->add_option("--frames", a->frames, "--scenario: frames rendered, evenly spaced over its default duration")->capture_default_str();
  sub->add_option("--sim-seed", a->sim_seed, "--scenario: simulator seed")->capture_default_str();
  sub->add_option("--detectors", a->detectors,
                  "comma list: thermalpoint[-half][-ref|-nostem][-pix][@MODEL.onnx] (-ref: the previous dense post-processing "
                  "and the whole graph in cv::dnn; -nostem: the new post-processing, the whole graph in cv::dnn), "
                  "harris, gftt, fast, orb, sift")->capture_default_str();
  sub->add_option("--model", a->model, "ThermalPoint model (default: models/thermalpoint.onnx)");
  sub->add_option("--pairs-per-image", a->pairs_per_image, "random homography pairs per image")->capture_default_str();
  sub->add_option("--max-images", a->max_images, "use at most this many images (0: all)")->capture_default_str();
  sub->add_option("--holdout-every", a->holdout_every,
                  "use only images i with i % N == N-1 (the frames training/ holds out with N=5; 0: all)")->capture_default_str();
  sub->add_option("--eps", a->eps, "correctness distance in pixels")->capture_default_str();
  sub->add_option("--top-a", a->top_a,
                  "top-k of setting (a) (the paper: 500); repeatability grows as a detector keeps fewer points, "
                  "so compare detectors at the same count")->capture_default_str();
  sub->add_option("--top-b", a->top_b, "top-k of setting (b)")->capture_default_str();
  sub->add_option("--seed", a->seed, "random seed")->capture_default_str();
  sub->add_option("--time-reps", a->time_reps, "timing repetitions")->capture_default_str();
  sub->add_option("--threads", a->threads, "OpenCV threads (cv::setNumThreads)")->capture_default_str();
  sub->add_option("--tp-threshold", a->tp_threshold,
                  "ThermalPoint minimum pixel probability (the paper picks a fixed threshold per detector)")
      ->capture_default_str();
  sub->add_option("--csv", a->csv, "also write the table as csv");
  reg.push_back({sub, [a] { return runBench(*a); }});
}

}  // namespace tptio::app

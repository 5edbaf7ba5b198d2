#include "tptio/data/image_io.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <filesystem>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tptio/core/error.h"

namespace tptio {
namespace fs = std::filesystem;

std::string ImageFormat::describe() const {
  std::string s = std::to_string(width) + "x" + std::to_string(height) + " " +
                  std::to_string(bit_depth) + "-bit";
  if (!file_type.empty()) s += " " + file_type;
  if (channels != 1) s += ", " + std::to_string(channels) + " channels";
  return s;
}

int bitDepthOf(const cv::Mat& image) {
  switch (image.depth()) {
    case CV_8U:
    case CV_8S: return 8;
    case CV_16U:
    case CV_16S:
    case CV_16F: return 16;
    case CV_32S:
    case CV_32F: return 32;
    case CV_64F: return 64;
    default: return 0;
  }
}

ImageFormat imageFormatOf(const cv::Mat& image, const std::string& path) {
  ImageFormat f;
  f.width = image.cols;
  f.height = image.rows;
  f.channels = image.channels();
  f.bit_depth = bitDepthOf(image);
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  f.file_type = ext;
  return f;
}

std::string unsupportedImageSignature(const unsigned char* head, std::size_t size) {
  const auto starts = [&](std::initializer_list<unsigned char> sig) {
    return size >= sig.size() && std::equal(sig.begin(), sig.end(), head);
  };
  if (starts({0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'})) return "";  // PNG
  if (starts({'I', 'I', '*', 0}) || starts({'M', 'M', 0, '*'}) ||       // TIFF
      starts({'I', 'I', '+', 0}) || starts({'M', 'M', 0, '+'}))         // BigTIFF
    return "";
  if (starts({0xff, 0xd8, 0xff})) return "";                           // JPEG
  if (starts({'B', 'M'})) return "";                                   // BMP
  if (size >= 2 && head[0] == 'P' && ((head[1] >= '1' && head[1] <= '7') || head[1] == 'f' || head[1] == 'F'))
    return "";  // PBM/PGM/PPM, PAM, PFM
  std::string hex;
  char b[4];
  for (std::size_t i = 0; i < std::min<std::size_t>(size, 8); ++i) {
    std::snprintf(b, sizeof b, "%02x", head[i]);
    hex += (i ? " " : "") + std::string(b);
  }
  return "unsupported image format: not PNG, TIFF, JPEG, PNM or BMP (first bytes " + (hex.empty() ? std::string("none") : hex) + ")";
}

LoadedImage loadImage(const std::string& path, bool to_gray) {
  LoadedImage out;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    out.error = path + ": image file does not exist";
    return out;
  }
  if (fs::file_size(path, ec) == 0) {
    out.error = path + ": image file is empty";
    return out;
  }
  {
    unsigned char head[16] = {0};
    std::ifstream in(path, std::ios::binary);
    in.read(reinterpret_cast<char*>(head), sizeof head);
    const std::string bad = unsupportedImageSignature(head, static_cast<std::size_t>(in.gcount()));
    if (!in.bad() && !bad.empty()) {
      out.error = path + ": " + bad;
      return out;
    }
  }
  try {
    out.image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    out.image.release();
    out.error = path + ": cannot decode image (" + e.what() + ")";
    return out;
  }
  if (out.image.empty()) {
    out.error = path + ": cannot decode image (corrupt, truncated or unsupported format)";
    return out;
  }
  if (to_gray && (out.image.channels() == 3 || out.image.channels() == 4)) {
    cv::Mat gray;
    cv::cvtColor(out.image, gray, out.image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    out.image = gray;
    out.converted_to_gray = true;
  }
  out.bit_depth = bitDepthOf(out.image);
  return out;
}

cv::Mat loadImageOrThrow(const std::string& path) {
  LoadedImage li = loadImage(path);
  if (!li.ok()) throw InputError(li.error);
  return li.image;
}

std::string checkImage(const cv::Mat& image, int expected_width, int expected_height,
                       int expected_bit_depth, bool require_single_channel) {
  if (image.empty()) return "image is empty";
  std::string what;
  auto add = [&](const std::string& s) { what += (what.empty() ? "" : "; ") + s; };
  if ((expected_width > 0 && image.cols != expected_width) ||
      (expected_height > 0 && image.rows != expected_height))
    add("image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + ", expected " +
        std::to_string(expected_width) + "x" + std::to_string(expected_height));
  const int depth = bitDepthOf(image);
  if (expected_bit_depth > 0 && depth != expected_bit_depth)
    add(std::to_string(depth) + "-bit, expected " + std::to_string(expected_bit_depth) + "-bit");
  if (require_single_channel && image.channels() != 1)
    add(std::to_string(image.channels()) + " channels, expected 1");
  return what;
}

}  // namespace tptio

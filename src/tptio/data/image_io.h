#pragma once
// Image file loading for the dataset readers: always cv::IMREAD_UNCHANGED, so 16-bit thermal
// frames stay CV_16UC1 (no silent 8-bit conversion).
#include <opencv2/core.hpp>

#include <string>

namespace tptio {

/// Size, channel count and bit depth of an image, plus the file type it came from.
struct ImageFormat {
  int width = 0;
  int height = 0;
  int channels = 0;
  int bit_depth = 0;       ///< bits per channel: 8, 16 (32 for float images)
  std::string file_type;   ///< lower-case file extension without the dot: "png", "tif", "tiff"

  bool valid() const { return width > 0 && height > 0 && channels > 0 && bit_depth > 0; }
  /// "752x480 8-bit png" (", 3 channels" appended when not 1).
  std::string describe() const;
};

/// Bits per channel of an OpenCV depth (CV_8U -> 8, CV_16U -> 16, CV_32F -> 32 ...).
int bitDepthOf(const cv::Mat& image);
/// Format of a loaded image; `path` gives the file type (may be empty).
ImageFormat imageFormatOf(const cv::Mat& image, const std::string& path = "");

/// Result of loading one image file. Loading never throws: a missing, unreadable or corrupt
/// (e.g. truncated) file gives ok() == false and `error` = "PATH: what is wrong", so that a
/// pipeline can log the message and skip the frame.
struct LoadedImage {
  cv::Mat image;           ///< as stored in the file (IMREAD_UNCHANGED), or single-channel if converted
  int bit_depth = 0;       ///< bits per channel of `image` (8 or 16 for EuRoC-style data)
  bool converted_to_gray = false;  ///< a 3/4-channel file was converted to one channel
  std::string error;       ///< empty on success

  bool ok() const { return error.empty() && !image.empty(); }
};

/// "" when the first bytes of an image file are those of a format tptio decodes (PNG, TIFF, JPEG,
/// PNM/PGM/PFM, BMP), else a description of what they are not. OpenCV's imread/imdecode pick a
/// decoder by signature alone, and some of the other decoders it is built with abort on
/// malformed input instead of failing (libgdcm asserts on a corrupt "DICM" file), so anything
/// else is refused before it reaches them.
std::string unsupportedImageSignature(const unsigned char* head, std::size_t size);

/// Loads with cv::IMREAD_UNCHANGED. `to_gray`: convert 3/4-channel images to one channel
/// (sets converted_to_gray; the bit depth is kept).
LoadedImage loadImage(const std::string& path, bool to_gray = false);
/// Same, but throws InputError("PATH: what is wrong") when the file cannot be loaded.
cv::Mat loadImageOrThrow(const std::string& path);

/// Checks an image against an expected size and bit depth (0 = do not check that one) and a
/// single channel. Returns "" when it matches, else what is wrong, e.g.
/// "image is 640x512, expected 752x480; 16-bit, expected 8-bit".
std::string checkImage(const cv::Mat& image, int expected_width, int expected_height,
                       int expected_bit_depth, bool require_single_channel = true);

}  // namespace tptio

// libFuzzer harness: the image loader (data/image_io.h) and the bag CompressedImage decoder
// (decodeCompressedImage in data/rosbag_sequence.h), both over OpenCV's imread/imdecode with
// IMREAD_UNCHANGED. The loaders promise never to throw for a bad file (LoadedImage::ok() false);
// loadImageOrThrow turns that into InputError.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz_support.h"
#include "tptio/data/image_io.h"
#include "tptio/data/rosbag_sequence.h"

namespace {

// A LoadedImage must be consistent: ok() with a non-empty image and its bit depth, or an error.
void check(const tptio::LoadedImage& li, const char* what) {
  if (li.ok() && li.bit_depth != tptio::bitDepthOf(li.image)) {
    std::fprintf(stderr, "FINDING: %s: bit_depth %d but the image is %d-bit\n", what, li.bit_depth,
                 tptio::bitDepthOf(li.image));
    std::abort();
  }
  if (!li.ok() && li.error.empty() && !li.image.empty()) {
    std::fprintf(stderr, "FINDING: %s: not ok without an error message\n", what);
    std::abort();
  }
  if (li.ok()) {
    (void)tptio::imageFormatOf(li.image, "x.png").describe();
    (void)tptio::checkImage(li.image, 640, 512, 16);
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  tptio::fuzz::quietLogs();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = (tptio::fuzz::scratch() / "frame.png").string();
  tptio::fuzz::writeFile(path, data, size);

  tptio::fuzz::expectOnlyInputError("loadImage", [&] {
    check(tptio::loadImage(path, false), "loadImage");
    check(tptio::loadImage(path, true), "loadImage(to_gray)");
  });
  tptio::fuzz::expectOnlyInputError("loadImageOrThrow", [&] { (void)tptio::loadImageOrThrow(path); });
  tptio::fuzz::expectOnlyInputError("decodeCompressedImage", [&] {
    check(tptio::decodeCompressedImage("png", data, size, true, "fuzz:/cam0/image_raw#0"), "decodeCompressedImage");
  });
  return 0;
}

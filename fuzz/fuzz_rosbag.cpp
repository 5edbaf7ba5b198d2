// libFuzzer harness: the ROS1 bag reader (data/rosbag_sequence.h, over Debian's rosbag_storage).
//
// Each input is written as a .bag file and read as `tptio info` and `tptio run` read a bag: the
// magic check (isRosbagFile), the structural check (checkBagStructure), the topic summary (describeBagTopics -> readBagInfo), opening it as
// a sequence (RosbagSequence: topic choice, IMU messages, image header stamps), describing its
// streams, and decoding every frame (loadFrame, which must not throw for a bad message).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <string>

#include "fuzz_support.h"
#include "tptio/data/bag_check.h"
#include "tptio/data/dataset_info.h"
#include "tptio/data/rosbag_sequence.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  tptio::fuzz::quietLogs();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = (tptio::fuzz::scratch() / "input.bag").string();
  tptio::fuzz::writeFile(path, data, size);

  (void)tptio::isRosbagFile(path);
  // Opening a rosbag::Bag is slow (~50 ms: it sets up its encryptor plugin loader), and both
  // readers below run checkBagStructure first, so an input it rejects would only repeat that
  // InputError twice: stop here for those and spend the time on the inputs that get through.
  try {
    tptio::checkBagStructure(path);
  } catch (const tptio::InputError& e) {
    if (tptio::fuzz::verbose()) std::fprintf(stderr, "checkBagStructure: InputError: %s\n", e.what());
    return 0;
  }
  tptio::fuzz::expectOnlyInputError("describeBagTopics", [&] {
    std::ostringstream os;
    tptio::describeBagTopics(path, os);
  });
  tptio::fuzz::expectOnlyInputError("RosbagSequence", [&] {
    const tptio::RosbagSequence seq(path);
    std::ostringstream os;
    tptio::describeStreams(seq, {}, os);
    for (std::size_t i = 0; i < seq.frames().size(); ++i) {
      const tptio::LoadedImage li = seq.loadFrame(i);
      if (!li.ok()) (void)li.error.size();
    }
  });
  return 0;
}

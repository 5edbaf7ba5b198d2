// tptio convert INPUT OUTPUT: ROS1 bag <-> EuRoC/ASL folder (either direction; folder -> folder
// re-writes a clean copy with PNG frames). The direction follows OUTPUT: a name ending in ".bag"
// is written as a bag, anything else as a folder.
#include <filesystem>
#include <memory>
#include <string>

#include "tptio/app/command.h"
#include "tptio/app/progress.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/rosbag_sequence.h"
#include "tptio/data/sequence.h"

namespace tptio::app {

void addConvert(CLI::App& app, Registry& reg) {
  struct Opts {
    std::string input, output;
    SequenceOptions seq;
    BagWriteOptions bag;
    bool force = false;
  };
  auto o = std::make_shared<Opts>();
  auto* sub = app.add_subcommand(
      "convert",
      "convert between a ROS1 bag and an EuRoC/ASL folder (OUTPUT ending in .bag: write a bag; else a folder)");
  sub->add_option("input", o->input, "EuRoC/ASL folder or ROS1 bag")->required();
  sub->add_option("output", o->output, "output bag (*.bag) or folder (gets mav0/)")->required();
  sub->add_option("--image-topic", o->seq.image_topic, "camera topic of the input bag (default: the only one)");
  sub->add_option("--imu-topic", o->seq.imu_topic, "IMU topic of the input bag (default: the only one)");
  sub->add_option("--out-image-topic", o->bag.image_topic, "camera topic of the output bag")
      ->default_val(o->bag.image_topic);
  sub->add_option("--out-imu-topic", o->bag.imu_topic, "IMU topic of the output bag")->default_val(o->bag.imu_topic);
  sub->add_flag("--lz4", o->bag.lz4, "compress the output bag with LZ4");
  sub->add_flag("--force", o->force, "overwrite an existing output bag");

  reg.push_back({sub, [o] {
    namespace fs = std::filesystem;
    const std::unique_ptr<Sequence> seq = openSequence(o->input, o->seq);
    TPTIO_LOG(Info) << "input: " << seq->describe() << ": " << seq->frames().size() << " frames, "
                    << seq->imu().size() << " IMU samples";
    const bool to_bag = fs::path(o->output).extension() == ".bag";
    std::error_code ec;
    if (fs::equivalent(o->input, o->output, ec)) throw InputError(o->output + ": output is the input");
    Progress progress("convert", seq->frames().size());
    const auto tick = [&](std::size_t done, std::size_t) { progress.update(done); };
    ConvertStats st;
    if (to_bag) {
      if (fs::exists(o->output, ec) && !o->force)
        throw InputError(o->output + ": already exists (use --force to overwrite)");
      st = writeSequenceToBag(*seq, o->output, o->bag, tick);
    } else {
      st = writeSequenceToEuroc(*seq, o->output, tick);
    }
    progress.finish();
    TPTIO_LOG(Info) << "wrote " << o->output << ": " << st.frames_written << " frames, " << st.imu_written
                    << " IMU samples" << (st.ground_truth_written ? ", " + std::to_string(st.ground_truth_written) +
                                                                        " ground-truth poses"
                                                                  : std::string())
                    << (st.frames_skipped ? ", " + std::to_string(st.frames_skipped) + " frames skipped"
                                          : std::string());
    for (const auto& c : st.calibration_copied) TPTIO_LOG(Info) << "copied calibration " << c;
    if (to_bag && seq->hasGroundTruth())
      TPTIO_LOG(Warn) << "ground truth is not stored in the bag; keep " << seq->source()
                      << "/mav0/state_groundtruth_estimate0/data.csv for evaluation";
    return st.frames_written > 0 ? kExitOk : kExitBadInput;
  }});
}

}  // namespace tptio::app

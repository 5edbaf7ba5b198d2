#include "tptio/sim/sim_sequence.h"

#include <sstream>

namespace tptio::sim {

SimSequence::SimSequence(const SimConfig& config)
    : name_("sim:" + config.scenario), sim_(std::make_unique<Simulator>(config)) {
  imu_ = &sim_->imu();
  const Timestamp shift = fromSeconds(sim_->config().camera.timeshift_cam_imu);
  frames_.reserve(static_cast<std::size_t>(sim_->frameCount()));
  for (int k = 0; k < sim_->frameCount(); ++k) {
    FrameRef r;
    r.t_file = sim_->frameTime(k);
    r.t = r.t_file + shift;
    r.path = "sim#" + std::to_string(k);  // for messages only
    r.csv_line = k + 1;
    frames_.push_back(std::move(r));
  }
  stream_ = mergeStream(imu_->samples, frames_);
}

SimSequence::~SimSequence() = default;

std::string SimSequence::describe() const {
  const auto& c = sim_->config();
  std::ostringstream os;
  os << "simulated " << c.scenario << " in memory (" << c.camera.width << "x" << c.camera.height << " @ "
     << c.camera.rate_hz << " Hz, " << c.duration_s << " s, seed " << c.seed << ")";
  return os.str();
}

LoadedImage SimSequence::loadFrame(std::size_t i) const {
  if (i >= frames_.size()) throw std::out_of_range("SimSequence::loadFrame: index out of range");
  LoadedImage li;
  std::lock_guard<std::mutex> lock(mu_);
  li.image = sim_->frame(static_cast<int>(i)).image;
  li.bit_depth = 16;
  return li;
}

}  // namespace tptio::sim

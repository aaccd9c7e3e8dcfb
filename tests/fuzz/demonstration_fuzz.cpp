// libFuzzer target for the demonstration reader (io/demonstration.hpp): any byte string must parse or throw
// nodtamp::FileError. An accepted file must hold finite rigid poses for every listed frame at every step.
#include <nodtamp/skills/demonstration_file.hpp>

#include <sstream>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using nodtamp::fuzz::check;
  std::istringstream in(nodtamp::fuzz::as_string(data, size));
  try {
    const auto file = nodtamp::skills::read_demonstration(in, "fuzz");
    check(file.demonstration.rate_hz > 0.0);
    for (const auto& step : file.demonstration.steps) {
      check(step.world_T_ee_target.matrix().allFinite());
      check(step.gripper >= 0.0 && step.gripper <= 1.0);
      check(step.world_T_frames.size() <= file.frames.size());
      for (const auto& name : file.frames) check(step.world_T_frames.at(name).matrix().allFinite());
    }
    for (double q : file.start_configuration) check(std::isfinite(q));
  } catch (const nodtamp::FileError&) {
  }
  return 0;
}

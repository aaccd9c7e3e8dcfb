// libFuzzer target for the skill library reader (skills/skill_library.hpp): any byte string must parse or throw
// nodtamp::FileError. An accepted library must have per-step arrays of one length and finite values, and must
// survive a write/read round trip unchanged in shape.
#include <nodtamp/skills/skill_library.hpp>

#include <sstream>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using nodtamp::fuzz::check;
  std::istringstream in(nodtamp::fuzz::as_string(data, size));
  std::vector<nodtamp::skills::Skill> skills;
  try {
    skills = nodtamp::skills::read_skills(in, "fuzz");
  } catch (const nodtamp::FileError&) {
    return 0;
  }
  for (const auto& s : skills) {
    check(s.object_T_frame.size() == s.gripper.size() && s.object_T_ee.size() == s.gripper.size());
    check(s.object_cloud.allFinite());
    for (const auto& T : s.object_T_ee) check(T.matrix().allFinite());
  }
  // Names read as whitespace-free words, so whatever was read can be written back (or is rejected as a bad name,
  // e.g. an empty one, which the reader cannot produce).
  std::stringstream round_trip;
  try {
    nodtamp::skills::write_skills(round_trip, skills);
  } catch (const nodtamp::InvalidArgument&) {
    __builtin_trap();
  }
  const auto again = nodtamp::skills::read_skills(round_trip, "round trip");
  check(again.size() == skills.size());
  for (std::size_t i = 0; i < skills.size(); ++i) {
    check(again[i].size() == skills[i].size());
    check(again[i].object_cloud.cols() == skills[i].object_cloud.cols());
  }
  return 0;
}

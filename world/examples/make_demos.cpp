/// Generates the two scripted demonstrations on mug 0 and writes them to data/demos/ (or to argv[1]).
#include <iostream>

#include "nodtamp/world/demonstrations.hpp"

int main(int argc, char** argv) {
  using namespace nodtamp::world;
  const std::string dir = argc > 1 ? argv[1] : std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos";
  int rc = 0;
  for (DemoKind kind : {DemoKind::kRimToBin, DemoKind::kHandleToCabinet}) {
    const ScriptedDemo d = script_demonstration(kind, make_demo_scene(kind));
    std::cout << to_string(kind) << ": " << (d.ok ? "ok" : d.failure) << ", " << d.file.demonstration.steps.size()
              << " steps\n";
    if (!d.ok) {
      rc = 1;
      const auto& st = d.file.demonstration.steps;
      if (!st.empty()) std::cout << "  last recorded step: " << st.back().label << " ee " << st.back().world_T_frames.at("ee").translation().transpose() << "\n  q " << d.final_configuration.transpose() << "\n";
      continue;
    }
    nodtamp::skills::save_demonstration(dir + "/" + to_string(kind) + ".txt", d.file);
  }
  return rc;
}

// Recording a new demonstration and adding it to a skill library: a rim grasp of test mug 3 placed into a bin,
// in a new layout, scripted on the reference world's executor (the stand-in for teleoperation) and recorded at
// 20 Hz; saved in the demonstration format, loaded back, segmented into skills against the observed clouds,
// appended to the library built from data/demos, and the library saved and loaded again.
//
//   record_demo [--out DIR]      writes DIR/rim_grasp_mug3.txt and DIR/skill_library.txt
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>

#include "nodtamp/skills/demonstration_file.hpp"
#include "nodtamp/skills/skill_library.hpp"
#include "nodtamp/world/run_policy.hpp"

int main(int argc, char** argv) {
  using namespace nodtamp;
  std::string out_dir = ".";
  if (argc == 3 && !std::strcmp(argv[1], "--out")) out_dir = argv[2];
  else if (argc != 1) return std::fprintf(stderr, "usage: record_demo [--out DIR]\n"), 2;
  try {
    // 1. A new scene: test mug 3 turned by 0.6 rad at (0.55, -0.10), the bin at (0.45, 0.25).
    const world::DemoKind kind = world::DemoKind::kRimToBin;
    const world::DemoLayout layout{world::upright_pose(0.55, -0.10, 0.0, 0.6), world::upright_pose(0.45, 0.25, 0.0, 0.0)};
    const world::Scene scene = world::make_demo_scene(kind, world::reference_mug(3), layout);
    world::ScriptedDemo recorded = world::script_demonstration(kind, scene);
    if (!recorded.ok) return std::fprintf(stderr, "record_demo: the scripted demonstration failed: %s\n", recorded.failure.c_str()), 1;
    recorded.file.demonstration.name = "rim_grasp_mug3";  // skill names are "<demonstration>/<segment>"
    std::printf("Recorded '%s': %zu steps at %.0f Hz, frames:", recorded.file.demonstration.name.c_str(),
                recorded.file.demonstration.steps.size(), recorded.file.demonstration.rate_hz);
    for (const auto& f : recorded.file.frames) std::printf(" %s", f.c_str());
    std::printf("\n");

    // 2. Save, load back, compare.
    const std::string demo_path = out_dir + "/rim_grasp_mug3.txt";
    skills::save_demonstration(demo_path, recorded.file);
    const skills::DemonstrationFile loaded = skills::load_demonstration(demo_path);
    double worst = 0.0;
    for (std::size_t i = 0; i < loaded.demonstration.steps.size(); ++i)
      worst = std::max(worst, (loaded.demonstration.steps[i].world_T_ee_target.matrix() -
                               recorded.file.demonstration.steps[i].world_T_ee_target.matrix()).cwiseAbs().maxCoeff());
    std::printf("Saved %s and loaded it back: %zu steps, largest pose difference %.1e\n", demo_path.c_str(),
                loaded.demonstration.steps.size(), worst);
    std::string labels;
    for (std::size_t i = 0; i < loaded.demonstration.steps.size(); ++i)
      if (i == 0 || loaded.demonstration.steps[i].label != loaded.demonstration.steps[i - 1].label)
        labels += " " + loaded.demonstration.steps[i].label;
    std::printf("Labels in order:%s\n", labels.c_str());

    // 3. Skills: segment against the clouds the cameras see in the demonstration scene at step 0.
    const world::ObservationSettings observation;
    std::map<std::string, descriptor::Points> clouds;
    for (const auto& c : world::observe(scene.world, observation))
      if (c.world_points.cols() > 0) clouds[c.name] = c.world_points;
    std::map<std::string, std::string> categories = loaded.categories;
    for (const auto& b : scene.world.bodies) categories.emplace(b.name, world::category_name(b.category));
    const auto new_skills = skills::segment(loaded.demonstration, clouds, categories);

    // 4. The library: the skills of data/demos plus the new ones; save and load.
    auto library = world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", observation);
    const std::size_t before = library.size();
    library.insert(library.end(), new_skills.begin(), new_skills.end());
    const std::string library_path = out_dir + "/skill_library.txt";
    skills::save_skills(library_path, library);
    const auto reloaded = skills::load_skills(library_path);
    std::printf("Skill library: %zu skills from data/demos + %zu new = %zu, saved to %s and loaded back (%zu skills):\n",
                before, new_skills.size(), library.size(), library_path.c_str(), reloaded.size());
    for (const auto& s : reloaded)
      std::printf("  %-28s %-6s object %-4s (%s) frame %-8s %3zu steps, %4ld cloud points\n", s.name.c_str(),
                  s.label.c_str(), s.object.c_str(), s.category.c_str(), s.frame.c_str(), s.size(),
                  static_cast<long>(s.object_cloud.cols()));
    return reloaded.size() == library.size() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "record_demo: %s\n", e.what());
    return 1;
  }
}

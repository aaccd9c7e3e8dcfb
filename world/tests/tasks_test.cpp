#include <gtest/gtest.h>

#include <limits>
#include <sstream>

#include "nodtamp/skills/demonstration_file.hpp"
#include "nodtamp/world/tasks.hpp"

using namespace nodtamp;
using namespace nodtamp::world;

TEST(Tasks, MugSetsDrawOtherMugsOfTheFamily) {
  // Mug set s draws its test mugs from 9s+1..9s+9, and the bodies are those mugs.
  TaskSettings other;
  other.mug_set = 2;
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    const Task a = make_task(TaskKind::kTableClear, seed), b = make_task(TaskKind::kTableClear, seed, other);
    ASSERT_EQ(a.mug_indices.size(), b.mug_indices.size());
    EXPECT_NE(a.mug_indices, b.mug_indices);
    for (std::size_t i = 0; i < a.mug_indices.size(); ++i) {
      EXPECT_TRUE(b.mug_indices[i] >= 19 && b.mug_indices[i] <= 27);
      const Body& mug = b.scene.world.body(i == 0 ? "mug_a" : "mug_b");
      ASSERT_TRUE(mug.mug.has_value());
      EXPECT_EQ(mug.mug->height, reference_mug(b.mug_indices[i]).height);
    }
    const Executor ex(b.scene.world, robot::PandaArm(), b.scene.start);
    EXPECT_TRUE(ex.ok()) << "seed " << seed << ": " << ex.failure_message();
  }
}

TEST(Tasks, WiderMugSpreadDrawsWiderShapes) {
  // spread 1 is the family bit for bit; spread 1.5 reaches beyond its ranges (bottom radius 33-47 mm, height
  // 75-115 mm) and every draw is a valid mug; the tasks' bodies are those mugs, in collision-free layouts.
  for (std::uint64_t seed = 1; seed < 10; ++seed) {
    const MugParameters a = sample_mug_parameters(seed), b = sample_mug_parameters(seed, 1.0);
    EXPECT_EQ(a.bottom_radius, b.bottom_radius);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.handle_height, b.handle_height);
  }
  double min_radius = 1.0, max_radius = 0.0, min_height = 1.0, max_height = 0.0;
  for (std::uint64_t seed = 1; seed < 400; ++seed) {
    const MugParameters m = sample_mug_parameters(seed, 1.5);
    EXPECT_NO_THROW(validate(m));
    EXPECT_EQ(m.bottom_radius, sample_mug_parameters(seed, 1.5).bottom_radius) << "not deterministic";
    min_radius = std::min(min_radius, m.bottom_radius);
    max_radius = std::max(max_radius, m.bottom_radius);
    min_height = std::min(min_height, m.height);
    max_height = std::max(max_height, m.height);
  }
  EXPECT_LT(min_radius, 0.033);
  EXPECT_GT(max_radius, 0.047);
  EXPECT_GE(min_radius, 0.0295);
  EXPECT_LE(max_radius, 0.0505);
  EXPECT_LT(min_height, 0.075);
  EXPECT_GT(max_height, 0.115);
  TaskSettings wide;
  wide.mug_spread = 1.5;
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    const Task t = make_task(TaskKind::kMugInsertion, seed, wide);
    const Body& mug = t.scene.world.body("mug");
    ASSERT_TRUE(mug.mug.has_value());
    EXPECT_EQ(mug.mug->height, sample_mug_parameters(static_cast<std::uint64_t>(t.mug_indices[0]), 1.5).height);
    const Executor ex(t.scene.world, robot::PandaArm(), t.scene.start);
    EXPECT_TRUE(ex.ok()) << "seed " << seed << ": " << ex.failure_message();
  }
  EXPECT_THROW(sample_mug_parameters(1, 0.0), InvalidArgument);
  EXPECT_THROW(sample_mug_parameters(1, 1.6), InvalidArgument);
  wide.mug_spread = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(make_task(TaskKind::kMugPicking, 0, wide), InvalidArgument);
}

TEST(Tasks, SeededCollisionFreeAndDeterministic) {
  for (TaskKind k : {TaskKind::kMugPicking, TaskKind::kMugInsertion, TaskKind::kTableClear, TaskKind::kTableClearHard}) {
    for (std::uint64_t seed = 0; seed < 5; ++seed) {
      const Task a = make_task(k, seed), b = make_task(k, seed);
      ASSERT_EQ(a.scene.world.bodies.size(), b.scene.world.bodies.size());
      for (std::size_t i = 0; i < a.scene.world.bodies.size(); ++i)
        EXPECT_EQ(a.scene.world.bodies[i].world_T_body.matrix(), b.scene.world.bodies[i].world_T_body.matrix());
      for (int m : a.mug_indices) EXPECT_TRUE(m >= 1 && m <= 9);
      for (const auto& g : a.goals) {
        EXPECT_GE(a.scene.world.index_of(g.object), 0);
        if (!g.target.empty()) {
          EXPECT_GE(a.scene.world.index_of(g.target), 0);
        }
      }
      const Executor ex(a.scene.world, robot::PandaArm(), a.scene.start);
      EXPECT_TRUE(ex.ok()) << to_string(k) << " seed " << seed << ": " << ex.failure_message();
      // the goals do not hold at the start
      EXPECT_FALSE(evaluate(a, ex).success);
      // no two bodies overlap at the start: no mug vertex lies inside another body
      for (const auto& m : a.scene.world.bodies) {
        if (!m.mug) continue;
        for (const auto& o : a.scene.world.bodies) {
          if (&o == &m || o.category == Category::kTable) continue;
          for (std::size_t v = 0; v < m.mesh.vertices.size(); v += 7)
            EXPECT_FALSE(o.inside(m.world_T_body * m.mesh.vertices[v], 1e-4)) << m.name << " in " << o.name;
        }
      }
    }
  }
  EXPECT_NE(make_task(TaskKind::kTableClear, 1).scene.world.body("mug_a").world_T_body.matrix(),
            make_task(TaskKind::kTableClear, 2).scene.world.body("mug_a").world_T_body.matrix());
}

TEST(Predicates, InBinOnConstructedStates) {
  World w;
  w.add(make_table());
  const Body bin = make_bin("bin", {}, upright_pose(0.5, 0.3, 0.0, 0.4));
  w.add(bin);
  const double floor = bin.interior.lo.z();
  Body m = make_mug("mug", reference_mug(3), bin.world_T_body * upright_pose(0.01, -0.02, floor, 1.0));
  m.support = "bin";
  w.add(m);
  std::string why;
  EXPECT_TRUE(mug_in(w, "mug", "bin", 0.17, &why)) << why;
  w.body("mug").resting = RestingState::kToppled;
  EXPECT_FALSE(mug_in(w, "mug", "bin", 0.17, &why));
  w.body("mug").resting = RestingState::kResting;
  w.body("mug").world_T_body = bin.world_T_body * upright_pose(0.08, 0.0, floor, 0.0);  // through the wall
  EXPECT_FALSE(mug_in(w, "mug", "bin", 0.17, &why));
  EXPECT_NE(why.find("sticks out"), std::string::npos) << why;
  w.body("mug").world_T_body = bin.world_T_body * upright_pose(0.0, 0.0, floor, 0.0) *
                               se3::make_pose(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix(), Eigen::Vector3d::Zero());
  EXPECT_FALSE(mug_in(w, "mug", "bin", 0.17, &why));
  w.body("mug").world_T_body = upright_pose(0.3, -0.2, 0.0, 0.0);
  w.body("mug").support = "table";
  EXPECT_FALSE(mug_in(w, "mug", "bin", 0.17, &why));
}

TEST(Predicates, InCabinetAndLifted) {
  const MugParameters mp = reference_mug(5);
  World w;
  w.add(make_table());
  const Body cab = make_cabinet("cabinet", cabinet_for_mug(mp), upright_pose(0.7, 0.0, 0.0, 0.2));
  w.add(cab);
  const double shelf = cab.interior.lo.z();
  Body m = make_mug("mug", mp, cab.world_T_body * upright_pose(0.5 * cab.interior.hi.x(), 0.0, shelf, std::numbers::pi));
  m.support = "cabinet";
  w.add(m);
  std::string why;
  EXPECT_TRUE(mug_in(w, "mug", "cabinet", 0.17, &why)) << why;
  // half out of the opening
  w.body("mug").world_T_body = cab.world_T_body * upright_pose(0.0, 0.0, shelf, std::numbers::pi);
  EXPECT_FALSE(mug_in(w, "mug", "cabinet", 0.17, &why));
  // lifted: held and high enough
  w.body("mug").world_T_body = upright_pose(0.5, 0.0, 0.15, 0.0);
  EXPECT_TRUE(mug_lifted(w, "mug", std::string("mug"), 0.10, &why)) << why;
  EXPECT_FALSE(mug_lifted(w, "mug", std::nullopt, 0.10, &why));
  w.body("mug").world_T_body = upright_pose(0.5, 0.0, 0.05, 0.0);
  EXPECT_FALSE(mug_lifted(w, "mug", std::string("mug"), 0.10, &why));
}

TEST(DemonstrationFile, RoundTripAndClearErrors) {
  skills::DemonstrationFile f = skills::load_demonstration(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos/rim_grasp_to_bin.txt");
  ASSERT_GT(f.demonstration.steps.size(), 100u);
  EXPECT_EQ(f.start_configuration.size(), 7u);
  EXPECT_EQ(f.categories.at("mug"), "mug");
  std::stringstream ss;
  skills::write_demonstration(ss, f);
  const std::string text = ss.str();
  std::istringstream in(text);
  const skills::DemonstrationFile g = skills::read_demonstration(in);
  ASSERT_EQ(g.demonstration.steps.size(), f.demonstration.steps.size());
  for (std::size_t i = 0; i < g.demonstration.steps.size(); ++i) {
    EXPECT_LT(se3::distance(g.demonstration.steps[i].world_T_ee_target, f.demonstration.steps[i].world_T_ee_target).translation, 1e-12);
    EXPECT_EQ(g.demonstration.steps[i].label, f.demonstration.steps[i].label);
  }
  auto error_of = [](const std::string& s) {
    std::istringstream is(s);
    try {
      skills::read_demonstration(is, "x.txt");
    } catch (const FileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // truncated: cut in the middle of the steps
  EXPECT_NE(error_of(text.substr(0, text.size() / 2)).find("x.txt:"), std::string::npos);
  EXPECT_NE(error_of(text.substr(0, text.size() / 2)).find("fields"), std::string::npos);
  EXPECT_NE(error_of(text.substr(0, text.rfind("end"))).find("end of file"), std::string::npos);
  EXPECT_NE(error_of("hello 1\n").find("not a demonstration"), std::string::npos);
  std::string bad = text;
  bad.replace(bad.find("transit mug ee 1 ") + 17, 1, "x");
  EXPECT_NE(error_of(bad).find("not a"), std::string::npos) << error_of(bad);
  EXPECT_THROW(skills::load_demonstration("/nonexistent/demo.txt"), FileError);
}

TEST(Tasks, CabinetTasksAreSolvableByTheDemonstratedHandleGraspAndInsertion) {
  // With the check (the default), every cabinet task's mug can be grasped by its true handle grasp and inserted as
  // demonstrated; without it, some layouts cannot (the check discriminates: it is not always true).
  TaskSettings unchecked;
  unchecked.require_reachable_insertion = false;
  int unreachable_without = 0;
  for (TaskKind k : {TaskKind::kMugInsertion, TaskKind::kTableClearHard}) {
    for (std::uint64_t seed = 1000; seed < 1012; ++seed) {
      const Task t = make_task(k, seed);
      const std::string mug = t.goals.front().object;
      EXPECT_TRUE(cabinet_insertion_reachable(t.scene.world.body(mug), t.scene.world.body("cabinet"),
                                              t.scene.world.body("table"), t.scene.world.bodies_of(Category::kBin)))
          << to_string(k) << " seed " << seed;
      const Task u = make_task(k, seed, unchecked);
      unreachable_without += !cabinet_insertion_reachable(u.scene.world.body(mug), u.scene.world.body("cabinet"), u.scene.world.body("table"));
    }
  }
  EXPECT_GT(unreachable_without, 0);
  // A cabinet far out of the arm's reach fails the check.
  const Task t = make_task(TaskKind::kMugInsertion, 1000);
  Body far = t.scene.world.body("cabinet");
  far.world_T_body.translation() += Eigen::Vector3d(1.0, 0.0, 0.0);
  EXPECT_FALSE(cabinet_insertion_reachable(t.scene.world.body("mug"), far, t.scene.world.body("table")));
  EXPECT_THROW(cabinet_insertion_reachable(t.scene.world.body("table"), far, t.scene.world.body("table")), InvalidArgument);
  EXPECT_THROW(cabinet_insertion_reachable(t.scene.world.body("mug"), t.scene.world.body("cabinet"), t.scene.world.body("table"),
                                           {nullptr}),
               InvalidArgument);
}

TEST(Tasks, AFixtureInTheWayOfTheHandleGraspFailsTheReachabilityCheck) {
  // Fixtures other than the cabinet count (a plan cannot move them): a slab at the handle's height across the mug's
  // place turns a reachable layout into an unreachable one.
  const Task t = make_task(TaskKind::kMugInsertion, 1000);
  const Body& mug = t.scene.world.body("mug");
  ASSERT_TRUE(cabinet_insertion_reachable(mug, t.scene.world.body("cabinet"), t.scene.world.body("table")));
  Body slab = t.scene.world.body("table");
  slab.name = "slab";
  slab.world_T_body.translation().z() += mug.mug->handle_height;
  EXPECT_FALSE(cabinet_insertion_reachable(mug, t.scene.world.body("cabinet"), t.scene.world.body("table"), {&slab}));
}

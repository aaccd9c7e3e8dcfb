// Uses the installed physics headers: a table and a mug as a MuJoCo model, the arm held still for a tenth of a
// second. Exits non-zero when the model does not build or the arm does not hold.
#include <nodtamp/world/physics/mujoco_executor.hpp>

#include <cstdio>

int main() {
  using namespace nodtamp;
  world::World w;
  w.add(world::make_table());
  w.add(world::make_mug("mug", world::reference_mug(0), world::upright_pose(0.5, 0.0, 0.0, 0.0)));
  world::physics::PhysicsExecutor ex(w, robot::PandaArm(), robot::PandaArm::ready());
  const bool held = ex.hold(0.1);
  std::printf("consumer_physics: %d geoms, held the arm for %.2f s: %s\n", ex.model().model->ngeom, ex.simulated_time(),
              held ? "ok" : ex.failure_message().c_str());
  return held ? 0 : 1;
}

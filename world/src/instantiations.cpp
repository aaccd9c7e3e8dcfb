// The world library: the trial instantiations declared in nodtamp/world/instantiations.hpp, compiled once for
// every world test, example and harness (the planner's come from libnodtamp_instances).
#include "nodtamp/world/instantiations.hpp"

namespace nodtamp {
NODTAMP_WORLD_INSTANTIATIONS()
}  // namespace nodtamp

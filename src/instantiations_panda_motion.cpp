// libnodtamp_instances, part "motion": the explicit instantiations NODTAMP_PANDA_MOTION_INSTANTIATIONS
// declared in nodtamp/instantiations/panda.hpp, compiled once.
#include "nodtamp/instantiations/panda_motion.hpp"

namespace nodtamp {
NODTAMP_PANDA_MOTION_INSTANTIATIONS()
}  // namespace nodtamp

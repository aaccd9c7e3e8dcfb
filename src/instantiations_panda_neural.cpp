// libnodtamp_instances, part "neural": the explicit instantiations NODTAMP_PANDA_NEURAL_POLICY_INSTANTIATIONS
// declared in nodtamp/instantiations/panda.hpp, compiled once.
#include "nodtamp/instantiations/panda.hpp"

namespace nodtamp {
NODTAMP_PANDA_NEURAL_POLICY_INSTANTIATIONS()
}  // namespace nodtamp

// The umbrella header alone with an empty main: what including all of the core costs (benchmarks/compile_cost.sh).
#include <nodtamp/nodtamp.hpp>
int main() { return 0; }

#!/usr/bin/env bash
# What nodtamp's headers cost a user to compile: CPU seconds and peak memory of g++ -O3 on
#   - every core header alone, with an empty main (the cost of including it),
#   - benchmarks/compile_cost/umbrella.cpp (nodtamp/nodtamp.hpp alone),
#   - benchmarks/compile_cost/ik_scene_rrt.cpp (IK, the scene and RRT-Connect for PandaArm), header-only and
#     against the explicit instantiations of libnodtamp_instances (-DNODTAMP_USE_INSTANTIATIONS).
# Prints a markdown table. CPU time (user + sys) is what a build pays; run on a quiet machine for wall times.
#   benchmarks/compile_cost.sh [--headers] [cxx=g++]
# Without --headers only the two user files are measured (about a minute).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
per_header=0
if [[ "${1:-}" == "--headers" ]]; then per_header=1; shift; fi
cxx="${1:-g++}"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
flags=(-std=c++20 -O3 -DNDEBUG -I"$root/include" -I"$root/world/include" -isystem /usr/include/eigen3)
measure() {  # measure <label> <source> [extra flags...]
  local label="$1" source="$2"; shift 2
  /usr/bin/time -f "%U %S %M" -o "$work/time" "$cxx" "${flags[@]}" "$@" -c "$source" -o "$work/out.o"
  awk -v label="$label" '{ printf "| %s | %.1f | %.0f |\n", label, $1 + $2, $3 / 1024 }' "$work/time"
}
echo "| file | CPU s | peak MB |"
echo "|---|---|---|"
measure "umbrella nodtamp/nodtamp.hpp, empty main" "$root/benchmarks/compile_cost/umbrella.cpp"
measure "IK + scene + RRT-Connect for PandaArm, header-only" "$root/benchmarks/compile_cost/ik_scene_rrt.cpp"
measure "IK + scene + RRT-Connect for PandaArm, with nodtamp/instantiations/panda_motion.hpp" \
  "$root/benchmarks/compile_cost/ik_scene_rrt.cpp" -DNODTAMP_USE_INSTANTIATIONS
if ((per_header)); then
  (cd "$root/include" && find nodtamp -name '*.hpp' | sort) | while read -r header; do
    printf '#include <%s>\nint main() { return 0; }\n' "$header" > "$work/one.cpp"
    measure "$header" "$work/one.cpp"
  done
fi

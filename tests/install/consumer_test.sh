#!/usr/bin/env bash
# Installs nodtamp from the build tree into a temporary prefix, then builds and runs consumer projects against it:
# one that uses the core only (and checks that it brings no FCL, NLopt or world), one that loads a URDF arm through
# the urdf component and nodtamp_DATA_DIR, one that uses the world component, one that uses the physics component
# (when the package was built with MuJoCo), and one that asks for a component that does not exist and must fail with
# a message naming it.
set -euo pipefail
build_dir="$1"; source_dir="$2"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
here="$source_dir/tests/install"
cmake --install "$build_dir" --prefix "$work/prefix" > "$work/install.log"
test -f "$work/prefix/lib/cmake/nodtamp/nodtampConfigVersion.cmake"
test -f "$work/prefix/include/nodtamp/world/run_policy.hpp"
for project in consumer_core consumer_urdf consumer_world; do
  cmake -S "$here/$project" -B "$work/$project" -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release \
    -DNODTAMP_DEMOS_DIR="$work/prefix/share/nodtamp/demos" > "$work/$project.configure.log"
  cmake --build "$work/$project" -j2 > "$work/$project.build.log"
  "$work/$project/$project"
done
if [ -f "$work/prefix/lib/cmake/nodtamp/nodtamp_physicsTargets.cmake" ]; then
  cmake -S "$here/consumer_physics" -B "$work/consumer_physics" -DCMAKE_PREFIX_PATH="$work/prefix" \
    -DCMAKE_BUILD_TYPE=Release > "$work/consumer_physics.configure.log"
  cmake --build "$work/consumer_physics" -j2 > "$work/consumer_physics.build.log"
  "$work/consumer_physics/consumer_physics"
fi
if cmake -S "$here/consumer_bad_component" -B "$work/bad" -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/bad.log" 2>&1; then
  echo "consumer_test: a missing component configured without error" >&2; exit 1
fi
grep -q "has no component 'gazebo'" "$work/bad.log" || { cat "$work/bad.log" >&2; exit 1; }
echo "consumer_test: core, urdf, world, physics (when built) and a missing component behave as documented"

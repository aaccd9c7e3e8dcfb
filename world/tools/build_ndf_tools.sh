#!/bin/sh
# Builds world/tools/make_ndf_dataset (header-only nodtamp + Eigen; no CMake target, so examples/tests are untouched).
#   world/tools/build_ndf_tools.sh [output_dir=build-world/tools]
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-"$here/../build-world/tools"}
mkdir -p "$out"
${CXX:-g++} -std=c++20 -O2 -DNDEBUG -Wall -Wextra -Wpedantic -Wshadow -Werror -I"$here/include" -I"$here/../include" -I/usr/include/eigen3 \
  "$here/tools/make_ndf_dataset.cpp" -o "$out/make_ndf_dataset"
echo "$out/make_ndf_dataset"

// libFuzzer target for the mesh and point-cloud readers (io/mesh.hpp). The first byte picks the reader (mod 3:
// OBJ, STL, PLY), the rest is the file. Any input must parse or throw nodtamp::FileError. An accepted mesh has
// finite vertices and triangle indices inside [0, vertex count); an accepted PLY cloud is finite.
#include <nodtamp/io/mesh.hpp>

#include "fuzz_support.hpp"

namespace {

void check_mesh(const nodtamp::io::Mesh& mesh) {
  using nodtamp::fuzz::check;
  check(mesh.vertices.cols() > 0 && mesh.triangles.cols() > 0);
  check(mesh.vertices.allFinite());
  check(mesh.triangles.minCoeff() >= 0 && mesh.triangles.maxCoeff() < mesh.vertices.cols());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string body = nodtamp::fuzz::as_string(data + 1, size - 1);
  try {
    switch (data[0] % 3) {
      case 0: check_mesh(nodtamp::io::parse_obj(body, "fuzz.obj")); break;
      case 1: check_mesh(nodtamp::io::parse_stl(body, "fuzz.stl")); break;
      default: nodtamp::fuzz::check(nodtamp::io::parse_ply_points(body, "fuzz.ply").allFinite()); break;
    }
  } catch (const nodtamp::FileError&) {
  }
  return 0;
}

// OBJ, STL and PLY readers: good files parse exactly; malformed ones give clear errors.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "nodtamp/io/mesh.hpp"

namespace {

using namespace nodtamp;

void expect_error(const std::function<void()>& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "accepted; expected an error containing: " << fragment;
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

const char* kCubeObj = R"(# a unit square split into two triangles, and a quad fan-triangulated
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
f 1/1 2 3
f -4 -2 -1
f 1 2 3 4
)";

TEST(Obj, ParsesVerticesFacesAndNegativeIndices) {
  const io::Mesh m = io::parse_obj(kCubeObj);
  EXPECT_EQ(m.vertices.cols(), 4);
  ASSERT_EQ(m.triangles.cols(), 4);
  EXPECT_EQ(m.triangles.col(1), Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(m.triangles.col(3), Eigen::Vector3i(0, 2, 3));
}

TEST(Obj, MalformedFilesGetClearErrors) {
  expect_error([] { io::parse_obj("v 0 0\n"); }, "line 1: a vertex needs x y z");
  expect_error([] { io::parse_obj("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"); }, "not finite");
  expect_error([] { io::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"); }, "does not exist");
  expect_error([] { io::parse_obj("v 0 0 0\nv 1 0 0\nf 1 2\n"); }, "needs 3 vertices");
  expect_error([] { io::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 x 3\n"); }, "bad face index");
  expect_error([] { io::parse_obj(""); }, "no vertices");
  expect_error([] { io::parse_obj("v 0 0 0\n"); }, "no faces");
  expect_error([] { io::load_obj("/nonexistent.obj"); }, "cannot open OBJ");
  // A directory opens as a stream on Linux: it is named, not read as an empty or endless file.
  expect_error([] { io::load_obj(std::filesystem::temp_directory_path().string()); }, "is a directory");
  expect_error([] { io::load_stl(std::filesystem::temp_directory_path().string()); }, "is a directory");
}

std::string binary_stl(const std::vector<std::array<float, 9>>& tris, int declared = -1) {
  std::string out(80, ' ');
  const std::uint32_t n = declared < 0 ? static_cast<std::uint32_t>(tris.size()) : static_cast<std::uint32_t>(declared);
  out.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : tris) {
    const float normal[3] = {0, 0, 1};
    out.append(reinterpret_cast<const char*>(normal), 12);
    out.append(reinterpret_cast<const char*>(t.data()), 36);
    out.append(2, '\0');
  }
  return out;
}

TEST(Stl, ParsesBinaryAndAscii) {
  const io::Mesh b = io::parse_stl(binary_stl({{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 1, 1, 0, 1, 0, 1, 1}}));
  EXPECT_EQ(b.triangles.cols(), 2);
  EXPECT_EQ(b.vertices.col(4), Eigen::Vector3d(1, 0, 1));
  const io::Mesh a = io::parse_stl("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                   "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  EXPECT_EQ(a.triangles.cols(), 1);
  EXPECT_EQ(a.vertices.col(1), Eigen::Vector3d(1, 0, 0));
}

TEST(Stl, MalformedFilesGetClearErrors) {
  expect_error([] { io::parse_stl("abc"); }, "too short");
  expect_error([] { io::parse_stl(binary_stl({{0, 0, 0, 1, 0, 0, 0, 1, 0}}, 1000000)); }, "declares 1000000 triangles");
  const float inf = std::numeric_limits<float>::infinity();
  expect_error([&] { io::parse_stl(binary_stl({{0, 0, 0, inf, 0, 0, 0, 1, 0}})); }, "non-finite");
  expect_error([] { io::parse_stl("solid t\nvertex 0 0 0\nvertex 1 0 0\n"); }, "fewer than 3");
  expect_error([] { io::parse_stl(binary_stl({})); }, "no triangles");
}

TEST(Ply, ParsesAsciiAndBinaryWithExtraProperties) {
  const auto ascii = io::parse_ply_points(
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nend_header\n0 1 2 255\n3 4 5 0\n");
  ASSERT_EQ(ascii.cols(), 2);
  EXPECT_EQ(ascii.col(1), Eigen::Vector3d(3, 4, 5));
  std::string bin = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\nproperty uchar tag\n"
                    "property double y\nproperty double z\nend_header\n";
  for (double v : {1.0, 2.0, 3.0}) {
    bin.append(reinterpret_cast<const char*>(&v), 8);
    if (v == 1.0) bin.push_back('\x07');
  }
  for (double v : {4.0, 5.0, 6.0}) {
    bin.append(reinterpret_cast<const char*>(&v), 8);
    if (v == 4.0) bin.push_back('\x07');
  }
  const auto binary = io::parse_ply_points(bin);
  ASSERT_EQ(binary.cols(), 2);
  EXPECT_EQ(binary.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(binary.col(1), Eigen::Vector3d(4, 5, 6));
}

TEST(Ply, MalformedFilesGetClearErrors) {
  expect_error([] { io::parse_ply_points("obj\n"); }, "no 'ply' magic");
  expect_error([] { io::parse_ply_points("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"); }, "end_header");
  expect_error([] { io::parse_ply_points("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n"); },
               "need x, y and z");
  expect_error([] {
    io::parse_ply_points("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                         "property float z\nend_header\n0 0 0\n1 1\n");
  }, "truncated");
  expect_error([] {
    io::parse_ply_points("ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nproperty float x\n"
                         "property float y\nproperty float z\nend_header\nabc");
  }, "truncated");
  expect_error([] {
    io::parse_ply_points("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                         "property float z\nend_header\n0 inf 0\n");
  }, "not finite");
  expect_error([] { io::load_ply_points("/nonexistent.ply"); }, "cannot open PLY");
}

}  // namespace

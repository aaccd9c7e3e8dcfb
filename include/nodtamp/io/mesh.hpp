#pragma once
/// @file mesh.hpp
/// Objects from files: triangle meshes from OBJ (v / f records; polygons fan-triangulated; v, v/vt, v/vt/vn,
/// v//vn and negative indices) and STL (ASCII or binary), point clouds from PLY (ascii, binary_little_endian and
/// binary_big_endian; vertex x, y, z as float or double, other vertex properties skipped; other elements after the
/// vertices ignored). Every reader checks counts against the data, indices against the vertex count, and values
/// for finiteness, and throws nodtamp::FileError naming the source and the problem; it never crashes or
/// allocates more than the file can hold.

#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"

namespace nodtamp::io {

struct Mesh {
  Eigen::Matrix3Xd vertices;   ///< one column per vertex (metres, the file's frame)
  Eigen::Matrix3Xi triangles;  ///< one column per triangle: vertex indices, counter-clockwise seen from outside
};

namespace detail_mesh {

[[noreturn]] inline void fail(const std::string& source, const std::string& what) {
  throw FileError(source + ": " + what);
}

inline double parse_double(const std::string& token, const std::string& source, int line) {
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (token.empty() || end == token.c_str() || *end != '\0')
    fail(source, "line " + std::to_string(line) + ": expected a number, found '" + token + "'");
  if (!std::isfinite(v)) fail(source, "line " + std::to_string(line) + ": value is not finite");
  return v;
}

inline Mesh to_mesh(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& f) {
  Mesh m;
  m.vertices.resize(3, static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) m.vertices.col(static_cast<Eigen::Index>(i)) = v[i];
  m.triangles.resize(3, static_cast<Eigen::Index>(f.size()));
  for (std::size_t i = 0; i < f.size(); ++i) m.triangles.col(static_cast<Eigen::Index>(i)) = f[i];
  return m;
}

template <class T>
T load_scalar(const unsigned char* p, bool big_endian) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

}  // namespace detail_mesh

/// Parses OBJ text.
inline Mesh parse_obj(const std::string& text, const std::string& source = "<obj>") {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string tag;
    if (!(ls >> tag)) continue;
    if (tag == "v") {
      std::string x, y, z;
      if (!(ls >> x >> y >> z)) detail_mesh::fail(source, "line " + std::to_string(number) + ": a vertex needs x y z");
      vertices.emplace_back(detail_mesh::parse_double(x, source, number), detail_mesh::parse_double(y, source, number),
                            detail_mesh::parse_double(z, source, number));
    } else if (tag == "f") {
      std::vector<int> idx;
      std::string token;
      while (ls >> token) {
        const std::string head = token.substr(0, token.find('/'));
        char* end = nullptr;
        const long k = std::strtol(head.c_str(), &end, 10);
        if (head.empty() || *end != '\0' || k == 0)
          detail_mesh::fail(source, "line " + std::to_string(number) + ": bad face index '" + token + "'");
        const long n = static_cast<long>(vertices.size());
        const long zero_based = k > 0 ? k - 1 : n + k;
        if (zero_based < 0 || zero_based >= n)
          detail_mesh::fail(source, "line " + std::to_string(number) + ": face index " + std::to_string(k) +
                                        " refers to a vertex that does not exist (" + std::to_string(n) + " so far)");
        idx.push_back(static_cast<int>(zero_based));
      }
      if (idx.size() < 3) detail_mesh::fail(source, "line " + std::to_string(number) + ": a face needs 3 vertices");
      for (std::size_t i = 1; i + 1 < idx.size(); ++i) triangles.emplace_back(idx[0], idx[i], idx[i + 1]);
    }
    // vt, vn, o, g, s, usemtl, mtllib: not needed for geometry
  }
  if (vertices.empty()) detail_mesh::fail(source, "no vertices");
  if (triangles.empty()) detail_mesh::fail(source, "no faces");
  return detail_mesh::to_mesh(vertices, triangles);
}

inline Mesh load_obj(const std::string& path) { return parse_obj(nodtamp::detail::read_file(path, "OBJ"), "'" + path + "'"); }

/// Parses STL bytes, binary or ASCII (ASCII when it starts with "solid" and is not exactly a binary file's size).
inline Mesh parse_stl(const std::string& bytes, const std::string& source = "<stl>") {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  const bool binary_size_matches = [&] {
    if (bytes.size() < 84) return false;
    const auto n = detail_mesh::load_scalar<std::uint32_t>(reinterpret_cast<const unsigned char*>(bytes.data()) + 80, false);
    return bytes.size() == 84 + 50ull * n;
  }();
  if (bytes.rfind("solid", 0) == 0 && !binary_size_matches) {
    std::istringstream in(bytes);
    std::string token;
    int corner = 0;
    while (in >> token) {
      if (token != "vertex") continue;
      std::string x, y, z;
      if (!(in >> x >> y >> z)) detail_mesh::fail(source, "truncated vertex");
      vertices.emplace_back(detail_mesh::parse_double(x, source, 0), detail_mesh::parse_double(y, source, 0),
                            detail_mesh::parse_double(z, source, 0));
      if (++corner == 3) {
        const int b = static_cast<int>(vertices.size()) - 3;
        triangles.emplace_back(b, b + 1, b + 2);
        corner = 0;
      }
    }
    if (corner != 0) detail_mesh::fail(source, "a facet has fewer than 3 vertices");
  } else {
    if (bytes.size() < 84) detail_mesh::fail(source, "too short for a binary STL (" + std::to_string(bytes.size()) + " bytes)");
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
    const auto n = detail_mesh::load_scalar<std::uint32_t>(p + 80, false);
    if (bytes.size() != 84 + 50ull * n)
      detail_mesh::fail(source, "binary STL declares " + std::to_string(n) + " triangles, which needs " +
                                    std::to_string(84 + 50ull * n) + " bytes, but the file has " + std::to_string(bytes.size()));
    for (std::uint32_t t = 0; t < n; ++t) {
      const unsigned char* rec = p + 84 + 50ull * t + 12;  // skip the normal
      for (int c = 0; c < 3; ++c) {
        Eigen::Vector3d v;
        for (int a = 0; a < 3; ++a) v[a] = detail_mesh::load_scalar<float>(rec + 12 * c + 4 * a, false);
        if (!v.allFinite()) detail_mesh::fail(source, "triangle " + std::to_string(t) + " has a non-finite vertex");
        vertices.push_back(v);
      }
      const int b = static_cast<int>(3 * t);
      triangles.emplace_back(b, b + 1, b + 2);
    }
  }
  if (triangles.empty()) detail_mesh::fail(source, "no triangles");
  return detail_mesh::to_mesh(vertices, triangles);
}

inline Mesh load_stl(const std::string& path) { return parse_stl(nodtamp::detail::read_file(path, "STL"), "'" + path + "'"); }

/// Parses a PLY file's vertices as a 3 x N point cloud.
inline Eigen::Matrix3Xd parse_ply_points(const std::string& bytes, const std::string& source = "<ply>") {
  const std::size_t header_end = bytes.find("end_header");
  if (bytes.rfind("ply", 0) != 0) detail_mesh::fail(source, "not a PLY file (no 'ply' magic)");
  if (header_end == std::string::npos) detail_mesh::fail(source, "no 'end_header'");
  std::size_t body = bytes.find('\n', header_end);
  if (body == std::string::npos) detail_mesh::fail(source, "truncated after 'end_header'");
  ++body;
  std::istringstream header(bytes.substr(0, header_end));
  std::string line, format;
  long long vertex_count = -1;
  bool in_vertex = false, seen_vertex = false;
  struct Property { std::string type, name; };
  std::vector<Property> props;
  while (std::getline(header, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "format") ls >> format;
    else if (tag == "element") {
      std::string name;
      long long count = -1;
      ls >> name >> count;
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (count < 0) detail_mesh::fail(source, "bad vertex count");
        vertex_count = count;
        seen_vertex = true;
      } else if (!seen_vertex) {
        detail_mesh::fail(source, "elements before 'vertex' are not supported");
      }
    } else if (tag == "property" && in_vertex) {
      Property p;
      ls >> p.type;
      if (p.type == "list") detail_mesh::fail(source, "list properties on vertices are not supported");
      ls >> p.name;
      props.push_back(p);
    }
  }
  if (vertex_count < 0) detail_mesh::fail(source, "no vertex element");
  auto size_of = [&](const std::string& t) -> int {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    detail_mesh::fail(source, "unknown property type '" + t + "'");
  };
  int ix = -1, iy = -1, iz = -1;
  for (int i = 0; i < static_cast<int>(props.size()); ++i) {
    if (props[static_cast<std::size_t>(i)].name == "x") ix = i;
    if (props[static_cast<std::size_t>(i)].name == "y") iy = i;
    if (props[static_cast<std::size_t>(i)].name == "z") iz = i;
  }
  if (ix < 0 || iy < 0 || iz < 0) detail_mesh::fail(source, "vertices need x, y and z properties");
  Eigen::Matrix3Xd points;
  if (format == "ascii") {
    std::istringstream in(bytes.substr(body));
    std::vector<double> row(props.size());
    std::vector<Eigen::Vector3d> pts;
    for (long long i = 0; i < vertex_count; ++i) {
      for (std::size_t k = 0; k < props.size(); ++k) {
        std::string token;
        if (!(in >> token)) detail_mesh::fail(source, "truncated: vertex " + std::to_string(i) + " of " + std::to_string(vertex_count));
        row[k] = detail_mesh::parse_double(token, source, 0);
      }
      pts.emplace_back(row[static_cast<std::size_t>(ix)], row[static_cast<std::size_t>(iy)], row[static_cast<std::size_t>(iz)]);
    }
    points.resize(3, static_cast<Eigen::Index>(pts.size()));
    for (std::size_t i = 0; i < pts.size(); ++i) points.col(static_cast<Eigen::Index>(i)) = pts[i];
  } else if (format == "binary_little_endian" || format == "binary_big_endian") {
    const bool big = format == "binary_big_endian";
    std::size_t stride = 0;
    std::vector<std::size_t> offset;
    for (const Property& p : props) {
      offset.push_back(stride);
      stride += static_cast<std::size_t>(size_of(p.type));
    }
    const std::size_t available = bytes.size() - body;
    if (static_cast<unsigned long long>(vertex_count) > available / std::max<std::size_t>(stride, 1))
      detail_mesh::fail(source, "truncated: " + std::to_string(vertex_count) + " vertices of " + std::to_string(stride) +
                                    " bytes each, " + std::to_string(available) + " bytes left");
    points.resize(3, static_cast<Eigen::Index>(vertex_count));
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data()) + body;
    const int axes[3] = {ix, iy, iz};
    for (long long i = 0; i < vertex_count; ++i)
      for (int a = 0; a < 3; ++a) {
        const Property& prop = props[static_cast<std::size_t>(axes[a])];
        const unsigned char* at = p + static_cast<std::size_t>(i) * stride + offset[static_cast<std::size_t>(axes[a])];
        double v;
        if (prop.type == "float" || prop.type == "float32") v = detail_mesh::load_scalar<float>(at, big);
        else if (prop.type == "double" || prop.type == "float64") v = detail_mesh::load_scalar<double>(at, big);
        else detail_mesh::fail(source, "x, y, z must be float or double");
        if (!std::isfinite(v)) detail_mesh::fail(source, "vertex " + std::to_string(i) + " is not finite");
        points(a, static_cast<Eigen::Index>(i)) = v;
      }
  } else {
    detail_mesh::fail(source, "unknown format '" + format + "'");
  }
  return points;
}

inline Eigen::Matrix3Xd load_ply_points(const std::string& path) {
  return parse_ply_points(nodtamp::detail::read_file(path, "PLY"), "'" + path + "'");
}

}  // namespace nodtamp::io

#pragma once
/// @file geometry.hpp
/// Triangle meshes, axis-aligned boxes, area-weighted surface sampling and a BVH ray caster: the ground-truth
/// geometry of the reference world (the planner never sees any of it, only the point clouds made from it).
///
/// Thread safety: TriangleBvh is immutable after construction; intersect() may be called from several threads.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::world {

/// A triangle soup with shared vertices; triangles are counter-clockwise seen from outside (normals outward).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;

  /// Appends `other` mapped by T: this ∪ T(other).
  void append(const TriangleMesh& other, const se3::Pose& T = se3::Pose::Identity()) {
    const int base = static_cast<int>(vertices.size());
    for (const auto& v : other.vertices) vertices.push_back(T * v);
    for (const auto& t : other.triangles) triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  /// T(mesh): every vertex mapped by T.
  TriangleMesh transformed(const se3::Pose& T) const {
    TriangleMesh out;
    out.append(*this, T);
    return out;
  }
  double area() const {
    double a = 0.0;
    for (const auto& t : triangles)
      a += 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
    return a;
  }
};

/// An axis-aligned box [lo, hi] in some local frame.
struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();

  /// The box shrunk by m on every face (erosion by m): {p : p is at depth >= m inside the box}.
  Box eroded(double m) const { return Box{lo + Eigen::Vector3d::Constant(m), hi - Eigen::Vector3d::Constant(m)}; }
  bool valid() const { return (hi.array() > lo.array()).all(); }
  /// p lies inside (boundary included).
  bool contains(const Eigen::Vector3d& p) const { return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all(); }
  /// Squared distance from p to the box (0 inside): |p - clamp(p, lo, hi)|^2.
  double squared_distance(const Eigen::Vector3d& p) const {
    return (p - p.cwiseMax(lo).cwiseMin(hi)).squaredNorm();
  }
  /// The 12-triangle mesh of the box surface, normals outward.
  TriangleMesh mesh() const {
    TriangleMesh m;
    for (int i = 0; i < 8; ++i)
      m.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
    // faces: -x, +x, -y, +y, -z, +z (each as two counter-clockwise triangles seen from outside)
    const int f[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
    for (const auto& q : f) {
      m.triangles.push_back({q[0], q[1], q[2]});
      m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
  }
};

/// Axis-aligned bounds of points: the smallest Box containing all of them.
inline Box bounds_of(const std::vector<Eigen::Vector3d>& points) {
  Box b{Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
        Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  for (const auto& p : points) {
    b.lo = b.lo.cwiseMin(p);
    b.hi = b.hi.cwiseMax(p);
  }
  return b;
}

/// n points drawn uniformly over the surface area of mesh (area-weighted triangle choice, uniform barycentric).
inline std::vector<Eigen::Vector3d> sample_surface(const TriangleMesh& mesh, int n, Rng& rng) {
  if (n < 0) detail::fail("sample_surface: point count must be >= 0");
  std::vector<double> cumulative;
  cumulative.reserve(mesh.triangles.size());
  double total = 0.0;
  for (const auto& t : mesh.triangles) {
    total += 0.5 * (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]).norm();
    cumulative.push_back(total);
  }
  std::vector<Eigen::Vector3d> out;
  if (total <= 0.0 || n == 0) return out;
  out.reserve(static_cast<std::size_t>(n));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    const double r = u(rng) * total;
    const auto it = std::lower_bound(cumulative.begin(), cumulative.end(), r);
    const auto& t = mesh.triangles[std::min<std::size_t>(static_cast<std::size_t>(it - cumulative.begin()), mesh.triangles.size() - 1)];
    double a = u(rng), b = u(rng);
    if (a + b > 1.0) { a = 1.0 - a; b = 1.0 - b; }
    out.push_back(mesh.vertices[t[0]] + a * (mesh.vertices[t[1]] - mesh.vertices[t[0]]) + b * (mesh.vertices[t[2]] - mesh.vertices[t[0]]));
  }
  return out;
}

/// The result of a ray query: the first hit at origin + t * direction.
struct RayHit {
  bool hit = false;
  double t = std::numeric_limits<double>::infinity();
  int triangle = -1;  ///< index into the caster's triangle list
  int tag = -1;       ///< the tag given to that triangle's mesh (e.g. the body index)
};

/// A bounding volume hierarchy over triangles (binned by centroid median split, 4 triangles per leaf), for ray
/// casting: intersect(o, d) returns the smallest t > t_min with o + t d on a triangle (Moller-Trumbore).
class TriangleBvh {
 public:
  TriangleBvh() = default;

  /// Adds mesh mapped by world_T_mesh; every triangle carries `tag`. Call build() after the last add.
  void add(const TriangleMesh& mesh, const se3::Pose& world_T_mesh, int tag) {
    const int base = static_cast<int>(points_.size());
    for (const auto& v : mesh.vertices) points_.push_back(world_T_mesh * v);
    for (const auto& t : mesh.triangles) {
      tris_.push_back({t[0] + base, t[1] + base, t[2] + base});
      tags_.push_back(tag);
    }
    built_ = false;
  }

  void build() {
    const int n = static_cast<int>(tris_.size());
    order_.resize(static_cast<std::size_t>(n));
    centroids_.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      order_[i] = i;
      centroids_[i] = (points_[tris_[i][0]] + points_[tris_[i][1]] + points_[tris_[i][2]]) / 3.0;
    }
    nodes_.clear();
    nodes_.reserve(static_cast<std::size_t>(2 * n / kLeafSize + 2));
    if (n > 0) build_node(0, n);
    built_ = true;
  }

  int triangle_count() const { return static_cast<int>(tris_.size()); }
  int tag_of(int triangle) const { return tags_[static_cast<std::size_t>(triangle)]; }

  /// First hit of the ray origin + t * direction with t in (t_min, t_max); direction need not be unit length.
  RayHit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_max = 1e30,
                   double t_min = 1e-9) const {
    if (!built_) detail::fail("TriangleBvh::intersect called before build()");
    RayHit best;
    best.t = t_max;
    if (nodes_.empty()) { best.t = std::numeric_limits<double>::infinity(); return best; }
    Eigen::Vector3d inv;
    for (int k = 0; k < 3; ++k) inv[k] = direction[k] != 0.0 ? 1.0 / direction[k] : std::copysign(1e300, direction[k]);
    int stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& node = nodes_[static_cast<std::size_t>(stack[--top])];
      if (!slab_hit(node.box, origin, inv, t_min, best.t)) continue;
      if (node.count > 0) {
        for (int i = node.first; i < node.first + node.count; ++i) {
          const int tri = order_[static_cast<std::size_t>(i)];
          double t;
          if (ray_triangle(origin, direction, tri, t) && t > t_min && t < best.t) {
            best.t = t;
            best.hit = true;
            best.triangle = tri;
            best.tag = tags_[static_cast<std::size_t>(tri)];
          }
        }
      } else {
        if (top + 2 > 64) detail::fail("TriangleBvh: traversal stack overflow");
        stack[top++] = node.right;
        stack[top++] = node.first;  // left child index stored in `first` for inner nodes
      }
    }
    if (!best.hit) best.t = std::numeric_limits<double>::infinity();
    return best;
  }

 private:
  static constexpr int kLeafSize = 4;
  struct Node {
    Box box;
    int first = 0;   // leaf: first index into order_; inner: left child
    int count = 0;   // leaf: triangle count; inner: 0
    int right = -1;  // inner: right child
  };

  int build_node(int begin, int end) {
    const int index = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    Box box{Eigen::Vector3d::Constant(1e300), Eigen::Vector3d::Constant(-1e300)};
    Box cbox = box;
    for (int i = begin; i < end; ++i) {
      const auto& t = tris_[static_cast<std::size_t>(order_[i])];
      for (int k = 0; k < 3; ++k) {
        box.lo = box.lo.cwiseMin(points_[t[k]]);
        box.hi = box.hi.cwiseMax(points_[t[k]]);
      }
      cbox.lo = cbox.lo.cwiseMin(centroids_[order_[i]]);
      cbox.hi = cbox.hi.cwiseMax(centroids_[order_[i]]);
    }
    nodes_[index].box = box;
    const int n = end - begin;
    Eigen::Vector3d extent = cbox.hi - cbox.lo;
    int axis;
    extent.maxCoeff(&axis);
    if (n <= kLeafSize || extent[axis] <= 0.0) {
      nodes_[index].first = begin;
      nodes_[index].count = n;
      return index;
    }
    const int mid = begin + n / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](int a, int b) { return centroids_[a][axis] < centroids_[b][axis]; });
    const int left = build_node(begin, mid);
    const int right = build_node(mid, end);
    nodes_[index].first = left;
    nodes_[index].right = right;
    nodes_[index].count = 0;
    return index;
  }

  static bool slab_hit(const Box& b, const Eigen::Vector3d& o, const Eigen::Vector3d& inv, double t0, double t1) {
    for (int k = 0; k < 3; ++k) {
      double ta = (b.lo[k] - o[k]) * inv[k];
      double tb = (b.hi[k] - o[k]) * inv[k];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) return false;
    }
    return true;
  }

  bool ray_triangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, int tri, double& t) const {
    const auto& v = tris_[static_cast<std::size_t>(tri)];
    const Eigen::Vector3d e1 = points_[v[1]] - points_[v[0]];
    const Eigen::Vector3d e2 = points_[v[2]] - points_[v[0]];
    const Eigen::Vector3d p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-18) return false;
    const double inv_det = 1.0 / det;
    const Eigen::Vector3d s = o - points_[v[0]];
    const double u = s.dot(p) * inv_det;
    if (u < 0.0 || u > 1.0) return false;
    const Eigen::Vector3d q = s.cross(e1);
    const double w = d.dot(q) * inv_det;
    if (w < 0.0 || u + w > 1.0) return false;
    t = e2.dot(q) * inv_det;
    return true;
  }

  std::vector<Eigen::Vector3d> points_;
  std::vector<std::array<int, 3>> tris_;
  std::vector<int> tags_;
  std::vector<int> order_;
  std::vector<Eigen::Vector3d> centroids_;
  std::vector<Node> nodes_;
  bool built_ = false;
};

}  // namespace nodtamp::world

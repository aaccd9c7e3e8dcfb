#pragma once
/// @file mug_pieces.hpp
/// A mug of the family (objects.hpp) as a union of convex pieces, the form a physics engine collides: the wall as
/// `wall_segments` prisms around the axis, the bottom as one prism, the handle as a chain of capsules along its
/// centre arc. Mug frame as for the exact mug (origin bottom centre, z up, handle along +x). No physics engine is
/// needed here: the pieces are plain geometry, checked against the exact mug's inside test (tests/physics).
///
/// Accuracy: each wall prism spans the angle d = 2 pi / n with its corners at the radii r * s, s = sqrt(d / sin d),
/// so that its cross-section has the annulus sector's area; the handle's capsules follow chords of the arc, at most
/// R (1 - cos(pi / 2k)) inside it. With the defaults every point deeper than 1 mm in the exact mug lies in a piece,
/// and every point of a piece lies within 1 mm of the exact mug, except within one tube radius of the handle's two
/// roots: there the capsules' round ends reach through the wall's middle (where the exact handle is cut flat) up to
/// the tube radius into the cavity.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "nodtamp/world/objects.hpp"

namespace nodtamp::world::physics {

/// A convex polytope: vertices and the outward planes n . p <= offset of its faces.
struct ConvexPiece {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector4d> planes;  ///< (n, offset), |n| = 1, inside: n . p - offset <= 0

  /// p lies in the piece: max over faces of (n . p - offset) <= 0.
  bool contains(const Eigen::Vector3d& p) const {
    for (const auto& pl : planes)
      if (pl.head<3>().dot(p) - pl[3] > 0.0) return false;
    return true;
  }
};

/// A capsule: the points within `radius` of the segment [a, b].
struct CapsulePiece {
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  double radius = 0.0;

  /// p lies in the capsule: distance(p, [a, b]) <= radius.
  bool contains(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (a + t * ab - p).squaredNorm() <= radius * radius;
  }
};

struct MugPieceSettings {
  int wall_segments = 16;    ///< prisms around the axis
  int handle_capsules = 10;  ///< capsules along the handle's half circle
};

/// Throws InvalidArgument naming the field unless the settings are usable.
inline void validate(const MugPieceSettings& s) {
  if (s.wall_segments < 6 || s.wall_segments > 256) detail::fail("MugPieceSettings: wall_segments must lie in [6, 256]");
  if (s.handle_capsules < 2 || s.handle_capsules > 128) detail::fail("MugPieceSettings: handle_capsules must lie in [2, 128]");
}

struct MugPieces {
  std::vector<ConvexPiece> hulls;  ///< the wall prisms, then the bottom
  std::vector<CapsulePiece> capsules;

  /// p lies in some piece.
  bool contains(const Eigen::Vector3d& p) const {
    for (const auto& h : hulls)
      if (h.contains(p)) return true;
    for (const auto& c : capsules)
      if (c.contains(p)) return true;
    return false;
  }
};

namespace detail_pieces {

/// A prism over two rings of corners (bottom ring lo, top ring hi, the same count, counter-clockwise seen from +z):
/// its vertices and face planes. The faces: bottom, top, one per side.
inline ConvexPiece ring_prism(const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi) {
  ConvexPiece piece;
  piece.vertices = lo;
  piece.vertices.insert(piece.vertices.end(), hi.begin(), hi.end());
  auto plane = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    piece.planes.emplace_back(n.x(), n.y(), n.z(), n.dot(a));
  };
  const std::size_t n = lo.size();
  plane(lo[0], lo[2], lo[1]);  // bottom, normal down
  plane(hi[0], hi[1], hi[2]);  // top, normal up
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = (i + 1) % n;
    plane(lo[i], lo[j], hi[j]);  // side, outward for a counter-clockwise ring
  }
  return piece;
}

}  // namespace detail_pieces

/// The mug as convex pieces (see the file comment). Throws InvalidArgument for a malformed mug or settings.
inline MugPieces mug_pieces(const MugParameters& m, const MugPieceSettings& settings = {}) {
  validate(m);
  validate(settings);
  MugPieces out;
  const int n = settings.wall_segments;
  const double d = 2.0 * std::numbers::pi / n;
  const double s = std::sqrt(d / std::sin(d));  // corner radius scale: the prism's cross-section has the sector's area
  auto corner = [&](double radius, double angle, double z) {
    return Eigen::Vector3d(s * radius * std::cos(angle), s * radius * std::sin(angle), z);
  };
  for (int j = 0; j < n; ++j) {
    const double a0 = j * d - 0.5 * d, a1 = a0 + d;  // segment 0 centred on the handle's side (+x)
    std::vector<Eigen::Vector3d> lo, hi;
    for (const double z : {0.0, m.height}) {
      const double r_out = mug_outer_radius(m, z), r_in = r_out - m.wall_thickness;
      auto& ring = z == 0.0 ? lo : hi;
      ring = {corner(r_in, a0, z), corner(r_out, a0, z), corner(r_out, a1, z), corner(r_in, a1, z)};  // counter-clockwise
    }
    out.hulls.push_back(detail_pieces::ring_prism(lo, hi));
  }
  {
    std::vector<Eigen::Vector3d> lo, hi;
    for (int j = 0; j < n; ++j) {
      const double a = j * d - 0.5 * d;
      lo.push_back(corner(mug_outer_radius(m, 0.0) - m.wall_thickness, a, 0.0));
      hi.push_back(corner(mug_outer_radius(m, m.bottom_thickness) - m.wall_thickness, a, m.bottom_thickness));
    }
    out.hulls.push_back(detail_pieces::ring_prism(lo, hi));
  }
  const double xc = mug_handle_center_x(m), zc = m.handle_height, R = m.handle_radius;
  const int k = settings.handle_capsules;
  auto arc = [&](int i) {
    const double phi = -0.5 * std::numbers::pi + std::numbers::pi * i / k;
    return Eigen::Vector3d(xc + R * std::cos(phi), 0.0, zc + R * std::sin(phi));
  };
  for (int i = 0; i < k; ++i) out.capsules.push_back({arc(i), arc(i + 1), m.handle_thickness});
  return out;
}

}  // namespace nodtamp::world::physics

#pragma once
/// @file objects.hpp
/// The objects of the reference world, each with a true mesh, an exact inside test and a frame:
/// - a procedural mug family (body of revolution with taper, wall, bottom, and a handle swept as a tube along a
///   circular arc); frame: origin at the bottom centre, z up, handle along +x;
/// - bins (open boxes), frame at the bottom centre;
/// - a cabinet with a side opening sized tightly around one mug, frame at the bottom centre of the opening, +x
///   pointing into the cabinet;
/// - the table, top face at z = 0.
/// Every body also carries a collision mesh eroded by the contact tolerance (see docs/world.md): the executor
/// checks the true moving geometry against eroded obstacles, so "collision" means an overlap deeper than it.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/world/geometry.hpp"

namespace nodtamp::world {

/// Overlap allowed between two bodies before it counts as a collision (metres).
inline constexpr double kContactTolerance = 0.001;

enum class Category { kMug, kBin, kCabinet, kTable };

inline const char* to_string(Category c) {
  switch (c) {
    case Category::kMug: return "mug";
    case Category::kBin: return "bin";
    case Category::kCabinet: return "cabinet";
    case Category::kTable: return "table";
  }
  return "unknown";
}

// ------------------------------------------------------------------------------------------------ mugs

/// A mug of the family. Lengths in metres, in the mug frame (origin bottom centre, z up, handle along +x).
struct MugParameters {
  double bottom_radius = 0.040;     ///< outer radius at z = 0
  double top_radius = 0.044;        ///< outer radius at z = height (taper = top - bottom)
  double height = 0.095;
  double wall_thickness = 0.004;    ///< measured horizontally
  double bottom_thickness = 0.008;
  double handle_radius = 0.030;     ///< radius of the handle's centre arc (the handle spans 2 * handle_radius)
  double handle_thickness = 0.005;  ///< radius of the handle tube
  double handle_height = 0.050;     ///< height of the arc centre
  int radial_segments = 48;
};

/// r(z) = r_bottom + (r_top - r_bottom) z / h: the outer radius at height z.
inline double mug_outer_radius(const MugParameters& m, double z) {
  return m.bottom_radius + (m.top_radius - m.bottom_radius) * z / m.height;
}

/// x of the handle arc's centre: the arc's ends sit in the middle of the wall.
inline double mug_handle_center_x(const MugParameters& m) {
  return std::min(mug_outer_radius(m, m.handle_height - m.handle_radius),
                  mug_outer_radius(m, m.handle_height + m.handle_radius)) - 0.5 * m.wall_thickness;
}

/// The outermost point of the handle's centre arc, (x_c + R, 0, z_c): where a side grasp closes on the handle.
inline Eigen::Vector3d mug_handle_outer_point(const MugParameters& m) {
  return {mug_handle_center_x(m) + m.handle_radius, 0.0, m.handle_height};
}

/// Throws InvalidArgument naming the parameter unless the mug is well formed.
inline void validate(const MugParameters& m) {
  auto need = [](bool ok, const char* what) { if (!ok) detail::fail(std::string("MugParameters: ") + what); };
  const double vals[] = {m.bottom_radius, m.top_radius, m.height, m.wall_thickness, m.bottom_thickness,
                         m.handle_radius, m.handle_thickness, m.handle_height};
  for (double v : vals) need(std::isfinite(v), "a parameter is NaN or infinite");
  need(m.bottom_radius > 0.01 && m.top_radius > 0.01, "radii must exceed 0.01 m");
  need(m.height > 0.02, "height must exceed 0.02 m");
  need(m.wall_thickness > 2.5 * kContactTolerance && m.wall_thickness < 0.5 * std::min(m.bottom_radius, m.top_radius),
       "wall_thickness must lie in (2.5 contact tolerances, half the radius)");
  need(m.bottom_thickness > 2.5 * kContactTolerance && m.bottom_thickness < 0.5 * m.height, "bottom_thickness out of range");
  need(m.handle_thickness > 2 * kContactTolerance && m.handle_thickness < m.handle_radius, "handle_thickness out of range");
  need(m.handle_height - m.handle_radius - m.handle_thickness >= m.bottom_thickness * 0.5 &&
           m.handle_height + m.handle_radius + m.handle_thickness <= m.height,
       "the handle must lie between the bottom and the rim");
  need(m.radial_segments >= 8 && m.radial_segments <= 512, "radial_segments must lie in [8, 512]");
}

/// A mug drawn from the family's distribution; the same seed gives the same mug. spread widens (> 1) or narrows
/// (< 1) every parameter's range about its middle by that factor: spread 1.5 draws bottom radii from 29.5 to 50.5 mm
/// instead of 33 to 47, heights from 65 to 125 mm instead of 75 to 115 (the robustness sweep's wider shapes). The
/// handle's radius and height keep their geometric limits; a wider draw whose handle does not fit between bottom
/// and rim is drawn again (from the same seed's stream). Throws InvalidArgument for spread outside (0, 1.5].
inline MugParameters sample_mug_parameters(std::uint64_t seed, double spread = 1.0) {
  if (!(spread > 0.0 && spread <= 1.5)) detail::fail("sample_mug_parameters: spread must lie in (0, 1.5]");
  constexpr SeedStream kMugShapeSeeds{0x9E3779B97F4A7C15ULL, 0x5A17ULL, 0};  // sample_mug_parameters
  Rng rng(derive_seed(seed, kMugShapeSeeds));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // spread 1 keeps the original formula, bit for bit: the test mugs stay the mugs every result was measured on.
  auto U = [&](double lo, double hi) {
    const double x = u(rng);
    return spread == 1.0 ? lo + (hi - lo) * x : 0.5 * (lo + hi) + (x - 0.5) * (hi - lo) * spread;
  };
  for (int attempt = 0; attempt < 64; ++attempt) {
    MugParameters m;
    m.bottom_radius = U(0.033, 0.047);
    m.top_radius = m.bottom_radius + U(-0.003, 0.010);
    m.height = U(0.075, 0.115);
    m.wall_thickness = U(0.0035, 0.006);
    m.bottom_thickness = U(0.006, 0.012);
    m.handle_thickness = U(0.004, 0.0065);
    const double max_radius = std::min(0.042, 0.5 * (m.height - m.bottom_thickness - 0.006 - 2 * m.handle_thickness));
    // A wider range's upper end would pass the geometric limit: clamp (a no-op at spread 1, where U <= the limit).
    const double radius_limit = std::max(0.0225, max_radius);
    m.handle_radius = std::min(U(0.022, radius_limit), radius_limit);
    const double z_lo = m.bottom_thickness + m.handle_radius + m.handle_thickness;
    const double z_hi = m.height - 0.005 - m.handle_radius - m.handle_thickness;
    m.handle_height = z_hi > z_lo ? z_lo + (z_hi - z_lo) * u(rng) : 0.5 * (z_lo + z_hi);
    try {
      validate(m);
      return m;
    } catch (const InvalidArgument&) {
      if (spread == 1.0) throw;  // the family itself never draws an invalid mug: say so rather than redraw
    }
  }
  detail::fail("sample_mug_parameters: no valid mug in 64 draws at spread " + std::to_string(spread));
}

/// The ten reference mugs: 0 is the demonstration mug (the defaults above), 1..9 the test mugs (drawn from the
/// distribution with seeds 1..9). Any other index draws from seed = index.
inline MugParameters reference_mug(int index) {
  if (index < 0) detail::fail("reference_mug: index must be >= 0");
  if (index == 0) return MugParameters{};
  return sample_mug_parameters(static_cast<std::uint64_t>(index));
}

/// Distance from the mug-frame point p to the handle's centre arc, over the arc's half with x >= x_c (the tube
/// is cut flat by the plane x = x_c, inside the wall).
inline double mug_handle_arc_distance(const MugParameters& m, const Eigen::Vector3d& p) {
  const double dx = p.x() - mug_handle_center_x(m), dz = p.z() - m.handle_height;
  if (dx < 0.0) return std::numeric_limits<double>::infinity();
  const double rho = std::hypot(dx, dz);
  return std::hypot(rho - m.handle_radius, p.y());
}

/// Exact inside test, mug frame: p lies in the mug at depth >= margin (margin 0: the solid itself). The wall's
/// depth is measured horizontally (the taper is at most ~8 degrees).
inline bool mug_inside(const MugParameters& m, const Eigen::Vector3d& p, double margin = 0.0) {
  const double rho = std::hypot(p.x(), p.y());
  if (p.z() >= margin && p.z() <= m.height - margin) {
    const double r = mug_outer_radius(m, p.z());
    if (rho <= r - margin) {
      const bool in_cavity = p.z() > m.bottom_thickness - margin && rho < r - m.wall_thickness + margin;
      if (!in_cavity) return true;
    }
  }
  return mug_handle_arc_distance(m, p) <= m.handle_thickness - margin;
}

/// The mug surface (margin 0) or the surface of the mug eroded by margin, as a triangle mesh in the mug frame.
inline TriangleMesh mug_mesh(const MugParameters& m, double margin = 0.0) {
  validate(m);
  TriangleMesh mesh;
  const int n = m.radial_segments;
  const double e = margin;
  auto r = [&](double z) { return mug_outer_radius(m, z); };
  // Closed profile in (rho, z), from the axis under the bottom round to the axis above the inner bottom.
  const std::vector<Eigen::Vector2d> profile = {
      {0.0, e}, {m.bottom_radius - e, e}, {r(m.height - e) - e, m.height - e},
      {r(m.height - e) - m.wall_thickness + e, m.height - e},
      {r(m.bottom_thickness - e) - m.wall_thickness + e, m.bottom_thickness - e}, {0.0, m.bottom_thickness - e}};
  std::vector<int> ring_start;
  for (const auto& q : profile) {
    ring_start.push_back(static_cast<int>(mesh.vertices.size()));
    if (q.x() <= 0.0) {
      mesh.vertices.emplace_back(0.0, 0.0, q.y());
    } else {
      for (int j = 0; j < n; ++j) {
        const double th = 2.0 * std::numbers::pi * j / n;
        mesh.vertices.emplace_back(q.x() * std::cos(th), q.x() * std::sin(th), q.y());
      }
    }
  }
  for (std::size_t i = 0; i + 1 < profile.size(); ++i) {
    const bool apex_a = profile[i].x() <= 0.0, apex_b = profile[i + 1].x() <= 0.0;
    const int a = ring_start[i], b = ring_start[i + 1];
    for (int j = 0; j < n; ++j) {
      const int j1 = (j + 1) % n;
      if (apex_a && !apex_b) {
        mesh.triangles.push_back({a, b + j1, b + j});
      } else if (!apex_a && apex_b) {
        mesh.triangles.push_back({a + j, a + j1, b});
      } else if (!apex_a && !apex_b) {
        mesh.triangles.push_back({a + j, a + j1, b + j1});
        mesh.triangles.push_back({a + j, b + j1, b + j});
      }
    }
  }
  // Handle: a tube of radius (thickness - margin) swept along the arc c + R (cos phi, 0, sin phi), |phi| <= pi/2.
  const int arc_steps = 24, tube_steps = 12;
  const double xc = mug_handle_center_x(m), zc = m.handle_height, R = m.handle_radius;
  const double a = m.handle_thickness - e;
  const int handle_base = static_cast<int>(mesh.vertices.size());
  for (int k = 0; k <= arc_steps; ++k) {
    const double phi = -0.5 * std::numbers::pi + std::numbers::pi * k / arc_steps;
    const Eigen::Vector3d N(std::cos(phi), 0.0, std::sin(phi)), B(0.0, 1.0, 0.0);
    const Eigen::Vector3d c = Eigen::Vector3d(xc, 0.0, zc) + R * N;
    for (int l = 0; l < tube_steps; ++l) {
      const double psi = 2.0 * std::numbers::pi * l / tube_steps;
      mesh.vertices.push_back(c + a * (std::cos(psi) * N + std::sin(psi) * B));
    }
  }
  for (int k = 0; k < arc_steps; ++k) {
    for (int l = 0; l < tube_steps; ++l) {
      const int l1 = (l + 1) % tube_steps;
      const int p00 = handle_base + k * tube_steps + l, p01 = handle_base + k * tube_steps + l1;
      const int p10 = p00 + tube_steps, p11 = p01 + tube_steps;
      mesh.triangles.push_back({p00, p10, p11});
      mesh.triangles.push_back({p00, p11, p01});
    }
  }
  return mesh;
}

// ------------------------------------------------------------------------------------------------ box bodies

/// An open box. Frame: bottom centre, z up. Inner floor at z = floor_thickness.
struct BinParameters {
  double inner_length = 0.20;  ///< along x
  double inner_width = 0.20;   ///< along y
  double wall_height = 0.05;   ///< top of the walls above the bottom
  double wall_thickness = 0.006;
  double floor_thickness = 0.006;
};

/// A cabinet open on its -x side (the side opening). Frame: origin at the bottom centre of the opening's front
/// edge on the table, +x into the cabinet, z up. Interior: x in [0, depth], |y| <= opening_width / 2,
/// z in [shelf_height, shelf_height + opening_height]. The opening is the full front face of the interior.
struct CabinetParameters {
  double opening_width = 0.118;
  double opening_height = 0.115;
  double depth = 0.118;
  double wall_thickness = 0.012;
  double shelf_height = 0.05;  ///< height of the interior floor above the table (a solid plinth below)
};

/// The tight cabinet for a mug: interior width = 2 r_max + 2 side_clearance, height = h + top_clearance.
/// A mug held by its handle fits through the opening with side_clearance on each side and (when carried
/// `lift` above the shelf) top_clearance - lift above the rim; a hand above the rim (rim grasp) cannot.
/// The interior depth is 2 r_max + 2 depth_clearance: a mug centred in it has depth_clearance front and back.
/// Only the opening is tight: the depth leaves room for a placement learned on another mug (the fixture frame is
/// at the opening, so a smaller mug placed where the demonstration's was ends deeper). The clearances leave the
/// planning model (each observed point a 5 mm sphere, held clouds covered by voxel spheres) room to pass the mug
/// through the opening; a hand above the rim still cannot (its fingers reach 33 mm above the rim, and the palm is 20 cm wide).
inline CabinetParameters cabinet_for_mug(const MugParameters& m, double side_clearance = 0.02, double top_clearance = 0.04,
                                         double depth_clearance = 0.03) {
  validate(m);
  if (!(side_clearance > 0.0) || !(top_clearance > 0.0) || !(depth_clearance > 0.0))
    detail::fail("cabinet_for_mug: clearances must be > 0");
  CabinetParameters c;
  const double r_max = std::max(m.bottom_radius, m.top_radius);
  c.opening_width = 2.0 * (r_max + side_clearance);
  c.depth = 2.0 * (r_max + depth_clearance);
  c.opening_height = m.height + top_clearance;
  return c;
}

/// The table: a slab under x in [center_x - half_length, center_x + half_length], |y| <= half_width, top at z = 0.
/// The robot base stands at the world origin, beside the table's near edge.
struct TableParameters {
  double center_x = 0.65;
  double half_length = 0.45;
  double half_width = 0.60;
  double thickness = 0.04;
};

/// Where a body is in its life: on a support, in the hand, tipped over on release, or fallen off everything.
enum class RestingState { kResting, kHeld, kToppled, kFell };

inline const char* to_string(RestingState s) {
  switch (s) {
    case RestingState::kResting: return "resting";
    case RestingState::kHeld: return "held";
    case RestingState::kToppled: return "toppled";
    case RestingState::kFell: return "fell";
  }
  return "unknown";
}

/// One object of the world. `mesh` is the true surface (body frame) used for rendering, grasping and settling;
/// `collision_mesh` is the body eroded by kContactTolerance, used for collision checks.
struct Body {
  std::string name;
  Category category = Category::kMug;
  bool movable = false;
  se3::Pose world_T_body = se3::Pose::Identity();
  std::optional<MugParameters> mug;  ///< set for mugs
  std::vector<Box> boxes;            ///< the solid as a union of boxes (bins, cabinet, table), body frame
  Box interior;                      ///< free space inside a bin or cabinet, body frame (unused otherwise)
  TriangleMesh mesh;
  TriangleMesh collision_mesh;
  RestingState resting = RestingState::kResting;
  std::string support;  ///< for movable bodies: the body it rests on ("" when held or fallen)

  /// Exact inside test for a body-frame point, at depth >= margin.
  bool inside_local(const Eigen::Vector3d& body_p, double margin = 0.0) const {
    if (mug) return mug_inside(*mug, body_p, margin);
    for (const auto& b : boxes)
      if (b.eroded(margin).contains(body_p)) return true;
    return false;
  }
  /// Exact inside test for a world point.
  bool inside(const Eigen::Vector3d& world_p, double margin = 0.0) const {
    return inside_local(world_T_body.inverse() * world_p, margin);
  }
};

inline Body make_box_body(std::string name, Category category, std::vector<Box> boxes, const se3::Pose& world_T_body) {
  se3::require_pose(world_T_body, "body pose");
  Body b;
  b.name = std::move(name);
  b.category = category;
  b.movable = false;
  b.world_T_body = world_T_body;
  for (const auto& box : boxes) {
    if (!box.valid()) detail::fail("body " + b.name + ": a box has hi <= lo");
    b.mesh.append(box.mesh());
    b.collision_mesh.append(box.eroded(kContactTolerance).mesh());
  }
  b.boxes = std::move(boxes);
  return b;
}

/// A movable mug body.
inline Body make_mug(std::string name, const MugParameters& params, const se3::Pose& world_T_mug) {
  se3::require_pose(world_T_mug, "mug pose");
  Body b;
  b.name = std::move(name);
  b.category = Category::kMug;
  b.movable = true;
  b.world_T_body = world_T_mug;
  b.mug = params;
  b.mesh = mug_mesh(params, 0.0);
  b.collision_mesh = mug_mesh(params, kContactTolerance);
  return b;
}

inline Body make_bin(std::string name, const BinParameters& p, const se3::Pose& world_T_bin) {
  if (!(p.inner_length > 0 && p.inner_width > 0 && p.wall_thickness > 4 * kContactTolerance &&
        p.floor_thickness > 4 * kContactTolerance && p.wall_height > p.floor_thickness))
    detail::fail("BinParameters: sizes must be positive, walls thicker than 4 contact tolerances, wall_height > floor");
  const double L = 0.5 * p.inner_length, W = 0.5 * p.inner_width, t = p.wall_thickness, f = p.floor_thickness,
               H = p.wall_height;
  std::vector<Box> boxes = {
      {{-L - t, -W - t, 0.0}, {L + t, W + t, f}},  // floor
      {{-L - t, -W - t, f}, {-L, W + t, H}},       // -x wall
      {{L, -W - t, f}, {L + t, W + t, H}},         // +x wall
      {{-L, -W - t, f}, {L, -W, H}},               // -y wall
      {{-L, W, f}, {L, W + t, H}},                 // +y wall
  };
  Body b = make_box_body(std::move(name), Category::kBin, std::move(boxes), world_T_bin);
  b.interior = Box{{-L, -W, f}, {L, W, H}};
  return b;
}

inline Body make_cabinet(std::string name, const CabinetParameters& p, const se3::Pose& world_T_cabinet) {
  if (!(p.opening_width > 0 && p.opening_height > 0 && p.depth > 0 && p.wall_thickness > 4 * kContactTolerance &&
        p.shelf_height > 4 * kContactTolerance))
    detail::fail("CabinetParameters: sizes must be positive, walls and plinth thicker than 4 contact tolerances");
  const double W = 0.5 * p.opening_width, t = p.wall_thickness, D = p.depth, s = p.shelf_height,
               top = p.shelf_height + p.opening_height;
  std::vector<Box> boxes = {
      {{0.0, -W - t, 0.0}, {D + t, W + t, s}},      // plinth, its top face is the shelf
      {{D, -W - t, s}, {D + t, W + t, top}},        // back wall
      {{0.0, -W - t, s}, {D, -W, top}},             // -y side wall
      {{0.0, W, s}, {D, W + t, top}},               // +y side wall
      {{0.0, -W - t, top}, {D + t, W + t, top + t}},  // roof
  };
  Body b = make_box_body(std::move(name), Category::kCabinet, std::move(boxes), world_T_cabinet);
  b.interior = Box{{0.0, -W, s}, {D, W, top}};
  return b;
}

inline Body make_table(const TableParameters& p = {}) {
  std::vector<Box> boxes = {{{p.center_x - p.half_length, -p.half_width, -p.thickness},
                             {p.center_x + p.half_length, p.half_width, 0.0}}};
  return make_box_body("table", Category::kTable, std::move(boxes), se3::Pose::Identity());
}

/// The bodies of one scene, looked up by name.
struct World {
  std::vector<Body> bodies;

  int index_of(const std::string& name) const {
    for (std::size_t i = 0; i < bodies.size(); ++i)
      if (bodies[i].name == name) return static_cast<int>(i);
    return -1;
  }
  const Body& body(const std::string& name) const {
    const int i = index_of(name);
    if (i < 0) detail::fail("World: no body named '" + name + "'");
    return bodies[static_cast<std::size_t>(i)];
  }
  Body& body(const std::string& name) {
    const int i = index_of(name);
    if (i < 0) detail::fail("World: no body named '" + name + "'");
    return bodies[static_cast<std::size_t>(i)];
  }
  /// Adds a body; names must be unique.
  /// The bodies of one category, in the order they were added (pointers into `bodies`, valid until the next add).
  std::vector<const Body*> bodies_of(Category category) const {
    std::vector<const Body*> out;
    for (const Body& b : bodies)
      if (b.category == category) out.push_back(&b);
    return out;
  }
  Body& add(Body b) {
    if (b.name.empty() || b.name.find_first_of(" \t\n") != std::string::npos)
      detail::fail("World: body names must be non-empty without whitespace");
    if (index_of(b.name) >= 0) detail::fail("World: a body named '" + b.name + "' exists already");
    bodies.push_back(std::move(b));
    return bodies.back();
  }
};

/// The mug pose world_T_mug standing upright at (x, y) on a support at height z, handle pointing along yaw.
inline se3::Pose upright_pose(double x, double y, double z, double yaw) {
  return se3::make_pose(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(x, y, z));
}

}  // namespace nodtamp::world

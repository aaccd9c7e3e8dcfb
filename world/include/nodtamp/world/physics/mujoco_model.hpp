#pragma once
/// @file mujoco_model.hpp
/// The reference world as a MuJoCo model, generated in memory from the same objects the kinematic world uses:
/// - the Panda from panda.md's kinematics (each link a body at the link frame of robot::PandaArm, each joint a
///   hinge about the frame's z axis), with the identified link masses and inertias of Gaz et al. 2019 (RA-L,
///   "Dynamic identification of the Franka Emika Panda robot with retrieval of feasible parameters"), the joint
///   torque limits of Franka's documentation (87 N m for joints 1-4, 12 N m for 5-7) and its collision spheres;
/// - the hand with two slide fingers coupled as the real hand's (one force actuator bounded by the real hand's
///   70 N, an equality between the joints), each finger the kinematic executor's box;
/// - mugs as unions of convex pieces (mug_pieces.hpp), each a free body of ceramic density;
/// - bins, the cabinet and the table as their boxes.
/// Contact parameters (stated in PhysicsModelSettings, justified in docs/physics.md): elliptic friction cones and
/// impratio 10 (MuJoCo's advice for grasping: little slip in the hand), torsional friction on the finger pads.
///
/// Collision filtering: arm and fingers (contype 1, conaffinity 2) touch mugs and fixtures but not each other
/// (self-collision is the planner's concern); mugs (2, 3) touch everything; fixtures (2, 0) touch the others.
///
/// Lifetime: a MujocoModel owns its mjModel; thread safety: a const model may be shared by several simulations,
/// each with its own mjData.

#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <iomanip>
#include <locale>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/robot/panda.hpp"
#include "nodtamp/world/executor.hpp"
#include "nodtamp/world/objects.hpp"
#include "nodtamp/world/physics/mug_pieces.hpp"

namespace nodtamp::world::physics {

/// Physical parameters of the model. Every default is a stated physical figure (docs/physics.md).
struct PhysicsModelSettings {
  double timestep = 0.002;  ///< s: MuJoCo's default; the arm's stiffest loop (finger, 20 rad/s arm) is far slower
  MugPieceSettings mug_pieces{};
  double mug_density = 2000.0;     ///< kg/m^3: stoneware
  double mug_friction = 0.6;       ///< glazed ceramic on wood or plastic
  double fixture_friction = 0.6;
  double finger_friction = 1.0;    ///< rubber finger pads
  double finger_torsional_friction = 0.01;  ///< m: a pad's twist resistance per newton of grip (pad about 2 cm wide)
  double grip_force_limit = 70.0;  ///< N: the Panda hand's continuous force, the bound of the finger actuator
  /// N: the force a grasp squeezes with (the real hand's grasp command takes a force; its continuous 70 N). A mug
  /// held by its handle hangs 7 cm beside the grasp: at 30 N its weight twisted it out of the fingers in 2 of 10
  /// MugInsertion trials (4 of 10 TableClearHard), at 70 N in none (1 of 10).
  double grasp_force = 70.0;
  double finger_stiffness = 4000.0;  ///< N/m of the fingers' position control while they open or move to a width
  double finger_damping = 300.0;     ///< N s/m: a finger closes at 0.1 m/s under 30 N, 0.23 m/s under the grasp force
  double finger_mass = 0.015;        ///< kg each
  /// kg: the finger drive's reflected inertia (motor and gears behind a 15 g finger). It also sets the stiffness of
  /// the pads' contacts, which MuJoCo scales with the constraint's mass: with 0.01 kg a 30 N grasp sank 1.5 mm into
  /// a plate and the fingers bounced at 10 Hz off a handle until it slipped out; with 0.5 kg a 10 mm handle holds
  /// them at 9.93-9.97 mm.
  double finger_armature = 0.5;
  double hand_mass = 0.73;           ///< kg, centre of mass 1 cm behind and 3 cm above the hand frame
  double joint_armature = 0.1;       ///< kg m^2: reflected rotor inertia of each arm joint
  double joint_damping = 0.0;        ///< N m s/rad (the controller damps)
  double impratio = 10.0;
  ExecutorSettings fingers{};        ///< the finger boxes' size and place, as the kinematic executor's
};

/// Throws InvalidArgument naming the field unless the settings are usable.
inline void validate(const PhysicsModelSettings& s) {
  auto need = [](bool ok, const char* what) { if (!ok) detail::fail(std::string("PhysicsModelSettings: ") + what); };
  need(std::isfinite(s.timestep) && s.timestep > 0.0 && s.timestep <= 0.01, "timestep must lie in (0, 0.01] s");
  validate(s.mug_pieces);
  need(std::isfinite(s.grasp_force) && s.grasp_force > 0.0 && s.grasp_force <= s.grip_force_limit,
       "grasp_force must lie in (0, grip_force_limit]");
  for (double v : {s.mug_density, s.mug_friction, s.fixture_friction, s.finger_friction, s.grip_force_limit,
                   s.finger_stiffness, s.finger_damping, s.finger_mass, s.hand_mass, s.impratio})
    need(std::isfinite(v) && v > 0.0, "densities, frictions, forces, stiffness, damping, masses and impratio must be > 0");
  need(std::isfinite(s.finger_torsional_friction) && s.finger_torsional_friction >= 0.0, "finger_torsional_friction must be >= 0");
  need(std::isfinite(s.joint_armature) && s.joint_armature >= 0.0, "joint_armature must be >= 0");
  need(std::isfinite(s.finger_armature) && s.finger_armature >= 0.0, "finger_armature must be >= 0");
  need(std::isfinite(s.joint_damping) && s.joint_damping >= 0.0, "joint_damping must be >= 0");
}

/// What a geom of the model is (for reading contacts).
struct GeomRole {
  enum Kind { kArm, kLeftFinger, kRightFinger, kBody } kind = kBody;
  int link = -1;  ///< arm link for kArm
  int body = -1;  ///< index into World::bodies for kBody
};

struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

/// A compiled model of one world, with the indices a simulation reads.
struct MujocoModel {
  std::shared_ptr<const mjModel> model;
  std::string xml;                       ///< the MJCF it was compiled from (for a user's viewer)
  std::array<int, 7> arm_qpos{}, arm_dof{}, arm_actuator{};
  int left_finger_qpos = -1, right_finger_qpos = -1, left_finger_dof = -1;
  int finger_actuator = -1;  ///< the force actuator of the left finger (the equality moves the right one alike)
  int hand_body = -1;
  std::vector<int> body_of_world;        ///< MuJoCo body id of each World body (-1 for fixtures: they are geoms)
  std::vector<int> free_qpos;            ///< qpos address of each World body's free joint (-1 for fixtures)
  std::vector<GeomRole> geom_roles;      ///< one per MuJoCo geom
};

namespace detail_mujoco {

using Configuration = robot::PandaArm::Configuration;

struct Xml {
  std::ostringstream out;
  Xml() {
    out.imbue(std::locale::classic());
    out << std::setprecision(12);
  }
  Xml& vec(const Eigen::Vector3d& v) { out << v.x() << ' ' << v.y() << ' ' << v.z(); return *this; }
  Xml& quat(const Eigen::Matrix3d& R) {
    const Eigen::Quaterniond q(R);
    out << q.w() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z();
    return *this;
  }
  Xml& pose(const se3::Pose& T) {
    out << "pos=\"";
    vec(T.translation());
    out << "\" quat=\"";
    quat(T.linear());
    out << '"';
    return *this;
  }
  template <class T>
  Xml& operator<<(const T& v) { out << v; return *this; }
};

/// The identified inertial parameters of links 1..7 (Gaz et al. 2019): mass, centre of mass and the inertia
/// (xx yy zz xy xz yz, MJCF's fullinertia order) in the link frame; link 0 (the base) is fixed and needs none.
struct LinkInertia {
  double mass;
  std::array<double, 3> com;
  std::array<double, 6> inertia;
};
inline constexpr std::array<LinkInertia, 7> kPandaLinkInertia = {{
    {4.970684, {0.003875, 0.002081, -0.04762}, {0.70337, 0.70661, 0.0091170, -0.00013900, 0.0067720, 0.019169}},
    {0.646926, {-0.003141, -0.02872, 0.003495}, {0.0079620, 0.028110, 0.025995, -0.003925, 0.010254, 0.000704}},
    {3.228604, {0.027518, 0.039252, -0.066502}, {0.037242, 0.036155, 0.01083, -0.004761, -0.011396, -0.012805}},
    {3.587895, {-0.05317, 0.104419, 0.027454}, {0.025853, 0.019552, 0.028323, 0.007796, -0.001332, 0.008641}},
    {1.225946, {-0.011953, 0.041065, -0.038437}, {0.035549, 0.029474, 0.008627, -0.002117, -0.004037, 0.000229}},
    {1.666555, {0.060149, -0.014117, -0.010517}, {0.001964, 0.004354, 0.005433, 0.000109, -0.001158, 0.000341}},
    {0.735522, {0.010517, -0.004252, 0.061597}, {0.012516, 0.010027, 0.004815, -0.000428, -0.001196, -0.000741}},
}};
inline constexpr std::array<double, 7> kPandaTorqueLimits = {87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0};

inline void arm_spheres(Xml& x, const robot::PandaArm& arm, int link) {
  for (const auto& s : arm.collision_spheres()) {
    if (s.link != link) continue;
    x << "<geom class=\"arm\" type=\"sphere\" size=\"" << s.radius << "\" pos=\"";
    x.vec(s.center) << "\"/>\n";
  }
}

inline void mug_body(Xml& x, Xml& assets, const Body& b, int index, const PhysicsModelSettings& s) {
  const MugPieces pieces = mug_pieces(*b.mug, s.mug_pieces);
  x << "<body name=\"" << b.name << "\" ";
  x.pose(b.world_T_body) << ">\n<freejoint name=\"" << b.name << "_free\"/>\n";
  for (std::size_t i = 0; i < pieces.hulls.size(); ++i) {
    std::string mesh = "w";  // appended, not concatenated: GCC 12 at -O3 warns falsely (-Wrestrict) on the sum
    mesh += std::to_string(index);
    mesh += '_';
    mesh += std::to_string(i);
    assets << "<mesh name=\"" << mesh << "\" vertex=\"";
    for (const auto& v : pieces.hulls[i].vertices) assets.vec(v) << ' ';
    assets << "\"/>\n";
    x << "<geom class=\"mug\" type=\"mesh\" mesh=\"" << mesh << "\"/>\n";
  }
  for (const auto& c : pieces.capsules) {
    x << "<geom class=\"mug\" type=\"capsule\" size=\"" << c.radius << "\" fromto=\"";
    x.vec(c.a) << ' ';
    x.vec(c.b) << "\"/>\n";
  }
  x << "</body>\n";
}

inline void fixture_geoms(Xml& x, const Body& b) {
  for (const auto& box : b.boxes) {
    const Eigen::Vector3d center = b.world_T_body * (0.5 * (box.lo + box.hi));
    x << "<geom class=\"fixture\" type=\"box\" size=\"";
    x.vec(0.5 * (box.hi - box.lo)) << "\" pos=\"";
    x.vec(center) << "\" quat=\"";
    x.quat(b.world_T_body.linear()) << "\"/>\n";
  }
}

inline void panda(Xml& x, const robot::PandaArm& arm, const PhysicsModelSettings& s) {
  // Each link body sits at its frame for q = 0; the hinge turns about the frame's own z axis (modified DH).
  std::array<se3::Pose, robot::PandaArm::kNumLinks> world_T_link;
  arm.link_poses(robot::PandaArm::Configuration::Zero(), world_T_link);
  const Configuration lo = robot::PandaArm::lower_limits(), hi = robot::PandaArm::upper_limits();
  x << "<body name=\"link0\" ";
  x.pose(world_T_link[0]) << ">\n";
  arm_spheres(x, arm, 0);
  for (int i = 1; i <= 7; ++i) {
    const LinkInertia& in = kPandaLinkInertia[static_cast<std::size_t>(i - 1)];
    x << "<body name=\"link" << i << "\" ";
    x.pose(world_T_link[static_cast<std::size_t>(i - 1)].inverse() * world_T_link[static_cast<std::size_t>(i)]) << ">\n";
    x << "<inertial mass=\"" << in.mass << "\" pos=\"" << in.com[0] << ' ' << in.com[1] << ' ' << in.com[2]
      << "\" fullinertia=\"" << in.inertia[0] << ' ' << in.inertia[1] << ' ' << in.inertia[2] << ' ' << in.inertia[3]
      << ' ' << in.inertia[4] << ' ' << in.inertia[5] << "\"/>\n";
    x << "<joint name=\"joint" << i << "\" type=\"hinge\" axis=\"0 0 1\" range=\"" << lo[i - 1] << ' ' << hi[i - 1]
      << "\" armature=\"" << s.joint_armature << "\" damping=\"" << s.joint_damping << "\"/>\n";
    arm_spheres(x, arm, i);
  }
  const ExecutorSettings& f = s.fingers;
  x << "<body name=\"hand\" ";
  x.pose(world_T_link[7].inverse() * world_T_link[robot::PandaArm::kHand]) << ">\n";
  x << "<inertial mass=\"" << s.hand_mass << "\" pos=\"-0.01 0 0.03\" diaginertia=\"0.001 0.0025 0.0017\"/>\n";
  arm_spheres(x, arm, robot::PandaArm::kHand);
  x << "<site name=\"tool\" pos=\"";
  x.vec(robot::PandaArm::hand_T_tool().translation()) << "\"/>\n";
  const double finger_inertia = s.finger_mass * (f.finger_length * f.finger_length) / 12.0;
  for (const int side : {1, -1}) {
    x << "<body name=\"" << (side > 0 ? "left" : "right") << "_finger\" pos=\"0 0 " << f.finger_base << "\">\n";
    x << "<inertial mass=\"" << s.finger_mass << "\" pos=\"0 " << side * 0.5 * f.finger_thickness << ' '
      << 0.5 * f.finger_length << "\" diaginertia=\"" << finger_inertia << ' ' << finger_inertia << ' '
      << finger_inertia / 4 << "\"/>\n";
    x << "<joint name=\"" << (side > 0 ? "left" : "right") << "_finger\" type=\"slide\" axis=\"0 " << side
      << " 0\" range=\"0 " << 0.5 * robot::PandaArm::kMaxFingerOpening << "\" damping=\"" << s.finger_damping
      << "\" armature=\"" << s.finger_armature << "\"/>\n";
    x << "<geom class=\"finger\" type=\"box\" size=\"" << 0.5 * f.finger_width << ' ' << 0.5 * f.finger_thickness << ' '
      << 0.5 * f.finger_length << "\" pos=\"0 " << side * 0.5 * f.finger_thickness << ' ' << 0.5 * f.finger_length
      << "\"/>\n</body>\n";
  }
  x << "</body>\n";  // hand
  for (int i = 7; i >= 0; --i) x << "</body>\n";
}

}  // namespace detail_mujoco

/// The MJCF text of `world` with the arm at its base pose (the fingers' place taken from `fingers`).
inline std::string mujoco_xml(const World& world, const robot::PandaArm& arm, const PhysicsModelSettings& s = {}) {
  validate(s);
  detail_mujoco::Xml x, assets;
  for (const auto& b : world.bodies) {
    se3::require_pose(b.world_T_body, ("pose of body '" + b.name + "'").c_str());
    if (b.movable && !b.mug) detail::fail("mujoco_xml: movable body '" + b.name + "' is not a mug (only mugs move)");
    if (!b.movable && b.boxes.empty()) detail::fail("mujoco_xml: fixture '" + b.name + "' has no boxes");
  }
  x << "<mujoco model=\"nodtamp_reference_world\">\n<compiler angle=\"radian\" autolimits=\"true\"/>\n";
  x << "<option timestep=\"" << s.timestep << "\" cone=\"elliptic\" impratio=\"" << s.impratio
    << "\" gravity=\"0 0 -9.81\"/>\n<size njmax=\"8000\" nconmax=\"2000\"/>\n";
  x << "<default>\n<geom condim=\"3\" solref=\"0.01 1\"/>\n"
    << "<default class=\"arm\"><geom contype=\"1\" conaffinity=\"2\" friction=\"" << s.finger_friction
    << " 0.005 0.0001\" density=\"0\"/></default>\n"
    << "<default class=\"finger\"><geom contype=\"1\" conaffinity=\"2\" condim=\"4\" solref=\"0.004 1\" "
    << "solimp=\"0.95 0.99 0.001\" friction=\"" << s.finger_friction
    << ' ' << s.finger_torsional_friction << " 0.0001\" density=\"0\"/></default>\n"
    << "<default class=\"mug\"><geom contype=\"2\" conaffinity=\"3\" friction=\"" << s.mug_friction
    << " 0.005 0.0001\" density=\"" << s.mug_density << "\"/></default>\n"
    << "<default class=\"fixture\"><geom contype=\"2\" conaffinity=\"0\" friction=\"" << s.fixture_friction
    << " 0.005 0.0001\"/></default>\n</default>\n";
  detail_mujoco::Xml body;
  body << "<worldbody>\n";
  for (std::size_t i = 0; i < world.bodies.size(); ++i) {
    const Body& b = world.bodies[i];
    if (b.movable) detail_mujoco::mug_body(body, assets, b, static_cast<int>(i), s);
    else detail_mujoco::fixture_geoms(body, b);
  }
  detail_mujoco::panda(body, arm, s);
  body << "</worldbody>\n";
  x << "<asset>\n" << assets.out.str() << "</asset>\n" << body.out.str();
  x << "<equality><joint joint1=\"left_finger\" joint2=\"right_finger\" polycoef=\"0 1 0 0 0\" solref=\"0.004 1\" solimp=\"0.99 0.999 0.0001\"/></equality>\n";
  x << "<actuator>\n";
  for (int i = 1; i <= 7; ++i)
    x << "<motor name=\"joint" << i << "\" joint=\"joint" << i << "\" ctrlrange=\""
      << -detail_mujoco::kPandaTorqueLimits[static_cast<std::size_t>(i - 1)] << ' '
      << detail_mujoco::kPandaTorqueLimits[static_cast<std::size_t>(i - 1)] << "\"/>\n";
  // The fingers' actuator is a force: the executor closes it with grasp_force and positions it by its own control.
  x << "<motor name=\"fingers\" joint=\"left_finger\" ctrlrange=\"" << -s.grip_force_limit << ' ' << s.grip_force_limit
    << "\"/>\n</actuator>\n</mujoco>\n";
  return x.out.str();
}

/// Compiles `world` into a MuJoCo model (see the file comment). Throws InvalidArgument for malformed bodies or
/// settings (a mug whose handle does not fit, a NaN pose) and FileError with MuJoCo's message when it refuses
/// the model.
inline MujocoModel build_mujoco_model(const World& world, const robot::PandaArm& arm, const PhysicsModelSettings& s = {}) {
  MujocoModel out;
  out.xml = mujoco_xml(world, arm, s);
  auto vfs = std::make_unique<mjVFS>();  // about 2 MB: not on the stack
  mj_defaultVFS(vfs.get());
  const char* kName = "nodtamp_world.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(out.xml.size())) != 0)
    detail::fail("build_mujoco_model: MuJoCo's virtual file system refused the model text");
  const int file = mj_findFileVFS(vfs.get(), kName);
  std::copy(out.xml.begin(), out.xml.end(), static_cast<char*>(vfs->filedata[file]));
  std::array<char, 1024> error{};
  mjModel* m = mj_loadXML(kName, vfs.get(), error.data(), static_cast<int>(error.size()));
  mj_deleteVFS(vfs.get());
  if (!m) throw FileError(std::string("build_mujoco_model: MuJoCo refused the generated model: ") + error.data());
  out.model = std::shared_ptr<const mjModel>(m, [](const mjModel* p) { mj_deleteModel(const_cast<mjModel*>(p)); });
  auto id = [&](int type, const std::string& name) {
    const int i = mj_name2id(m, type, name.c_str());
    if (i < 0) detail::fail("build_mujoco_model: no " + name + " in the compiled model");
    return i;
  };
  for (int i = 0; i < 7; ++i) {
    const int j = id(mjOBJ_JOINT, "joint" + std::to_string(i + 1));
    out.arm_qpos[static_cast<std::size_t>(i)] = m->jnt_qposadr[j];
    out.arm_dof[static_cast<std::size_t>(i)] = m->jnt_dofadr[j];
    out.arm_actuator[static_cast<std::size_t>(i)] = id(mjOBJ_ACTUATOR, "joint" + std::to_string(i + 1));
  }
  out.left_finger_qpos = m->jnt_qposadr[id(mjOBJ_JOINT, "left_finger")];
  out.left_finger_dof = m->jnt_dofadr[id(mjOBJ_JOINT, "left_finger")];
  out.right_finger_qpos = m->jnt_qposadr[id(mjOBJ_JOINT, "right_finger")];
  out.finger_actuator = id(mjOBJ_ACTUATOR, "fingers");
  out.hand_body = id(mjOBJ_BODY, "hand");
  const int left = id(mjOBJ_BODY, "left_finger"), right = id(mjOBJ_BODY, "right_finger");
  for (const auto& b : world.bodies) {
    out.body_of_world.push_back(b.movable ? id(mjOBJ_BODY, b.name) : -1);
    out.free_qpos.push_back(b.movable ? m->jnt_qposadr[id(mjOBJ_JOINT, b.name + "_free")] : -1);
  }
  // Fixture geoms sit in the world body in the order of World::bodies and their boxes.
  std::vector<int> fixture_of_geom;
  for (std::size_t i = 0; i < world.bodies.size(); ++i)
    if (!world.bodies[i].movable) fixture_of_geom.insert(fixture_of_geom.end(), world.bodies[i].boxes.size(), static_cast<int>(i));
  std::size_t next_fixture = 0;
  for (int g = 0; g < m->ngeom; ++g) {
    GeomRole role;
    const int body = m->geom_bodyid[g];
    if (body == 0) {
      role.body = fixture_of_geom.at(next_fixture++);
    } else if (body == left) {
      role.kind = GeomRole::kLeftFinger;
    } else if (body == right) {
      role.kind = GeomRole::kRightFinger;
    } else {
      for (std::size_t i = 0; i < out.body_of_world.size(); ++i)
        if (out.body_of_world[i] == body) role.body = static_cast<int>(i);
      if (role.body < 0) {
        role.kind = GeomRole::kArm;
        const std::string name = mj_id2name(m, mjOBJ_BODY, body);
        role.link = name == "hand" ? robot::PandaArm::kHand : std::stoi(name.substr(4));
      }
    }
    out.geom_roles.push_back(role);
  }
  return out;
}

}  // namespace nodtamp::world::physics

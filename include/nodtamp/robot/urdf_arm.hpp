#pragma once
/// @file urdf_arm.hpp
/// A serial arm loaded from URDF (parsed by urdfdom) as a type that satisfies robot::Robot, and with collision
/// spheres given beside it, robot::SphereRobot. Link this header's users against urdfdom
/// (`find_package(urdfdom)`, target `urdfdom::urdfdom_model`); the rest of nodtamp does not need it.
///
/// The chain runs from `base_link` to `tip_link`; revolute, continuous and prismatic joints are degrees of freedom
/// (continuous joints get limits +-2 pi), fixed joints fold into the next transform. The tool frame is the tip
/// link moved by tip_T_tool. Collision spheres: a text file of lines "link_name x y z radius" (link frame,
/// metres), '#' starting a comment.
/// Thread safety: const members are safe from several threads.

#include <tinyxml.h>  // urdfdom parses with TinyXML (linked through urdfdom::urdfdom_model)
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::robot {

class UrdfArm {
 public:
  using Configuration = Eigen::VectorXd;

  /// Parses URDF text; throws FileError when it is malformed or the chain base -> tip does not exist.
  static UrdfArm from_string(const std::string& urdf_xml, const std::string& base_link, const std::string& tip_link,
                             const se3::Pose& tip_T_tool = se3::Pose::Identity(), const std::string& source = "<string>") {
    se3::require_pose(tip_T_tool, "UrdfArm tip_T_tool");
    check_joint_tree(urdf_xml, source);
    urdf::ModelInterfaceSharedPtr model;
    try {
      model = urdf::parseURDF(urdf_xml);
    } catch (const std::exception& e) {
      throw FileError("URDF " + source + ": " + e.what());
    }
    if (!model) throw FileError("URDF " + source + ": not a valid URDF document");
    UrdfArm arm;
    arm.tip_T_tool_ = tip_T_tool;
    // Walk up from the tip, then reverse.
    std::vector<urdf::JointConstSharedPtr> joints;
    urdf::LinkConstSharedPtr link = model->getLink(tip_link);
    if (!link) throw FileError("URDF " + source + ": no link named '" + tip_link + "'");
    if (!model->getLink(base_link)) throw FileError("URDF " + source + ": no link named '" + base_link + "'");
    std::vector<std::string> names{tip_link};
    while (link->name != base_link) {
      const urdf::JointConstSharedPtr joint = link->parent_joint;
      if (!joint) throw FileError("URDF " + source + ": '" + tip_link + "' does not descend from '" + base_link + "'");
      joints.push_back(joint);
      link = model->getLink(joint->parent_link_name);
      if (!link) throw FileError("URDF " + source + ": joint '" + joint->name + "' has no parent link");
      names.push_back(link->name);
    }
    std::reverse(joints.begin(), joints.end());
    std::reverse(names.begin(), names.end());
    arm.link_names_ = names;
    std::vector<double> lo, hi;
    for (const auto& j : joints) {
      Joint out;
      const auto& p = j->parent_to_joint_origin_transform;
      double qx, qy, qz, qw;
      p.rotation.getQuaternion(qx, qy, qz, qw);
      out.parent_T_joint = se3::make_pose(Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix(),
                                          Eigen::Vector3d(p.position.x, p.position.y, p.position.z));
      out.axis = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z);
      switch (j->type) {
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
        case urdf::Joint::PRISMATIC: {
          if (!(out.axis.norm() > 0.0)) throw FileError("URDF " + source + ": joint '" + j->name + "' has a zero axis");
          out.axis.normalize();
          out.kind = j->type == urdf::Joint::PRISMATIC ? Kind::kPrismatic : Kind::kRevolute;
          double l = -2.0 * std::numbers::pi, h = 2.0 * std::numbers::pi;
          if (j->type != urdf::Joint::CONTINUOUS) {
            if (!j->limits) throw FileError("URDF " + source + ": joint '" + j->name + "' has no <limit>");
            l = j->limits->lower;
            h = j->limits->upper;
          }
          if (!std::isfinite(l) || !std::isfinite(h) || !(l <= h))
            throw FileError("URDF " + source + ": joint '" + j->name + "' has invalid limits");
          lo.push_back(l);
          hi.push_back(h);
          arm.joint_names_.push_back(j->name);
          break;
        }
        case urdf::Joint::FIXED: out.kind = Kind::kFixed; break;
        default: throw FileError("URDF " + source + ": joint '" + j->name + "' is not revolute, prismatic or fixed");
      }
      arm.joints_.push_back(out);
    }
    if (arm.joint_names_.empty()) throw FileError("URDF " + source + ": the chain has no movable joint");
    arm.lower_ = Eigen::Map<const Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
    arm.upper_ = Eigen::Map<const Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));
    return arm;
  }

  /// Checks what urdfdom handles badly before it sees the text: bytes that are not UTF-8 (TinyXML reads past the
  /// end of a truncated sequence), joint graphs that are not a forest (a joint whose parent is its child, a link
  /// with two parent joints, a cycle: urdfdom links them into shared_ptr cycles it never frees, and its message
  /// does not say which joint is wrong), revolute and prismatic joints without <limit> (urdfdom's reason goes to
  /// the console only). Found by tests/fuzz/urdf_fuzz.cpp.
  static void check_joint_tree(const std::string& urdf_xml, const std::string& source) {
    // TinyXML (which urdfdom uses too) steps over a UTF-8 lead byte's whole sequence without looking, so a
    // truncated sequence at the end of the text makes it read past the buffer: only valid UTF-8 goes in.
    for (std::size_t i = 0; i < urdf_xml.size();) {
      const auto lead = static_cast<unsigned char>(urdf_xml[i]);
      const std::size_t length = lead < 0x80 ? 1 : lead >= 0xC2 && lead <= 0xDF ? 2 : lead >= 0xE0 && lead <= 0xEF ? 3
                                 : lead >= 0xF0 && lead <= 0xF4 ? 4 : 0;
      bool valid = length > 0 && i + length <= urdf_xml.size();
      for (std::size_t k = 1; valid && k < length; ++k)
        valid = (static_cast<unsigned char>(urdf_xml[i + k]) & 0xC0) == 0x80;
      if (!valid) throw FileError("URDF " + source + ": byte " + std::to_string(i) + " is not valid UTF-8");
      if (lead == 0) throw FileError("URDF " + source + ": byte " + std::to_string(i) + " is a NUL character");
      i += length;
    }
    TiXmlDocument doc;
    doc.Parse(urdf_xml.c_str());
    if (doc.Error()) throw FileError("URDF " + source + ": not well-formed XML (" + doc.ErrorDesc() + ")");
    const TiXmlElement* robot_xml = doc.FirstChildElement("robot");
    if (!robot_xml) throw FileError("URDF " + source + ": no <robot> element");
    std::map<std::string, std::string> parent_of;  // child link -> parent link
    for (const TiXmlElement* j = robot_xml->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
      const char* name = j->Attribute("name");
      const std::string joint = name ? name : "?";
      const TiXmlElement* parent = j->FirstChildElement("parent");
      const TiXmlElement* child = j->FirstChildElement("child");
      const char* parent_link = parent ? parent->Attribute("link") : nullptr;
      const char* child_link = child ? child->Attribute("link") : nullptr;
      // urdfdom rejects these too, but says why only on the console.
      const char* type = j->Attribute("type");
      if (type && (std::string(type) == "revolute" || std::string(type) == "prismatic") && !j->FirstChildElement("limit"))
        throw FileError("URDF " + source + ": joint '" + joint + "' has no <limit>");
      if (!parent_link || !child_link) continue;  // urdfdom reports the missing element
      if (std::string(parent_link) == child_link)
        throw FileError("URDF " + source + ": joint '" + joint + "' connects link '" + child_link + "' to itself");
      if (!parent_of.emplace(child_link, parent_link).second)
        throw FileError("URDF " + source + ": link '" + child_link + "' is the child of more than one joint ('" +
                        joint + "' is one)");
    }
    for (const auto& [start, unused] : parent_of) {
      std::string link = start;
      for (std::size_t steps = 0; parent_of.count(link); ++steps) {
        if (steps > parent_of.size())
          throw FileError("URDF " + source + ": the joints form a cycle through link '" + start + "'");
        link = parent_of.at(link);
      }
    }
  }

  static UrdfArm from_file(const std::string& path, const std::string& base_link, const std::string& tip_link,
                           const se3::Pose& tip_T_tool = se3::Pose::Identity()) {
    std::ifstream in(path);
    if (!in) throw FileError("cannot open URDF '" + path + "'");
    std::stringstream ss;
    ss << in.rdbuf();
    return from_string(ss.str(), base_link, tip_link, tip_T_tool, "'" + path + "'");
  }

  /// Reads "link_name x y z radius" lines; throws FileError naming the line for anything else.
  void load_collision_spheres(std::istream& in, const std::string& source = "<stream>") {
    std::vector<LinkSphere> spheres;
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
      std::istringstream ls(line);
      std::string name;
      if (!(ls >> name)) continue;
      double x, y, z, r;
      std::string extra;
      if (!(ls >> x >> y >> z >> r) || (ls >> extra))
        throw FileError("spheres " + source + " line " + std::to_string(number) + ": expected 'link x y z radius'");
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || !std::isfinite(r) || !(r > 0.0))
        throw FileError("spheres " + source + " line " + std::to_string(number) + ": non-finite value or radius <= 0");
      const int link = link_index(name);
      if (link < 0) throw FileError("spheres " + source + " line " + std::to_string(number) + ": no link '" + name + "' in the chain");
      spheres.push_back(LinkSphere{link, Eigen::Vector3d(x, y, z), r});
    }
    spheres_ = std::move(spheres);
  }

  int dof() const { return static_cast<int>(lower_.size()); }
  int num_links() const { return static_cast<int>(link_names_.size()); }
  Configuration lower_limits() const { return lower_; }
  Configuration upper_limits() const { return upper_; }
  const std::vector<std::string>& link_names() const { return link_names_; }
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  int link_index(const std::string& name) const {
    for (std::size_t i = 0; i < link_names_.size(); ++i)
      if (link_names_[i] == name) return static_cast<int>(i);
    return -1;
  }

  /// world_T_link for every link of the chain (base first).
  void link_poses(const Configuration& q, std::span<se3::Pose> world_T_links) const {
    check_size(q);
    if (world_T_links.size() < link_names_.size()) detail::fail("UrdfArm link_poses: span too small");
    se3::Pose T = se3::Pose::Identity();
    world_T_links[0] = T;
    int dof_index = 0;
    for (std::size_t j = 0; j < joints_.size(); ++j) {
      T = T * joint_motion(joints_[j], joints_[j].kind == Kind::kFixed ? 0.0 : q[dof_index]);
      if (joints_[j].kind != Kind::kFixed) ++dof_index;
      world_T_links[j + 1] = T;
    }
  }

  se3::Pose tool_pose(const Configuration& q) const {
    check_size(q);
    se3::Pose T = se3::Pose::Identity();
    int dof_index = 0;
    for (const Joint& j : joints_) {
      T = T * joint_motion(j, j.kind == Kind::kFixed ? 0.0 : q[dof_index]);
      if (j.kind != Kind::kFixed) ++dof_index;
    }
    return T * tip_T_tool_;
  }

  /// Geometric Jacobian of the tool origin, rows [v; omega], world frame.
  Eigen::Matrix<double, 6, Eigen::Dynamic> tool_jacobian(const Configuration& q) const {
    check_size(q);
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> axes;  // world axis, point on it
    se3::Pose T = se3::Pose::Identity();
    int dof_index = 0;
    for (const Joint& j : joints_) {
      T = T * j.parent_T_joint;
      if (j.kind != Kind::kFixed) {
        axes.emplace_back(T.linear() * j.axis, T.translation());
        T = T * local_motion(j, q[dof_index++]);
      }
    }
    const Eigen::Vector3d p_tool = (T * tip_T_tool_).translation();
    Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, dof());
    int c = 0;
    for (const Joint& j : joints_) {
      if (j.kind == Kind::kFixed) continue;
      const auto& [a, o] = axes[static_cast<std::size_t>(c)];
      if (j.kind == Kind::kRevolute) {
        J.block<3, 1>(0, c) = a.cross(p_tool - o);
        J.block<3, 1>(3, c) = a;
      } else {
        J.block<3, 1>(0, c) = a;
        J.block<3, 1>(3, c).setZero();
      }
      ++c;
    }
    return J;
  }

  Configuration random_configuration(Rng& rng) const { return uniform_in_limits(lower_, upper_, rng); }

  std::span<const LinkSphere> collision_spheres() const { return spheres_; }
  /// Links within two joints of each other along the chain are not checked against each other.
  bool self_collision_excluded(int a, int b) const { return std::abs(a - b) <= 2; }

 private:
  enum class Kind { kRevolute, kPrismatic, kFixed };
  struct Joint {
    Kind kind = Kind::kFixed;
    se3::Pose parent_T_joint = se3::Pose::Identity();
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  };
  static se3::Pose local_motion(const Joint& j, double q) {
    se3::Pose M = se3::Pose::Identity();
    if (j.kind == Kind::kRevolute) M.linear() = Eigen::AngleAxisd(q, j.axis).toRotationMatrix();
    else if (j.kind == Kind::kPrismatic) M.translation() = q * j.axis;
    return M;
  }
  static se3::Pose joint_motion(const Joint& j, double q) { return j.parent_T_joint * local_motion(j, q); }
  void check_size(const Configuration& q) const {
    if (q.size() != dof())
      detail::fail("UrdfArm configuration has " + std::to_string(q.size()) + " joints, the arm has " + std::to_string(dof()));
  }

  std::vector<Joint> joints_;
  std::vector<std::string> link_names_, joint_names_;
  Configuration lower_, upper_;
  se3::Pose tip_T_tool_ = se3::Pose::Identity();
  std::vector<LinkSphere> spheres_;
};

static_assert(Robot<UrdfArm>);
static_assert(SphereRobot<UrdfArm>);

}  // namespace nodtamp::robot

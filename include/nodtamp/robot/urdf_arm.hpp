#pragma once
/// @file urdf_arm.hpp
/// A serial arm loaded from URDF (parsed by urdfdom) as a type that satisfies robot::Robot, and with collision
/// spheres given beside it, robot::SphereRobot. Users link the urdf component (`find_package(nodtamp COMPONENTS
/// urdf)`, target `nodtamp::urdf`, which brings urdfdom); the rest of nodtamp does not need it.
///
/// The chain runs from `base_link` to `tip_link`. The base may be an ancestor of the tip or any frame fixed to one
/// (ur_description's `base` beside `base_link`). Revolute, continuous and prismatic joints are degrees of freedom
/// (continuous joints get limits +-2 pi), fixed joints fold into the next transform. world_T_link =
/// world_T_base (set_base) * base_T_link; the tool frame is the tip link moved by tip_T_tool.
///
/// Self-collision: links on one rigid body (joined by fixed joints) or on two bodies joined by one movable joint
/// are never checked against each other; further pairs come from an SRDF file's <disable_collisions> (load_srdf)
/// or disable_collisions(). Collision spheres: a text file of lines "link_name x y z radius" (link frame, metres),
/// '#' starting a comment.
///
/// Errors: malformed input throws FileError naming the element and the problem; urdfdom's console messages are
/// captured into that message rather than printed (console_bridge's output handler is swapped while urdfdom parses,
/// under a lock: do not log through console_bridge from other threads while a URDF loads).
/// Thread safety: const members are safe from several threads.

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>  // brings urdfdom's XML parser, which detail/urdf_xml.hpp reads through

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/robot/detail/urdf_xml.hpp"
#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::robot {

namespace detail_urdf {

/// Collects console_bridge messages (urdfdom's reasons) while it is installed; restores the previous handler and
/// level when it goes. One at a time (the lock), since console_bridge's handler is global.
class CapturedConsole : public console_bridge::OutputHandler {
 public:
  CapturedConsole() : lock_(mutex()), previous_(console_bridge::getOutputHandler()), level_(console_bridge::getLogLevel()) {
    console_bridge::useOutputHandler(this);
    console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  }
  ~CapturedConsole() override {
    console_bridge::setLogLevel(level_);
    console_bridge::useOutputHandler(previous_);
  }
  CapturedConsole(const CapturedConsole&) = delete;
  CapturedConsole& operator=(const CapturedConsole&) = delete;
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) messages_.push_back(text);
  }
  /// The messages joined by "; " (empty when urdfdom said nothing).
  std::string text() const {
    std::string out;
    for (const auto& m : messages_) out += (out.empty() ? "" : "; ") + m;
    return out;
  }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  console_bridge::OutputHandler* previous_;
  console_bridge::LogLevel level_;
  std::vector<std::string> messages_;
};

/// Reads `count` finite numbers separated by spaces from `text`; false for anything else (words, NaN, inf, more or
/// fewer numbers).
inline bool finite_numbers(const std::string& text, int count) {
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  for (int i = 0; i < count; ++i) {
    std::string word;
    if (!(in >> word)) return false;
    std::size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(word, &used);
    } catch (const std::exception&) {
      return false;
    }
    if (used != word.size() || !std::isfinite(value)) return false;
  }
  std::string extra;
  return !(in >> extra);
}

}  // namespace detail_urdf

class UrdfArm {
 public:
  using Configuration = Eigen::VectorXd;

  /// Parses URDF text; throws FileError when it is malformed or no chain base -> tip exists.
  static UrdfArm from_string(const std::string& urdf_xml, const std::string& base_link, const std::string& tip_link,
                             const se3::Pose& tip_T_tool = se3::Pose::Identity(), const std::string& source = "<string>") {
    se3::require_pose(tip_T_tool, "UrdfArm tip_T_tool");
    check_urdf(urdf_xml, source);
    urdf::ModelInterfaceSharedPtr model;
    std::string reason;
    {
      detail_urdf::CapturedConsole console;
      try {
        model = urdf::parseURDF(urdf_xml);
      } catch (const std::exception& e) {
        reason = e.what();
      }
      if (reason.empty()) reason = console.text();
    }
    if (!model) throw FileError("URDF " + source + ": " + (reason.empty() ? "urdfdom rejected it without a reason" : reason));
    UrdfArm arm;
    arm.tip_T_tool_ = tip_T_tool;
    for (const auto& [name, link] : model->links_) arm.model_links_.insert(name);
    arm.build_chain(*model, base_link, tip_link, source);
    return arm;
  }

  static UrdfArm from_file(const std::string& path, const std::string& base_link, const std::string& tip_link,
                           const se3::Pose& tip_T_tool = se3::Pose::Identity()) {
    return from_string(detail::read_file(path, "URDF"), base_link, tip_link, tip_T_tool, "'" + path + "'");
  }

  /// Checks what urdfdom handles badly or reports only on the console, before it sees the text: bytes that are
  /// not UTF-8 (TinyXML reads past the end of a truncated sequence), joint graphs that are not a forest (a joint
  /// whose parent is its child, a link with two parent joints, a cycle: urdfdom links them into shared_ptr cycles
  /// it never frees), joint numbers that are not finite, revolute and prismatic joints without <limit lower upper>
  /// (urdfdom would freeze them at [0, 0]). Found by tests/fuzz/urdf_fuzz.cpp and by users.
  static void check_urdf(const std::string& urdf_xml, const std::string& source) {
    check_text(urdf_xml, "URDF " + source);
    const detail_xml::Document doc = detail_xml::parse(urdf_xml);
    if (!doc.error.empty()) throw FileError("URDF " + source + ": not well-formed XML (" + doc.error + ")");
    if (doc.root.name != "robot") throw FileError("URDF " + source + ": no <robot> element");
    std::map<std::string, std::string> parent_of;  // child link -> parent link
    for (const auto& j : doc.root.children) {
      if (j.name != "joint") continue;
      const std::string* name = j.attribute("name");
      const std::string where = "URDF " + source + " line " + std::to_string(j.line) + ": joint '" + (name ? *name : "?") + "'";
      check_joint_numbers(j, where);
      const auto* parent = j.child("parent");
      const auto* child = j.child("child");
      const std::string* parent_link = parent ? parent->attribute("link") : nullptr;
      const std::string* child_link = child ? child->attribute("link") : nullptr;
      if (!parent_link || !child_link) continue;  // urdfdom reports the missing element
      if (*parent_link == *child_link) throw FileError(where + " connects link '" + *child_link + "' to itself");
      if (!parent_of.emplace(*child_link, *parent_link).second)
        throw FileError(where + ": link '" + *child_link + "' is the child of more than one joint");
    }
    for (const auto& [start, unused] : parent_of) {
      std::string link = start;
      for (std::size_t steps = 0; parent_of.count(link); ++steps) {
        if (steps > parent_of.size()) throw FileError("URDF " + source + ": the joints form a cycle through link '" + start + "'");
        link = parent_of.at(link);
      }
    }
  }

  // ---- placing the arm ------------------------------------------------------------------------------------
  /// world_T_base: where the chain's base frame is in the world (identity by default).
  void set_base(const se3::Pose& world_T_base) {
    se3::require_pose(world_T_base, "UrdfArm base pose");
    world_T_base_ = world_T_base;
  }
  const se3::Pose& base() const { return world_T_base_; }

  // ---- self-collision rules -------------------------------------------------------------------------------
  /// Never checks links `link_a` and `link_b` against each other. Throws InvalidArgument for a name that is no link
  /// of the URDF; a pair with a link outside the chain is ignored (returns false), as SRDF files name every link.
  bool disable_collisions(const std::string& link_a, const std::string& link_b) {
    for (const auto* name : {&link_a, &link_b})
      if (!model_links_.count(*name)) detail::fail("UrdfArm disable_collisions: the URDF has no link '" + *name + "'");
    const int a = link_index(link_a), b = link_index(link_b);
    if (a < 0 || b < 0) return false;
    disabled_.insert({std::min(a, b), std::max(a, b)});
    return true;
  }
  /// Reads SRDF text and disables every <disable_collisions link1 link2> pair within the chain (other SRDF
  /// elements are ignored). Returns the number of pairs applied; throws FileError naming the line for a missing
  /// attribute or a link the URDF does not have. Nothing changes when it throws.
  int load_srdf_string(const std::string& srdf_xml, const std::string& source = "<string>") {
    check_text(srdf_xml, "SRDF " + source);
    const detail_xml::Document doc = detail_xml::parse(srdf_xml);
    if (!doc.error.empty()) throw FileError("SRDF " + source + ": not well-formed XML (" + doc.error + ")");
    if (doc.root.name != "robot") throw FileError("SRDF " + source + ": no <robot> element");
    std::vector<std::pair<int, int>> pairs;
    for (const auto& e : doc.root.children) {
      if (e.name != "disable_collisions") continue;
      const std::string where = "SRDF " + source + " line " + std::to_string(e.line) + ": <disable_collisions>";
      const std::string* a = e.attribute("link1");
      const std::string* b = e.attribute("link2");
      if (!a || !b) throw FileError(where + " needs link1 and link2");
      for (const auto* name : {a, b})
        if (!model_links_.count(*name)) throw FileError(where + " names link '" + *name + "', which the URDF does not have");
      const int ia = link_index(*a), ib = link_index(*b);
      if (ia >= 0 && ib >= 0) pairs.emplace_back(std::min(ia, ib), std::max(ia, ib));
    }
    disabled_.insert(pairs.begin(), pairs.end());
    return static_cast<int>(pairs.size());
  }
  int load_srdf(const std::string& path) { return load_srdf_string(detail::read_file(path, "SRDF"), "'" + path + "'"); }
  /// The pairs disabled beyond the adjacency rule, as link indices (a < b).
  const std::set<std::pair<int, int>>& disabled_pairs() const { return disabled_; }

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
  /// True for the degrees of freedom that come from continuous joints (limits +-2 pi; not wrapped by the planners).
  const std::vector<bool>& continuous_joints() const { return continuous_; }
  /// True for the degrees of freedom that are angles (revolute and continuous joints; robot::RobotWithRevoluteJoints).
  const std::vector<bool>& revolute_joints() const { return revolute_; }
  int link_index(const std::string& name) const {
    for (std::size_t i = 0; i < link_names_.size(); ++i)
      if (link_names_[i] == name) return static_cast<int>(i);
    return -1;
  }

  /// world_T_link for every link of the chain (base first).
  void link_poses(const Configuration& q, std::span<se3::Pose> world_T_links) const {
    check_size(q);
    if (world_T_links.size() < link_names_.size()) detail::fail("UrdfArm link_poses: span too small");
    se3::Pose T = world_T_base_;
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
    se3::Pose T = world_T_base_;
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
    se3::Pose T = world_T_base_;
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
  /// True for links on one rigid body or on two bodies joined by one movable joint, and for disabled pairs.
  bool self_collision_excluded(int a, int b) const {
    if (a == b) return true;
    if (a < 0 || b < 0 || a >= num_links() || b >= num_links()) return true;  // no such link: nothing to check
    if (std::abs(body_[static_cast<std::size_t>(a)] - body_[static_cast<std::size_t>(b)]) <= 1) return true;
    return disabled_.count({std::min(a, b), std::max(a, b)}) > 0;
  }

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
  static se3::Pose origin_of(const urdf::Joint& j) {
    const auto& p = j.parent_to_joint_origin_transform;
    double qx, qy, qz, qw;
    p.rotation.getQuaternion(qx, qy, qz, qw);
    return se3::make_pose(Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix(),
                          Eigen::Vector3d(p.position.x, p.position.y, p.position.z));
  }
  void check_size(const Configuration& q) const {
    if (q.size() != dof())
      detail::fail("UrdfArm configuration has " + std::to_string(q.size()) + " joints, the arm has " + std::to_string(dof()));
  }

  /// Only valid UTF-8 without NUL goes to the XML parser: TinyXML steps over a UTF-8 lead byte's whole sequence
  /// without looking, so a truncated sequence at the end of the text makes it read past the buffer.
  static void check_text(const std::string& text, const std::string& what) {
    for (std::size_t i = 0; i < text.size();) {
      const auto lead = static_cast<unsigned char>(text[i]);
      const std::size_t length = lead < 0x80 ? 1 : lead >= 0xC2 && lead <= 0xDF ? 2 : lead >= 0xE0 && lead <= 0xEF ? 3
                                 : lead >= 0xF0 && lead <= 0xF4 ? 4 : 0;
      bool valid = length > 0 && i + length <= text.size();
      for (std::size_t k = 1; valid && k < length; ++k) valid = (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80;
      if (!valid) throw FileError(what + ": byte " + std::to_string(i) + " is not valid UTF-8");
      if (lead == 0) throw FileError(what + ": byte " + std::to_string(i) + " is a NUL character");
      i += length;
    }
  }

  /// The numbers of one <joint>: origin xyz/rpy and axis xyz three finite numbers each, limit values finite, and
  /// revolute and prismatic joints with a <limit> that has both bounds.
  static void check_joint_numbers(const detail_xml::Element& joint, const std::string& where) {
    auto require = [&](const detail_xml::Element* e, const char* attribute, int count) {
      if (!e) return;
      if (const std::string* value = e->attribute(attribute); value && !detail_urdf::finite_numbers(*value, count))
        throw FileError(where + ": <" + e->name + " " + attribute + "=\"" + *value + "\"> is not " +
                        (count == 1 ? std::string("a finite number") : std::to_string(count) + " finite numbers"));
    };
    require(joint.child("origin"), "xyz", 3);
    require(joint.child("origin"), "rpy", 3);
    require(joint.child("axis"), "xyz", 3);
    const detail_xml::Element* limit = joint.child("limit");
    for (const char* a : {"lower", "upper", "effort", "velocity"}) require(limit, a, 1);
    const std::string* type = joint.attribute("type");
    if (type && (*type == "revolute" || *type == "prismatic")) {
      if (!limit) throw FileError(where + " (" + *type + ") has no <limit>");
      if (!limit->attribute("lower") || !limit->attribute("upper"))
        throw FileError(where + " (" + *type + ") has a <limit> without lower and upper: it would not move");
    }
  }

  /// The links and joints from base_link to tip_link, through the lowest ancestor of the tip that base_link is
  /// fixed to (itself when it is an ancestor).
  void build_chain(const urdf::ModelInterface& model, const std::string& base_link, const std::string& tip_link,
                   const std::string& source) {
    const std::string where = "URDF " + source + ": ";
    urdf::LinkConstSharedPtr link = model.getLink(tip_link);
    if (!link) throw FileError(where + "no link named '" + tip_link + "'");
    if (!model.getLink(base_link)) throw FileError(where + "no link named '" + base_link + "'");
    std::vector<urdf::JointConstSharedPtr> up_from_tip;  // tip's parent joint, its parent's, ... the root's child's
    std::vector<std::string> ancestors{tip_link};       // tip, its parent link, ..., the root
    for (urdf::JointConstSharedPtr j = link->parent_joint; j;) {
      up_from_tip.push_back(j);
      ancestors.push_back(j->parent_link_name);
      const urdf::LinkConstSharedPtr parent = model.getLink(j->parent_link_name);
      if (!parent) throw FileError(where + "joint '" + j->name + "' names a parent link '" + j->parent_link_name + "' that does not exist");
      if (ancestors.size() > model.links_.size() + 1) throw FileError(where + "the joints above '" + tip_link + "' form a cycle");
      j = parent->parent_joint;
    }
    // Up from the base to the first ancestor of the tip, through fixed joints only.
    se3::Pose common_T_base = se3::Pose::Identity();
    std::string common = base_link;
    while (std::find(ancestors.begin(), ancestors.end(), common) == ancestors.end()) {
      const urdf::JointConstSharedPtr j = model.getLink(common)->parent_joint;
      if (!j) throw FileError(where + "'" + tip_link + "' does not descend from '" + base_link + "' (nor from a link it is fixed to)");
      if (j->type != urdf::Joint::FIXED)
        throw FileError(where + "'" + tip_link + "' does not descend from '" + base_link + "': joint '" + j->name +
                        "' between '" + base_link + "' and the tip's ancestors moves (the base must be fixed to one)");
      common_T_base = origin_of(*j) * common_T_base;
      common = j->parent_link_name;
    }
    const auto common_at = static_cast<std::size_t>(std::find(ancestors.begin(), ancestors.end(), common) - ancestors.begin());
    link_names_ = {base_link};
    body_ = {0};
    if (common != base_link) {  // the base's own frame first, then the common ancestor, fixed to it
      joints_.push_back(Joint{Kind::kFixed, se3::inverse(common_T_base), Eigen::Vector3d::UnitZ()});
      link_names_.push_back(common);
      body_.push_back(0);
    }
    std::vector<double> lo, hi;
    for (std::size_t k = common_at; k-- > 0;) {
      const urdf::Joint& j = *up_from_tip[k];
      Joint out;
      out.parent_T_joint = origin_of(j);
      out.axis = Eigen::Vector3d(j.axis.x, j.axis.y, j.axis.z);
      if (!out.parent_T_joint.matrix().allFinite() || !out.axis.allFinite())
        throw FileError(where + "joint '" + j.name + "' has an origin or axis that is not finite");
      switch (j.type) {
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
        case urdf::Joint::PRISMATIC: {
          if (!(out.axis.norm() > 0.0)) throw FileError(where + "joint '" + j.name + "' has a zero axis");
          out.axis.normalize();
          out.kind = j.type == urdf::Joint::PRISMATIC ? Kind::kPrismatic : Kind::kRevolute;
          double l = -2.0 * std::numbers::pi, h = 2.0 * std::numbers::pi;
          if (j.type != urdf::Joint::CONTINUOUS) {
            if (!j.limits) throw FileError(where + "joint '" + j.name + "' has no <limit>");
            l = j.limits->lower;
            h = j.limits->upper;
          }
          if (!std::isfinite(l) || !std::isfinite(h) || !(l <= h))
            throw FileError(where + "joint '" + j.name + "' has invalid limits: lower " + std::to_string(l) +
                            " must not exceed upper " + std::to_string(h));
          lo.push_back(l);
          hi.push_back(h);
          joint_names_.push_back(j.name);
          continuous_.push_back(j.type == urdf::Joint::CONTINUOUS);
          revolute_.push_back(j.type != urdf::Joint::PRISMATIC);
          break;
        }
        case urdf::Joint::FIXED: out.kind = Kind::kFixed; break;
        default: throw FileError(where + "joint '" + j.name + "' is not revolute, continuous, prismatic or fixed");
      }
      joints_.push_back(out);
      link_names_.push_back(j.child_link_name);
      body_.push_back(body_.back() + (out.kind == Kind::kFixed ? 0 : 1));
    }
    if (joint_names_.empty()) throw FileError(where + "the chain '" + base_link + "' -> '" + tip_link + "' has no movable joint");
    lower_ = Eigen::Map<const Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
    upper_ = Eigen::Map<const Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));
  }

  std::vector<Joint> joints_;
  std::vector<std::string> link_names_, joint_names_;
  std::vector<int> body_;          ///< per link: index of its rigid body (links joined by fixed joints share one)
  std::vector<bool> continuous_, revolute_;  ///< per degree of freedom
  std::set<std::string> model_links_;  ///< every link of the URDF (SRDF files name links outside the chain too)
  std::set<std::pair<int, int>> disabled_;
  Configuration lower_, upper_;
  se3::Pose world_T_base_ = se3::Pose::Identity();
  se3::Pose tip_T_tool_ = se3::Pose::Identity();
  std::vector<LinkSphere> spheres_;
};

static_assert(Robot<UrdfArm>);
static_assert(SphereRobot<UrdfArm>);
static_assert(RobotWithRevoluteJoints<UrdfArm>);

}  // namespace nodtamp::robot

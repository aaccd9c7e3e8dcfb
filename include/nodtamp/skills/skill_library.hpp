#pragma once
/// @file skill_library.hpp
/// Saving and loading skill libraries: a versioned text format (docs/formats.md), field-independent (features
/// are recomputed from the stored cloud and poses with whatever descriptor field the user plugs in).
///
/// Format, one token stream (whitespace separated):
///   nodtamp-skills 1
///   skills <count>
///   then per skill:
///     skill <name> <label> <object> <frame> <category>
///     frame_demo <tx ty tz qw qx qy qz>
///     object_demo <tx ty tz qw qx qy qz>
///     cloud <N>      followed by N lines "x y z" (object frame, metres)
///     steps <K>      followed by K lines "gripper  <object_T_frame: 7 numbers>  <object_T_ee: 7 numbers>"
///   end
/// Poses are a translation and a unit quaternion (w first). Names contain no whitespace.

#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::skills {

namespace detail_lib {

inline void write_pose(std::ostream& out, const se3::Pose& T) {
  const Eigen::Quaterniond q(T.linear());
  out << T.translation().x() << ' ' << T.translation().y() << ' ' << T.translation().z() << ' ' << q.w() << ' '
      << q.x() << ' ' << q.y() << ' ' << q.z();
}

class Reader {
 public:
  Reader(std::istream& in, std::string source) : in_(in), source_(std::move(source)) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw FileError("skill library " + source_ + ": " + what);
  }
  std::string word(const char* what) {
    std::string w;
    if (!(in_ >> w)) fail(std::string("truncated: expected ") + what);
    return w;
  }
  void expect(const char* keyword) {
    const std::string w = word(keyword);
    if (w != keyword) fail(std::string("expected '") + keyword + "', found '" + w + "'");
  }
  double number(const char* what) {
    const std::string w = word(what);
    char* end = nullptr;
    const double v = std::strtod(w.c_str(), &end);
    if (end == w.c_str() || *end != '\0') fail(std::string("expected a number for ") + what + ", found '" + w + "'");
    if (!std::isfinite(v)) fail(std::string(what) + " is not finite");
    return v;
  }
  long count(const char* what, long max) {
    const double v = number(what);
    if (v < 0 || v != std::floor(v) || v > static_cast<double>(max))
      fail(std::string(what) + " must be a whole number in [0, " + std::to_string(max) + "]");
    return static_cast<long>(v);
  }
  se3::Pose pose(const char* what) {
    double v[7];
    for (double& x : v) x = number(what);
    Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-6) fail(std::string(what) + " has a quaternion that is not unit length");
    return se3::make_pose(q.normalized().toRotationMatrix(), Eigen::Vector3d(v[0], v[1], v[2]));
  }

 private:
  std::istream& in_;
  std::string source_;
};

}  // namespace detail_lib

/// Writes skills to a stream in the format above (full double precision).
inline void write_skills(std::ostream& out, const std::vector<Skill>& skills) {
  out << std::setprecision(std::numeric_limits<double>::max_digits10);
  out << "nodtamp-skills 1\nskills " << skills.size() << '\n';
  for (const Skill& s : skills) {
    for (const std::string* name : {&s.name, &s.label, &s.object, &s.frame, &s.category})
      if (name->empty() || name->find_first_of(" \t\n\r") != std::string::npos)
        detail::fail("skill names must be non-empty without whitespace: '" + *name + "'");
    if (s.object_T_frame.size() != s.size() || s.gripper.size() != s.size())
      detail::fail("skill '" + s.name + "' has per-step arrays of different lengths");
    out << "skill " << s.name << ' ' << s.label << ' ' << s.object << ' ' << s.frame << ' ' << s.category << '\n';
    out << "frame_demo ";
    detail_lib::write_pose(out, s.world_T_frame_demo);
    out << "\nobject_demo ";
    detail_lib::write_pose(out, s.world_T_object_demo);
    out << "\ncloud " << s.object_cloud.cols() << '\n';
    for (Eigen::Index i = 0; i < s.object_cloud.cols(); ++i)
      out << s.object_cloud(0, i) << ' ' << s.object_cloud(1, i) << ' ' << s.object_cloud(2, i) << '\n';
    out << "steps " << s.size() << '\n';
    for (std::size_t t = 0; t < s.size(); ++t) {
      out << s.gripper[t] << ' ';
      detail_lib::write_pose(out, s.object_T_frame[t]);
      out << ' ';
      detail_lib::write_pose(out, s.object_T_ee[t]);
      out << '\n';
    }
  }
  out << "end\n";
}

/// Reads skills written by write_skills; throws FileError naming the source and the problem.
inline std::vector<Skill> read_skills(std::istream& in, const std::string& source = "<stream>") {
  detail_lib::Reader r(in, source);
  r.expect("nodtamp-skills");
  if (r.word("version") != "1") r.fail("unsupported version (this reader knows version 1)");
  r.expect("skills");
  const long n = r.count("skill count", 100000);
  std::vector<Skill> skills;
  for (long k = 0; k < n; ++k) {
    r.expect("skill");
    Skill s;
    s.name = r.word("skill name");
    s.label = r.word("label");
    s.object = r.word("object");
    s.frame = r.word("frame");
    s.category = r.word("category");
    r.expect("frame_demo");
    s.world_T_frame_demo = r.pose("frame_demo pose");
    r.expect("object_demo");
    s.world_T_object_demo = r.pose("object_demo pose");
    r.expect("cloud");
    const long points = r.count("cloud size", 10'000'000);
    // Grown as the numbers arrive, so a large count in a short (truncated or corrupted) file allocates nothing.
    std::vector<double> xyz;
    for (long i = 0; i < 3 * points; ++i) xyz.push_back(r.number("cloud point"));
    s.object_cloud = Eigen::Map<const Eigen::Matrix3Xd>(xyz.data(), 3, points);
    r.expect("steps");
    const long steps = r.count("step count", 10'000'000);
    for (long t = 0; t < steps; ++t) {
      s.gripper.push_back(r.number("gripper"));
      s.object_T_frame.push_back(r.pose("object_T_frame"));
      s.object_T_ee.push_back(r.pose("object_T_ee"));
    }
    skills.push_back(std::move(s));
  }
  r.expect("end");
  return skills;
}

inline void save_skills(const std::string& path, const std::vector<Skill>& skills) {
  std::ofstream out(path);
  if (!out) throw FileError("cannot open '" + path + "' for writing");
  write_skills(out, skills);
  if (!out) throw FileError("failed writing '" + path + "'");
}

inline std::vector<Skill> load_skills(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError("cannot open skill library '" + path + "'");
  return read_skills(in, "'" + path + "'");
}

}  // namespace nodtamp::skills

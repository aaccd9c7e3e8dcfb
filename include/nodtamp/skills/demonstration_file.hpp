#pragma once
/// @file demonstration_file.hpp
/// The demonstration text format (docs/world.md, "Demonstration files"): a labelled demonstration
/// <l, o, f, S, a> recorded at a fixed rate, read into / written from skills::Demonstration.
///
///   nodtamp_demonstration 1
///   name <name>
///   rate_hz <hz>
///   frames <K> <name_1> ... <name_K>          frame names of S (includes "ee", the measured tool pose)
///   category <frame> <category>               zero or more (e.g. "category mug mug")
///   start_configuration <n> <q_1> ... <q_n>   optional: the robot's joint configuration at step 0
///   steps <N>
///   <l> <o> <f> <gripper> <ee target pose> <pose of frame_1> ... <pose of frame_K>    N lines
///   end
///
/// A pose is 7 numbers "tx ty tz qw qx qy qz" (metres, unit quaternion). gripper: 1 = open, 0 = closed.
/// Lines starting with '#' and blank lines are ignored. Every problem throws FileError naming file and line.

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/se3/se3.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::skills {

/// A demonstration with what the file adds around it.
struct DemonstrationFile {
  skills::Demonstration demonstration;
  std::vector<std::string> frames;                ///< the frame names of every step's S, in file order
  std::map<std::string, std::string> categories;  ///< frame name -> object category
  std::vector<double> start_configuration;        ///< empty when the file has none
};

namespace detail_demo {

inline void write_pose(std::ostream& os, const se3::Pose& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation();
  os << ' ' << t.x() << ' ' << t.y() << ' ' << t.z() << ' ' << q.w() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z();
}

struct Reader {
  std::istream& in;
  std::string file;
  int line_no = 0;

  [[noreturn]] void error(const std::string& what) const {
    throw FileError("nodtamp: " + file + ":" + std::to_string(line_no) + ": " + what);
  }
  /// The next non-blank, non-comment line, split into words; throws at end of file.
  std::vector<std::string> next(const char* expecting) {
    std::string line;
    while (std::getline(in, line)) {
      ++line_no;
      const auto first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos || line[first] == '#') continue;
      std::istringstream ss(line);
      std::vector<std::string> words;
      for (std::string w; ss >> w;) words.push_back(w);
      // Other whitespace (\v, \f) also separates words: a line of only such characters is blank too.
      if (words.empty()) continue;
      return words;
    }
    ++line_no;
    error(std::string("unexpected end of file (truncated?), expecting ") + expecting);
  }
  double number(const std::string& w, const char* what) const {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(w, &used);
    } catch (const std::exception&) {
      error(std::string("'") + w + "' is not a number (" + what + ")");
    }
    if (used != w.size() || !std::isfinite(v)) error(std::string("'") + w + "' is not a finite number (" + what + ")");
    return v;
  }
  long integer(const std::string& w, const char* what) const {
    const double v = number(w, what);
    if (v != std::floor(v) || v < 0 || v > 1e9) error(std::string("'") + w + "' is not a count (" + what + ")");
    return static_cast<long>(v);
  }
  std::vector<std::string> keyed(const char* key, std::size_t min_words) {
    auto w = next(key);
    if (w[0] != key) error(std::string("expected '") + key + "', found '" + w[0] + "'");
    if (w.size() < min_words) error(std::string("'") + key + "' line is too short");
    return w;
  }
  se3::Pose pose(const std::vector<std::string>& w, std::size_t at, const std::string& what) const {
    double v[7];
    for (int k = 0; k < 7; ++k) v[k] = number(w[at + static_cast<std::size_t>(k)], what.c_str());
    Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-6) error("quaternion of " + what + " is not unit length");
    return se3::make_pose(q.normalized().toRotationMatrix(), Eigen::Vector3d(v[0], v[1], v[2]));
  }
};

}  // namespace detail_demo

/// Writes the demonstration; S of every step must hold a pose for each name in `frames`.
inline void write_demonstration(std::ostream& os, const DemonstrationFile& f) {
  const auto& d = f.demonstration;
  if (d.name.empty() || d.name.find_first_of(" \t\n") != std::string::npos) nodtamp::detail::fail("demonstration name must be one word");
  if (!(d.rate_hz > 0.0)) nodtamp::detail::fail("demonstration rate_hz must be > 0");
  os << std::setprecision(17);
  os << "nodtamp_demonstration 1\nname " << d.name << "\nrate_hz " << d.rate_hz << "\nframes " << f.frames.size();
  for (const auto& n : f.frames) os << ' ' << n;
  os << '\n';
  for (const auto& [frame, cat] : f.categories) os << "category " << frame << ' ' << cat << '\n';
  if (!f.start_configuration.empty()) {
    os << "start_configuration " << f.start_configuration.size();
    for (double q : f.start_configuration) os << ' ' << q;
    os << '\n';
  }
  os << "steps " << d.steps.size() << '\n';
  os << "# label object frame gripper ee_target(tx ty tz qw qx qy qz)";
  for (const auto& n : f.frames) os << ' ' << n << "(7)";
  os << '\n';
  for (std::size_t i = 0; i < d.steps.size(); ++i) {
    const auto& s = d.steps[i];
    for (const std::string* w : {&s.label, &s.object, &s.frame})
      if (w->empty() || w->find_first_of(" \t\n") != std::string::npos)
        nodtamp::detail::fail("demonstration step " + std::to_string(i) + ": labels must be single words");
    os << s.label << ' ' << s.object << ' ' << s.frame << ' ' << s.gripper;
    detail_demo::write_pose(os, s.world_T_ee_target);
    for (const auto& n : f.frames) {
      const auto it = s.world_T_frames.find(n);
      if (it == s.world_T_frames.end()) nodtamp::detail::fail("demonstration step " + std::to_string(i) + " has no pose for '" + n + "'");
      detail_demo::write_pose(os, it->second);
    }
    os << '\n';
  }
  os << "end\n";
}

inline void save_demonstration(const std::string& path, const DemonstrationFile& f) {
  std::ofstream os(path);
  if (!os) throw FileError("nodtamp: cannot open '" + path + "' for writing");
  write_demonstration(os, f);
  if (!os) throw FileError("nodtamp: writing '" + path + "' failed");
}

/// Reads the format above; `file` names the source in error messages.
inline DemonstrationFile read_demonstration(std::istream& in, const std::string& file = "<stream>") {
  detail_demo::Reader r{in, file};
  DemonstrationFile out;
  auto w = r.next("the header 'nodtamp_demonstration 1'");
  if (w.size() != 2 || w[0] != "nodtamp_demonstration") r.error("not a demonstration file (expected 'nodtamp_demonstration 1')");
  if (w[1] != "1") r.error("unsupported demonstration format version '" + w[1] + "'");
  w = r.keyed("name", 2);
  out.demonstration.name = w[1];
  w = r.keyed("rate_hz", 2);
  out.demonstration.rate_hz = r.number(w[1], "rate_hz");
  if (!(out.demonstration.rate_hz > 0)) r.error("rate_hz must be > 0");
  w = r.keyed("frames", 2);
  const long k = r.integer(w[1], "frame count");
  if (static_cast<long>(w.size()) != k + 2) r.error("frames says " + w[1] + " names but lists " + std::to_string(w.size() - 2));
  out.frames.assign(w.begin() + 2, w.end());
  w = r.next("'category', 'start_configuration' or 'steps'");
  while (w[0] == "category" || w[0] == "start_configuration") {
    if (w[0] == "category") {
      if (w.size() != 3) r.error("'category' needs a frame and a category");
      out.categories[w[1]] = w[2];
    } else {
      if (w.size() < 2) r.error("'start_configuration' needs a count");
      const long n = r.integer(w[1], "joint count");
      if (static_cast<long>(w.size()) != n + 2) r.error("start_configuration says " + w[1] + " joints but lists " + std::to_string(w.size() - 2));
      for (long i = 0; i < n; ++i) out.start_configuration.push_back(r.number(w[static_cast<std::size_t>(i + 2)], "joint value"));
    }
    w = r.next("'steps'");
  }
  if (w[0] != "steps" || w.size() != 2) r.error("expected 'steps <N>', found '" + w[0] + "'");
  const long n = r.integer(w[1], "step count");
  const std::size_t expected = 4 + 7 * (1 + out.frames.size());
  for (long i = 0; i < n; ++i) {
    w = r.next("a step line");
    if (w[0] == "end") r.error("file ends after " + std::to_string(i) + " of " + std::to_string(n) + " steps (truncated?)");
    if (w.size() != expected)
      r.error("step " + std::to_string(i) + " has " + std::to_string(w.size()) + " fields, expected " + std::to_string(expected));
    skills::DemoStep s;
    s.label = w[0];
    s.object = w[1];
    s.frame = w[2];
    s.gripper = r.number(w[3], "gripper");
    if (s.gripper < 0.0 || s.gripper > 1.0) r.error("gripper must lie in [0, 1]");
    s.world_T_ee_target = r.pose(w, 4, "ee target");
    for (std::size_t f = 0; f < out.frames.size(); ++f) s.world_T_frames[out.frames[f]] = r.pose(w, 11 + 7 * f, out.frames[f]);
    out.demonstration.steps.push_back(std::move(s));
  }
  w = r.next("'end'");
  if (w[0] != "end") r.error("expected 'end' after the last step, found '" + w[0] + "'");
  return out;
}

inline DemonstrationFile load_demonstration(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError("nodtamp: cannot open demonstration file '" + path + "'");
  return read_demonstration(in, path);
}

}  // namespace nodtamp::skills

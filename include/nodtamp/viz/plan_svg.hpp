#pragma once
/// @file plan_svg.hpp
/// A self-contained SVG picture of a planned (and executed) trial: a top view (x-y) and a side view (x-z) of the
/// observed point clouds, optional outlines of true meshes, the hand's path coloured by kind (transit/transfer
/// motion, straight-line interpolation, adapted skill), key frames, and where a failure happened.
/// Depends on Eigen only; any robot, scene and plan can be drawn by filling PlanPicture.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"

namespace nodtamp::viz {

struct PathPiece {
  std::string kind;  ///< "motion", "interpolation" or "skill" (colours), anything else drawn grey
  std::string label;
  std::vector<Eigen::Vector3d> points;  ///< hand (tool) positions, world frame
};

struct PlanPicture {
  std::string title;
  std::vector<std::string> subtitle_lines;
  std::map<std::string, Eigen::Matrix3Xd> clouds;  ///< observed clouds, world frame
  std::vector<std::vector<Eigen::Vector3d>> outlines;  ///< optional true geometry, drawn as faint points
  std::vector<PathPiece> path;
  std::vector<Eigen::Vector3d> key_frames;  ///< e.g. grasp and release points
  /// Optional: the arm at key frames (e.g. start, grasp, release), each a polyline through its link origins from
  /// the base to the tool, world frame.
  std::vector<std::vector<Eigen::Vector3d>> arm_key_frames;
  std::optional<Eigen::Vector3d> failure;   ///< where it failed, if it did
  std::string failure_text;
};

namespace detail_svg {
inline std::string colour_of(const std::string& kind) {
  if (kind == "motion") return "#1f77b4";
  if (kind == "interpolation") return "#ff7f0e";
  if (kind == "skill") return "#2ca02c";
  return "#7f7f7f";
}
inline std::string cloud_colour(std::size_t i) {
  static const char* palette[] = {"#8c564b", "#9467bd", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"};
  return palette[i % 6];
}
inline std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}
}  // namespace detail_svg

/// The SVG document for a picture: two panels side by side, a legend and the subtitle lines.
/// Writes a rendered page (render_svg, render_html) to `path`; throws FileError naming the path when it cannot be
/// opened (a missing folder, no permission) or written, so that a picture is never reported that was not saved.
inline void save_page(const std::string& path, const std::string& page) {
  std::ofstream os(path, std::ios::binary | std::ios::trunc);
  if (!os) throw FileError("nodtamp: cannot open '" + path + "' for writing");
  os << page;
  os.flush();
  if (!os) throw FileError("nodtamp: writing '" + path + "' failed");
}

inline std::string render_svg(const PlanPicture& pic) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  auto grow = [&](const Eigen::Vector3d& p) {
    if (!p.allFinite()) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const auto& [name, c] : pic.clouds)
    for (Eigen::Index i = 0; i < c.cols(); ++i) grow(c.col(i));
  for (const auto& piece : pic.path)
    for (const auto& p : piece.points) grow(p);
  for (const auto& arm : pic.arm_key_frames)
    for (const auto& p : arm) grow(p);
  if (!(lo.array() <= hi.array()).all()) {
    lo = Eigen::Vector3d::Zero();
    hi = Eigen::Vector3d::Ones();
  }
  lo.array() -= 0.05;
  hi.array() += 0.05;
  const double panel = 420.0, margin = 30.0, header = 70.0 + 16.0 * static_cast<double>(pic.subtitle_lines.size());
  const double width = 2 * panel + 3 * margin, height = header + panel + 2 * margin + 40.0;
  const double extent = std::max({hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z()});
  const double scale = panel / extent;
  // Panel 0: top view (x right, y up); panel 1: side view (x right, z up).
  auto to_screen = [&](const Eigen::Vector3d& p, int view) {
    const double u = (p.x() - lo.x()) * scale;
    const double v = ((view == 0 ? p.y() - lo.y() : p.z() - lo.z())) * scale;
    const double x0 = margin + view * (panel + margin);
    return Eigen::Vector2d(x0 + u, header + panel - v);
  };
  std::ostringstream svg;
  svg.setf(std::ios::fixed);
  svg.precision(1);
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << margin << "\" y=\"24\" font-size=\"16\" font-weight=\"bold\">" << detail_svg::escape(pic.title)
      << "</text>\n";
  for (std::size_t i = 0; i < pic.subtitle_lines.size(); ++i)
    svg << "<text x=\"" << margin << "\" y=\"" << 44 + 16 * i << "\">" << detail_svg::escape(pic.subtitle_lines[i]) << "</text>\n";
  for (int view = 0; view < 2; ++view) {
    const double x0 = margin + view * (panel + margin);
    svg << "<rect x=\"" << x0 << "\" y=\"" << header << "\" width=\"" << panel << "\" height=\"" << panel
        << "\" fill=\"#fafafa\" stroke=\"#cccccc\"/>\n";
    svg << "<text x=\"" << x0 + 4 << "\" y=\"" << header + 14 << "\" fill=\"#555\">"
        << (view == 0 ? "top view (x right, y up)" : "side view (x right, z up)") << "</text>\n";
    for (const auto& outline : pic.outlines)
      for (const auto& p : outline) {
        const auto s = to_screen(p, view);
        svg << "<circle cx=\"" << s.x() << "\" cy=\"" << s.y() << "\" r=\"0.6\" fill=\"#dddddd\"/>\n";
      }
    std::size_t ci = 0;
    for (const auto& [name, c] : pic.clouds) {
      const std::string colour = detail_svg::cloud_colour(ci++);
      const Eigen::Index stride = std::max<Eigen::Index>(1, c.cols() / 600);
      for (Eigen::Index i = 0; i < c.cols(); i += stride) {
        const auto s = to_screen(c.col(i), view);
        svg << "<circle cx=\"" << s.x() << "\" cy=\"" << s.y() << "\" r=\"1.1\" fill=\"" << colour << "\" fill-opacity=\"0.6\"/>\n";
      }
      if (c.cols() > 0) {
        const auto s = to_screen(c.rowwise().mean(), view);
        svg << "<text x=\"" << s.x() + 6 << "\" y=\"" << s.y() - 6 << "\" fill=\"" << colour << "\">" << detail_svg::escape(name) << "</text>\n";
      }
    }
    for (const auto& arm : pic.arm_key_frames) {  // under the hand path, so the path stays readable
      if (arm.size() < 2) continue;
      svg << "<polyline fill=\"none\" stroke=\"#444444\" stroke-opacity=\"0.55\" stroke-width=\"3\" "
             "stroke-linejoin=\"round\" points=\"";
      for (const auto& p : arm) {
        const auto s = to_screen(p, view);
        svg << s.x() << ',' << s.y() << ' ';
      }
      svg << "\"/>\n";
    }
    for (const auto& piece : pic.path) {
      if (piece.points.size() < 2) continue;
      svg << "<polyline fill=\"none\" stroke=\"" << detail_svg::colour_of(piece.kind) << "\" stroke-width=\"2\" points=\"";
      for (const auto& p : piece.points) {
        const auto s = to_screen(p, view);
        svg << s.x() << ',' << s.y() << ' ';
      }
      svg << "\"/>\n";
    }
    for (const auto& k : pic.key_frames) {
      const auto s = to_screen(k, view);
      svg << "<circle cx=\"" << s.x() << "\" cy=\"" << s.y() << "\" r=\"4\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>\n";
    }
    if (pic.failure) {
      const auto s = to_screen(*pic.failure, view);
      svg << "<path d=\"M" << s.x() - 6 << ',' << s.y() - 6 << " L" << s.x() + 6 << ',' << s.y() + 6 << " M" << s.x() - 6
          << ',' << s.y() + 6 << " L" << s.x() + 6 << ',' << s.y() - 6 << "\" stroke=\"red\" stroke-width=\"3\"/>\n";
    }
  }
  const double ly = header + panel + margin + 10;
  const char* kinds[] = {"motion", "interpolation", "skill"};
  const char* names[] = {"transit / transfer (motion planner)", "straight-line interpolation", "adapted skill"};
  for (int i = 0; i < 3; ++i) {
    const double x = margin + i * 240.0;
    svg << "<line x1=\"" << x << "\" y1=\"" << ly << "\" x2=\"" << x + 30 << "\" y2=\"" << ly << "\" stroke=\""
        << detail_svg::colour_of(kinds[i]) << "\" stroke-width=\"3\"/><text x=\"" << x + 36 << "\" y=\"" << ly + 4 << "\">"
        << names[i] << "</text>\n";
  }
  if (pic.failure)
    svg << "<text x=\"" << margin << "\" y=\"" << ly + 22 << "\" fill=\"red\">failure: " << detail_svg::escape(pic.failure_text)
        << "</text>\n";
  else
    svg << "<text x=\"" << margin << "\" y=\"" << ly + 22 << "\">circles: grasp and release points"
        << (pic.arm_key_frames.empty() ? "" : "; grey: the arm at key frames") << "</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace nodtamp::viz

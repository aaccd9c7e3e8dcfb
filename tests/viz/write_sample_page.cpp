// Writes a small interactive plan page (viz::render_html) for the headless-Chromium check: three clouds, mesh
// outlines, a hand path of every kind, two arm key frames and a failure point.
//
//   write_sample_page OUT.html [--break-script]
// --break-script makes the page's script throw before its first frame (the check's negative control: such a
// page must come out blank).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "nodtamp/viz/plan_html.hpp"

namespace {

Eigen::Matrix3Xd cylinder_cloud(int n, const Eigen::Vector3d& base, double radius, double height) {
  Eigen::Matrix3Xd c(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = 2.399963 * i;  // golden angle: an even spread without a random engine
    c.col(i) = base + Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), height * (i + 0.5) / n);
  }
  return c;
}

std::vector<Eigen::Vector3d> arc(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double lift, int n) {
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    out.push_back((1 - t) * a + t * b + Eigen::Vector3d(0, 0, lift * 4 * t * (1 - t)));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || (argc == 3 && std::strcmp(argv[2], "--break-script")) || argc > 3) {
    std::fprintf(stderr, "usage: write_sample_page OUT.html [--break-script]\n");
    return 2;
  }
  using namespace nodtamp;
  viz::PlanPicture pic;
  pic.title = "sample plan <check>";
  pic.subtitle_lines = {"three clouds, a path of every kind, two arm key frames, a failure"};
  pic.clouds["mug_a"] = cylinder_cloud(1500, {0.5, 0.15, 0.0}, 0.045, 0.1);
  pic.clouds["mug_b"] = cylinder_cloud(1500, {0.45, -0.2, 0.0}, 0.04, 0.09);
  pic.clouds["bin"] = cylinder_cloud(2000, {0.7, 0.0, 0.0}, 0.12, 0.05);
  pic.outlines.push_back(arc({0.3, -0.4, 0.0}, {0.9, -0.4, 0.0}, 0.0, 200));
  const Eigen::Vector3d home(0.3, 0.0, 0.5), grasp(0.5, 0.15, 0.09), place(0.7, 0.0, 0.1);
  pic.path.push_back({"motion", "", arc(home, grasp + Eigen::Vector3d(0, 0, 0.1), 0.05, 20)});
  pic.path.push_back({"skill", "grasp", arc(grasp + Eigen::Vector3d(0, 0, 0.1), grasp, 0.0, 10)});
  pic.path.push_back({"interpolation", "lift", arc(grasp, grasp + Eigen::Vector3d(0, 0, 0.05), 0.0, 5)});
  pic.path.push_back({"motion", "", arc(grasp + Eigen::Vector3d(0, 0, 0.05), place + Eigen::Vector3d(0, 0, 0.1), 0.1, 20)});
  pic.path.push_back({"skill", "place", arc(place + Eigen::Vector3d(0, 0, 0.1), place, 0.0, 10)});
  pic.key_frames = {grasp, place};
  pic.arm_key_frames.push_back({{0, 0, 0}, {0, 0, 0.333}, {0.1, 0.05, 0.6}, {0.35, 0.1, 0.45}, grasp});
  pic.arm_key_frames.push_back({{0, 0, 0}, {0, 0, 0.333}, {0.15, 0.0, 0.6}, {0.5, 0.0, 0.4}, place});
  pic.failure = place;
  pic.failure_text = "sample failure text";
  std::string html = viz::render_html(pic);
  if (argc == 3) {
    const std::string marker = "/*nodtamp:before-first-frame*/";
    const std::size_t at = html.find(marker);
    if (at == std::string::npos) {
      std::fprintf(stderr, "write_sample_page: the renderer has no '%s' marker\n", marker.c_str());
      return 1;
    }
    html.replace(at, marker.size(), "throw new Error(\"broken on purpose\");");
  }
  std::ofstream out(argv[1]);
  out << html;
  if (!out) {
    std::fprintf(stderr, "write_sample_page: cannot write %s\n", argv[1]);
    return 1;
  }
  std::printf("wrote %s (%zu bytes%s)\n", argv[1], html.size(), argc == 3 ? ", script broken on purpose" : "");
  return 0;
}

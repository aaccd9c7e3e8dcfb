// The interactive HTML page (viz/plan_html.hpp) and the arm key frames in the SVG: structure, data, escaping,
// empty pictures, thinning, and the rejection of non-finite coordinates.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "nodtamp/viz/plan_html.hpp"
#include "nodtamp/viz/plan_svg.hpp"

namespace {

using namespace nodtamp;

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + what.size())) ++n;
  return n;
}

Eigen::Matrix3Xd ring(int n, const Eigen::Vector3d& centre, double r) {
  Eigen::Matrix3Xd c(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    c.col(i) = centre + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.01 * i / n);
  }
  return c;
}

viz::PlanPicture sample_picture() {
  viz::PlanPicture pic;
  pic.title = "sample plan";
  pic.subtitle_lines = {"first line", "second line"};
  pic.clouds["mug_a"] = ring(123, {0.5, 0.1, 0.05}, 0.04);
  pic.clouds["bin"] = ring(77, {0.5, -0.3, 0.02}, 0.1);
  pic.outlines.push_back({{0.45, 0.1, 0.0}, {0.55, 0.1, 0.0}, {0.5, 0.15, 0.1}});
  pic.path.push_back({"motion", "", {{0.3, 0.0, 0.5}, {0.45, 0.1, 0.2}}});
  pic.path.push_back({"skill", "rim_grasp_to_bin/1", {{0.45, 0.1, 0.2}, {0.5, 0.1, 0.1}}});
  pic.path.push_back({"interpolation", "", {{0.5, 0.1, 0.1}, {0.5, 0.1, 0.2}}});
  pic.key_frames.push_back({0.5, 0.1, 0.1});
  pic.arm_key_frames.push_back({{0, 0, 0}, {0, 0, 0.333}, {0.2, 0.05, 0.5}, {0.5, 0.1, 0.1}});
  pic.failure = Eigen::Vector3d(0.5, -0.3, 0.1);
  pic.failure_text = "finger with 'bin'";
  return pic;
}

TEST(SavePage, WritesThePageOrNamesThePathItCannotWrite) {
  // The examples print where their pictures are: a page that was not saved must be an error, not a silent loss.
  const std::string path = ::testing::TempDir() + "nodtamp_save_page_test.html";
  viz::save_page(path, "<p>page</p>");
  std::ifstream in(path);
  std::stringstream read;
  read << in.rdbuf();
  EXPECT_EQ(read.str(), "<p>page</p>");
  std::remove(path.c_str());
  const std::string missing = ::testing::TempDir() + "nodtamp_no_such_folder/page.svg";
  try {
    viz::save_page(missing, "x");
    ADD_FAILURE() << "no error for a folder that does not exist";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
}

TEST(PlanHtml, IsOneSelfContainedDocument) {
  const std::string html = viz::render_html(sample_picture());
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(count_of(html, "<html"), 1u);
  EXPECT_EQ(count_of(html, "</html>"), 1u);
  EXPECT_EQ(count_of(html, "<canvas"), 1u);
  EXPECT_EQ(count_of(html, "<script>"), 1u);
  EXPECT_EQ(count_of(html, "</script>"), 1u);
  EXPECT_LT(html.find("<script>"), html.find("</script>"));
  EXPECT_NE(html.find("getContext(\"2d\")"), std::string::npos);
  // Self-contained: nothing is fetched from anywhere.
  EXPECT_EQ(count_of(html, "http://"), 0u);
  EXPECT_EQ(count_of(html, "https://"), 0u);
  EXPECT_EQ(count_of(html, "<script src"), 0u);
  EXPECT_EQ(count_of(html, "<link"), 0u);
}

TEST(PlanHtml, CarriesEveryElementOfThePicture) {
  const viz::PlanPicture pic = sample_picture();
  const std::string html = viz::render_html(pic);
  for (const auto& [name, cloud] : pic.clouds) {
    EXPECT_NE(html.find("{name: \"" + name + "\""), std::string::npos) << name;
    EXPECT_NE(html.find("count: " + std::to_string(cloud.cols()) + ", drawn: " + std::to_string(cloud.cols())),
              std::string::npos)
        << name;
  }
  EXPECT_NE(html.find("sample plan"), std::string::npos);
  EXPECT_NE(html.find("second line"), std::string::npos);
  EXPECT_NE(html.find("{kind: \"motion\""), std::string::npos);
  EXPECT_NE(html.find("{kind: \"skill\", label: \"rim_grasp_to_bin/1\""), std::string::npos);
  EXPECT_NE(html.find("{kind: \"interpolation\""), std::string::npos);
  // The arm polyline, the grasp point and the failure point, at 0.1 mm.
  EXPECT_NE(html.find("[0.0000,0.0000,0.0000,0.0000,0.0000,0.3330,0.2000,0.0500,0.5000,0.5000,0.1000,0.1000]"),
            std::string::npos);
  EXPECT_NE(html.find("keys: [0.5000,0.1000,0.1000]"), std::string::npos);
  EXPECT_NE(html.find("failure: [0.5000, -0.3000, 0.1000]"), std::string::npos);
  EXPECT_NE(html.find("failureText: \"finger with 'bin'\""), std::string::npos);
  // The same colours as the SVG picture.
  for (const char* colour : {"#1f77b4", "#ff7f0e", "#2ca02c"}) {
    EXPECT_NE(html.find(colour), std::string::npos) << colour;
  }
}

TEST(PlanHtml, EscapesTextForHtmlAndScript) {
  viz::PlanPicture pic;
  pic.title = "</script><script>alert(1)</script> & \"quotes\" \\ back";
  pic.subtitle_lines = {"line\nbreak <b>"};
  pic.clouds["<img src=x onerror=alert(2)>"] = ring(10, {0, 0, 0}, 0.1);
  pic.failure = Eigen::Vector3d::Zero();
  pic.failure_text = "</script>";
  const std::string html = viz::render_html(pic);
  EXPECT_EQ(count_of(html, "</script>"), 1u);  // only the page's own
  EXPECT_EQ(count_of(html, "<script>"), 1u);
  EXPECT_EQ(count_of(html, "<img"), 0u);
  EXPECT_EQ(count_of(html, "<b>"), 0u);
  EXPECT_NE(html.find("<title>&lt;/script&gt;&lt;script&gt;alert(1)&lt;/script&gt; &amp; &quot;quotes&quot;"),
            std::string::npos);
  EXPECT_NE(html.find("\\u003c/script\\u003e\\u003cscript\\u003ealert(1)"), std::string::npos);
  EXPECT_NE(html.find("\\\"quotes\\\" \\\\ back"), std::string::npos);
  EXPECT_NE(html.find("line\\nbreak \\u003cb\\u003e"), std::string::npos);
}

TEST(PlanHtml, EmptyPictureIsAValidPage) {
  const std::string html = viz::render_html(viz::PlanPicture{});
  EXPECT_EQ(count_of(html, "<html"), 1u);
  EXPECT_EQ(count_of(html, "<canvas"), 1u);
  EXPECT_NE(html.find("clouds: []"), std::string::npos);
  EXPECT_NE(html.find("path: []"), std::string::npos);
  EXPECT_NE(html.find("failure: null"), std::string::npos);
  EXPECT_NE(html.find("<title>nodtamp plan</title>"), std::string::npos);
  viz::PlanPicture only_empty_cloud;
  only_empty_cloud.clouds["nothing"] = Eigen::Matrix3Xd(3, 0);
  const std::string html2 = viz::render_html(only_empty_cloud);
  EXPECT_NE(html2.find("count: 0, drawn: 0, mean: null, points: []"), std::string::npos);
}

TEST(PlanHtml, ThinsLargeCloudsButReportsTheirSize) {
  viz::PlanPicture pic;
  pic.clouds["big"] = ring(10001, {0, 0, 0}, 0.2);
  viz::HtmlSettings settings;
  settings.max_points_per_cloud = 1000;
  const std::string html = viz::render_html(pic, settings);
  // stride ceil(10001 / 1000) = 11: points 0, 11, ..., 9999 are drawn, 910 of them
  EXPECT_NE(html.find("count: 10001, drawn: 910"), std::string::npos);
  const std::size_t begin = html.find("points: [", html.find("name: \"big\""));
  const std::size_t end = html.find(']', begin);
  ASSERT_NE(begin, std::string::npos);
  EXPECT_EQ(count_of(html.substr(begin, end - begin), ","), 3u * 910u - 1u);
  settings.max_points_per_cloud = 0;
  EXPECT_THROW(viz::render_html(pic, settings), InvalidArgument);
}

TEST(PlanHtml, RejectsNonFiniteCoordinatesNamingTheElement) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto expect_rejected = [](const viz::PlanPicture& pic, const std::string& what) {
    try {
      viz::render_html(pic);
      ADD_FAILURE() << "accepted a non-finite " << what;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  {
    viz::PlanPicture pic = sample_picture();
    pic.clouds["mug_a"](1, 5) = nan;
    expect_rejected(pic, "cloud 'mug_a' point 5");
  }
  {
    viz::PlanPicture pic = sample_picture();
    pic.path[1].points[0].z() = inf;
    expect_rejected(pic, "path piece 1 point 0");
  }
  {
    viz::PlanPicture pic = sample_picture();
    pic.arm_key_frames[0][2].x() = nan;
    expect_rejected(pic, "arm key frame 0 point 2");
  }
  {
    viz::PlanPicture pic = sample_picture();
    pic.outlines[0][1].y() = -inf;
    expect_rejected(pic, "outline 0 point 1");
  }
  {
    viz::PlanPicture pic = sample_picture();
    pic.failure = Eigen::Vector3d(nan, 0, 0);
    expect_rejected(pic, "failure point");
  }
  {
    viz::PlanPicture pic = sample_picture();
    pic.key_frames[0].x() = nan;
    expect_rejected(pic, "key frame 0");
  }
}

TEST(PlanSvg, DrawsArmKeyFrames) {
  viz::PlanPicture pic = sample_picture();
  const std::string with_arm = viz::render_svg(pic);
  pic.arm_key_frames.clear();
  const std::string without_arm = viz::render_svg(pic);
  // One arm polyline per view (top and side).
  EXPECT_EQ(count_of(with_arm, "stroke=\"#444444\""), 2u);
  EXPECT_EQ(count_of(without_arm, "stroke=\"#444444\""), 0u);
  EXPECT_EQ(count_of(with_arm, "<svg"), 1u);
}

}  // namespace

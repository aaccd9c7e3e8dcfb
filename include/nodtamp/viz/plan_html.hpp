#pragma once
/// @file plan_html.hpp
/// An interactive 3D picture of a planned (and executed) trial as ONE self-contained HTML file: no server, no
/// network, no external library. A small inline JavaScript renderer draws on a <canvas> 2D context with a
/// perspective camera orbiting the scene: screen = c + f * (R (p - center)).xy / depth, every point and segment
/// depth-sorted far to near (painter's algorithm). Drag to orbit, wheel to zoom, double-click to reset; the legend
/// toggles each cloud, the mesh outlines, each path kind and the arm key frames.
///
/// Draws the same PlanPicture as render_svg (plan_svg.hpp), with the same colours: clouds (one colour each), mesh
/// outlines (faint), the hand path by kind (motion / interpolation / skill), grasp/release points, the arm at key
/// frames, and the failure point with its text.
///
/// Input contract: every coordinate must be finite; a NaN or infinite point throws nodtamp::InvalidArgument naming
/// the element (a picture with holes would silently misplace the camera and hide the problem). Text is escaped for
/// both HTML and JavaScript string contexts, so any title, label or cloud name is safe. Large clouds are thinned
/// to HtmlSettings::max_points_per_cloud points (every k-th point); the legend still reports the full count.
/// The page shows nothing until the script has drawn the first frame, so a script error leaves a blank page
/// (the headless-Chromium test relies on that).

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/viz/plan_svg.hpp"

namespace nodtamp::viz {

struct HtmlSettings {
  int max_points_per_cloud = 4000;     ///< clouds with more points are thinned (every k-th point); >= 1
  int max_points_per_outline = 3000;   ///< the same for each mesh outline; >= 1
  int width = 0, height = 0;           ///< canvas size in CSS pixels; 0 = fill the browser window
};

namespace detail_html {

/// A JavaScript string literal that is also safe inside an HTML <script> element (no '<', '>', '&' or line
/// separators survive unescaped, so "</script>" in a title cannot end the script).
inline std::string js_string(const std::string& s) {
  std::string out = "\"";
  for (std::size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    char buf[8];
    if (c == '"') out += "\\\"";
    else if (c == '\\') out += "\\\\";
    else if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c == '<' || c == '>' || c == '&' || c == 0x7f) {
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else if (c == 0xe2 && i + 2 < s.size() && static_cast<unsigned char>(s[i + 1]) == 0x80 &&
               (static_cast<unsigned char>(s[i + 2]) == 0xa8 || static_cast<unsigned char>(s[i + 2]) == 0xa9)) {
      out += static_cast<unsigned char>(s[i + 2]) == 0xa8 ? "\\u2028" : "\\u2029";  // JS line terminators
      i += 2;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

/// Text content for HTML elements and attributes.
inline std::string html_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

/// Fixed-point with 4 decimals (0.1 mm), locale-independent.
inline void append_number(std::string& out, double v) {
  std::array<char, 64> buf;
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed, 4);
  out.append(buf.data(), r.ptr);
}

inline void require_finite_point(const Eigen::Vector3d& p, const std::string& what) {
  if (!p.allFinite()) detail::fail("render_html: " + what + " is not finite (NaN or infinite coordinates)");
}

/// A flat JS array [x0, y0, z0, x1, ...] of every `stride`-th point.
template <class GetPoint>
std::string flat_points(std::size_t count, std::size_t stride, GetPoint&& point) {
  std::string out = "[";
  bool first = true;
  for (std::size_t i = 0; i < count; i += stride) {
    const Eigen::Vector3d p = point(i);
    for (int k = 0; k < 3; ++k) {
      if (!first) out += ',';
      first = false;
      append_number(out, p[k]);
    }
  }
  return out + "]";
}

inline std::size_t stride_for(std::size_t count, int max_points) {
  const std::size_t m = static_cast<std::size_t>(max_points);
  return count <= m ? 1 : (count + m - 1) / m;
}

// The renderer. It reads the object `D` (written by render_html just before it) and never touches the network.
inline constexpr const char* kRenderer = R"JS(
(function () {
  "use strict";
  const app = document.getElementById("app");
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const legend = document.getElementById("legend");
  const KIND = {motion: ["#1f77b4", "transit / transfer (motion planner)"],
                interpolation: ["#ff7f0e", "straight-line interpolation"],
                skill: ["#2ca02c", "adapted skill"], other: ["#7f7f7f", "other"]};
  const show = {outlines: true, arm: true, keys: true, failure: true};
  D.clouds.forEach((c, i) => { show["cloud" + i] = true; });
  Object.keys(KIND).forEach((k) => { show[k] = true; });
  const home = {yaw: -0.55, pitch: 0.45, dist: 2.6 * D.radius};
  const view = {yaw: home.yaw, pitch: home.pitch, dist: home.dist};
  let W = 0, H = 0, scheduled = false;

  document.getElementById("title").textContent = D.title;
  const sub = document.getElementById("subtitle");
  D.subtitle.forEach((line) => { const d = document.createElement("div"); d.textContent = line; sub.appendChild(d); });

  // Camera: yaw about world z, then the elevation `pitch`; right = x', forward = (0, cos p, -sin p) in the yawed
  // frame, up = (0, sin p, cos p). Returns [sx, sy, depth, pixels per metre] or null behind the camera.
  function project(x, y, z) {
    x -= D.center[0]; y -= D.center[1]; z -= D.center[2];
    const cy = Math.cos(view.yaw), sy = Math.sin(view.yaw), cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
    const xr = cy * x + sy * y, yr = -sy * x + cy * y;
    const depth = view.dist + cp * yr - sp * z, up = sp * yr + cp * z;
    if (depth < 0.02 * D.radius) return null;
    const f = 0.9 * Math.min(W, H) / depth;
    return [0.5 * W + xr * f, 0.5 * H - up * f, depth, f];
  }

  function resize() {
    const dpr = window.devicePixelRatio || 1;
    W = D.width > 0 ? D.width : Math.max(200, window.innerWidth - 16);
    H = D.height > 0 ? D.height : Math.max(200, window.innerHeight - document.getElementById("header").offsetHeight - 16);
    canvas.style.width = W + "px"; canvas.style.height = H + "px";
    canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  }

  function draw() {
    scheduled = false;
    const items = [];  // [depth, type, ...]
    function addPoints(flat, colour, size, alpha) {
      for (let i = 0; i + 2 < flat.length; i += 3) {
        const s = project(flat[i], flat[i + 1], flat[i + 2]);
        if (s) items.push([s[2], 0, s[0], s[1], Math.min(4, Math.max(0.8, size * s[3])), colour, alpha]);
      }
    }
    function addPolyline(flat, colour, width, alpha) {
      let prev = null;
      for (let i = 0; i + 2 < flat.length; i += 3) {
        const s = project(flat[i], flat[i + 1], flat[i + 2]);
        if (s && prev) items.push([0.5 * (s[2] + prev[2]), 1, prev[0], prev[1], s[0], s[1], colour, width, alpha]);
        prev = s;
      }
    }
    if (show.outlines) D.outlines.forEach((o) => addPoints(o, "#b8b8b8", 0.0025, 0.5));
    D.clouds.forEach((c, i) => { if (show["cloud" + i]) addPoints(c.points, c.colour, 0.0035, 0.8); });
    if (show.arm) D.arms.forEach((a) => { addPolyline(a, "#444444", 4, 0.55); addPoints(a, "#444444", 0.008, 0.8); });
    D.path.forEach((p) => { const k = KIND[p.kind] ? p.kind : "other"; if (show[k]) addPolyline(p.points, KIND[k][0], 2.5, 1); });
    items.sort((a, b) => b[0] - a[0]);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, W, H);
    for (const it of items) {
      if (it[1] === 0) {
        ctx.globalAlpha = it[6]; ctx.fillStyle = it[5];
        ctx.fillRect(it[2] - 0.5 * it[4], it[3] - 0.5 * it[4], it[4], it[4]);
      } else {
        ctx.globalAlpha = it[8]; ctx.strokeStyle = it[6]; ctx.lineWidth = it[7]; ctx.lineCap = "round";
        ctx.beginPath(); ctx.moveTo(it[2], it[3]); ctx.lineTo(it[4], it[5]); ctx.stroke();
      }
    }
    ctx.globalAlpha = 1;
    if (show.keys) for (let i = 0; i + 2 < D.keys.length; i += 3) {  // grasp and release points, on top
      const s = project(D.keys[i], D.keys[i + 1], D.keys[i + 2]);
      if (!s) continue;
      ctx.strokeStyle = "#000000"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.arc(s[0], s[1], 5, 0, 2 * Math.PI); ctx.stroke();
    }
    if (show.failure && D.failure) {
      const s = project(D.failure[0], D.failure[1], D.failure[2]);
      if (s) {
        ctx.strokeStyle = "#d62728"; ctx.lineWidth = 3;
        ctx.beginPath(); ctx.moveTo(s[0] - 7, s[1] - 7); ctx.lineTo(s[0] + 7, s[1] + 7);
        ctx.moveTo(s[0] - 7, s[1] + 7); ctx.lineTo(s[0] + 7, s[1] - 7); ctx.stroke();
        ctx.font = "13px sans-serif"; ctx.lineWidth = 3; ctx.strokeStyle = "#ffffff";
        ctx.strokeText(D.failureText, s[0] + 10, s[1] - 10);
        ctx.fillStyle = "#d62728"; ctx.fillText(D.failureText, s[0] + 10, s[1] - 10);
      }
    }
    D.clouds.forEach((c, i) => {  // names at the cloud centres
      if (!show["cloud" + i] || !c.mean) return;
      const s = project(c.mean[0], c.mean[1], c.mean[2]);
      if (!s) return;
      ctx.font = "12px sans-serif"; ctx.lineWidth = 3; ctx.strokeStyle = "#ffffff";  // a halo keeps it readable
      ctx.strokeText(c.name, s[0] + 8, s[1] - 8);
      ctx.fillStyle = c.colour; ctx.fillText(c.name, s[0] + 8, s[1] - 8);
    });
    ctx.fillStyle = "#777777"; ctx.font = "11px sans-serif";
    ctx.fillText("drag: orbit   wheel: zoom   double-click: reset", 8, H - 8);
  }
  function redraw() { if (!scheduled) { scheduled = true; window.requestAnimationFrame(draw); } }

  function entry(key, colour, text, line) {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox"; box.checked = show[key];
    box.addEventListener("change", () => { show[key] = box.checked; redraw(); });
    const swatch = document.createElement("span");
    swatch.className = line ? "swatch line" : "swatch"; swatch.style.background = colour;
    const t = document.createElement("span"); t.textContent = text;
    label.appendChild(box); label.appendChild(swatch); label.appendChild(t);
    legend.appendChild(label);
  }
  D.clouds.forEach((c, i) => entry("cloud" + i, c.colour, c.name + " (" + c.count + " points" +
                                   (c.drawn < c.count ? ", " + c.drawn + " drawn" : "") + ")", false));
  if (D.outlines.length) entry("outlines", "#b8b8b8", "true meshes (outlines)", false);
  const kinds = new Set(D.path.map((p) => (KIND[p.kind] ? p.kind : "other")));
  Object.keys(KIND).forEach((k) => { if (kinds.has(k)) entry(k, KIND[k][0], KIND[k][1], true); });
  if (D.arms.length) entry("arm", "#444444", "arm at key frames (" + D.arms.length + ")", true);
  if (D.keys.length) entry("keys", "#000000", "grasp / release points", false);
  if (D.failure) entry("failure", "#d62728", "failure: " + D.failureText, false);

  let drag = null;
  canvas.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; });
  window.addEventListener("mouseup", () => { drag = null; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    view.yaw -= 0.01 * (e.clientX - drag[0]);
    view.pitch = Math.max(-1.55, Math.min(1.55, view.pitch + 0.01 * (e.clientY - drag[1])));
    drag = [e.clientX, e.clientY];
    redraw();
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    view.dist = Math.max(0.2 * D.radius, Math.min(50 * D.radius, view.dist * Math.exp(0.001 * e.deltaY)));
    redraw();
  }, {passive: false});
  canvas.addEventListener("dblclick", () => { Object.assign(view, home); redraw(); });
  window.addEventListener("resize", () => { resize(); redraw(); });

  resize();
  /*nodtamp:before-first-frame*/
  draw();
  app.style.visibility = "visible";  // only after a frame was drawn without error
})();
)JS";

}  // namespace detail_html

/// The HTML document for a picture (UTF-8). Throws InvalidArgument for non-finite coordinates or bad settings.
inline std::string render_html(const PlanPicture& pic, const HtmlSettings& settings = {}) {
  using detail_html::append_number;
  using detail_html::js_string;
  if (settings.max_points_per_cloud < 1 || settings.max_points_per_outline < 1)
    detail::fail("render_html: max_points_per_cloud and max_points_per_outline must be >= 1");
  if (settings.width < 0 || settings.height < 0) detail::fail("render_html: width and height must be >= 0");

  // Check everything first, and find the scene's extent for the camera.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  auto grow = [&](const Eigen::Vector3d& p, const std::string& what) {
    detail_html::require_finite_point(p, what);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const auto& [name, c] : pic.clouds)
    for (Eigen::Index i = 0; i < c.cols(); ++i) grow(c.col(i), "cloud '" + name + "' point " + std::to_string(i));
  for (std::size_t o = 0; o < pic.outlines.size(); ++o)
    for (std::size_t i = 0; i < pic.outlines[o].size(); ++i)
      grow(pic.outlines[o][i], "outline " + std::to_string(o) + " point " + std::to_string(i));
  for (std::size_t k = 0; k < pic.path.size(); ++k)
    for (std::size_t i = 0; i < pic.path[k].points.size(); ++i)
      grow(pic.path[k].points[i], "path piece " + std::to_string(k) + " point " + std::to_string(i));
  for (std::size_t a = 0; a < pic.arm_key_frames.size(); ++a)
    for (std::size_t i = 0; i < pic.arm_key_frames[a].size(); ++i)
      grow(pic.arm_key_frames[a][i], "arm key frame " + std::to_string(a) + " point " + std::to_string(i));
  for (std::size_t i = 0; i < pic.key_frames.size(); ++i) grow(pic.key_frames[i], "key frame " + std::to_string(i));
  if (pic.failure) grow(*pic.failure, "failure point");
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.5;
  if ((lo.array() <= hi.array()).all()) {
    center = 0.5 * (lo + hi);
    radius = std::max(0.05, 0.5 * (hi - lo).norm());
  }

  std::string data = "const D = {\n  title: " + js_string(pic.title) + ",\n  subtitle: [";
  for (std::size_t i = 0; i < pic.subtitle_lines.size(); ++i) data += (i ? ", " : "") + js_string(pic.subtitle_lines[i]);
  data += "],\n  center: [";
  for (int k = 0; k < 3; ++k) {
    if (k) data += ", ";
    append_number(data, center[k]);
  }
  data += "],\n  radius: ";
  append_number(data, radius);
  data += ",\n  width: " + std::to_string(settings.width) + ", height: " + std::to_string(settings.height) + ",\n  clouds: [";
  std::size_t ci = 0;
  for (const auto& [name, c] : pic.clouds) {
    const std::size_t n = static_cast<std::size_t>(c.cols());
    const std::size_t stride = detail_html::stride_for(n, settings.max_points_per_cloud);
    data += std::string(ci ? ",\n    " : "\n    ") + "{name: " + js_string(name) + ", colour: " +
            js_string(detail_svg::cloud_colour(ci)) + ", count: " + std::to_string(n) +
            ", drawn: " + std::to_string(n == 0 ? 0 : (n + stride - 1) / stride) + ", mean: ";
    if (n > 0) {
      const Eigen::Vector3d mean = c.rowwise().mean();
      data += "[";
      for (int k = 0; k < 3; ++k) {
        if (k) data += ", ";
        append_number(data, mean[k]);
      }
      data += "]";
    } else {
      data += "null";
    }
    data += ", points: " + detail_html::flat_points(n, stride, [&](std::size_t i) {
              return Eigen::Vector3d(c.col(static_cast<Eigen::Index>(i)));
            }) + "}";
    ++ci;
  }
  data += "],\n  outlines: [";
  for (std::size_t o = 0; o < pic.outlines.size(); ++o) {
    const auto& outline = pic.outlines[o];
    data += (o ? ",\n    " : "\n    ") +
            detail_html::flat_points(outline.size(), detail_html::stride_for(outline.size(), settings.max_points_per_outline),
                                     [&](std::size_t i) { return outline[i]; });
  }
  data += "],\n  path: [";
  for (std::size_t k = 0; k < pic.path.size(); ++k) {
    const auto& piece = pic.path[k];
    data += std::string(k ? ",\n    " : "\n    ") + "{kind: " + js_string(piece.kind) + ", label: " + js_string(piece.label) +
            ", points: " + detail_html::flat_points(piece.points.size(), 1, [&](std::size_t i) { return piece.points[i]; }) + "}";
  }
  data += "],\n  arms: [";
  for (std::size_t a = 0; a < pic.arm_key_frames.size(); ++a) {
    const auto& arm = pic.arm_key_frames[a];
    data += (a ? ",\n    " : "\n    ") + detail_html::flat_points(arm.size(), 1, [&](std::size_t i) { return arm[i]; });
  }
  data += "],\n  keys: " +
          detail_html::flat_points(pic.key_frames.size(), 1, [&](std::size_t i) { return pic.key_frames[i]; }) +
          ",\n  failure: ";
  if (pic.failure) {
    data += "[";
    for (int k = 0; k < 3; ++k) {
      if (k) data += ", ";
      append_number(data, (*pic.failure)[k]);
    }
    data += "]";
  } else {
    data += "null";
  }
  data += ",\n  failureText: " + js_string(pic.failure_text) + "\n};\n";

  std::string html;
  html.reserve(data.size() + 12000);
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>";
  html += detail_html::html_text(pic.title.empty() ? std::string("nodtamp plan") : pic.title);
  html += "</title>\n<style>\n"
          "body { margin: 8px; background: #ffffff; font: 13px sans-serif; color: #222; }\n"
          "#app { visibility: hidden; position: relative; }\n"
          "#title { font-size: 16px; font-weight: bold; }\n"
          "#subtitle { color: #444; margin-bottom: 4px; }\n"
          "#view { display: block; cursor: grab; }\n"
          "#legend { position: absolute; right: 8px; top: 4px; background: rgba(255,255,255,0.85); padding: 4px 8px;"
          " border: 1px solid #ddd; max-width: 45%; }\n"
          "#legend label { display: block; white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }\n"
          ".swatch { display: inline-block; width: 10px; height: 10px; margin: 0 6px 0 2px; }\n"
          ".swatch.line { width: 18px; height: 3px; vertical-align: middle; }\n"
          "</style>\n</head>\n<body>\n<div id=\"app\">\n<div id=\"header\"><div id=\"title\"></div><div id=\"subtitle\"></div></div>\n"
          "<div style=\"position: relative\"><canvas id=\"view\"></canvas><div id=\"legend\"></div></div>\n</div>\n<script>\n";
  html += data;
  html += detail_html::kRenderer;
  html += "</script>\n</body>\n</html>\n";
  return html;
}

}  // namespace nodtamp::viz

#pragma once
/// @file robot_conformance.hpp
/// Conformance suites for robot::Robot and robot::SphereRobot (robot/robot_concept.hpp), run on a user's type in
/// one line, from any test framework:
///   const auto report = nodtamp::testing::check_robot(arm);         // a Robot
///   const auto spheres = nodtamp::testing::check_sphere_robot(arm); // a SphereRobot's collision model
///   EXPECT_TRUE(report.passed()) << report.summary();
///
/// What check_robot tests (check names in brackets; J the tool Jacobian, T(q) = tool_pose(q) = [R(q), p(q)]):
/// - [robot.dof], [robot.num_links]: dof() >= 1, num_links() >= 1.
/// - [robot.limits]: lower_limits() and upper_limits() have dof() entries, are finite and lower <= upper.
/// - [robot.random_configuration]: random_configuration(rng) has dof() entries within the limits;
///   [robot.random_reproducible]: two engines seeded alike give the same sequence (the draw uses only `rng`);
///   [robot.random_varies]: every joint with lower < upper takes more than one value over the draws.
/// - [robot.link_poses]: link_poses(q, span of num_links()) writes num_links() finite rigid poses, and nothing
///   past the span; [robot.tool_pose]: tool_pose(q) is finite and rigid. At random configurations, near the
///   limits, and at the limit vectors themselves.
/// - [robot.jacobian_size]: tool_jacobian(q) is 6 x dof().
/// - [robot.jacobian]: column j equals central differences of tool_pose, h = settings.step:
///     J_v e_j = (p(q + h e_j) - p(q - h e_j)) / 2h,   J_w e_j = log(R(q + h e_j) R(q - h e_j)^T) / 2h
///   (world-frame linear and angular velocity, dR/dt = hat(w) R), within jacobian_tolerance * max(1, max|J|),
///   at random configurations and at configurations with joints h from a limit (so q +- h e_j stays inside).
/// - [robot.threads]: tool_pose and tool_jacobian computed on settings.threads threads at once on the same const
///   robot equal the single-threaded results exactly (robot_concept.hpp: a robot may be used from several threads).
/// - [robot.link_frames], only for robot::RobotWithLinkFrames: link_frames(q) writes num_links() frames whose
///   (R, t) equal link_poses(q) within link_frames_tolerance.
/// - [robot.hand], only for robot::RobotWithHand: hand_link() and every finger_links() entry lie in
///   [0, num_links()).
///
/// What check_sphere_robot tests (the SphereRobot additions; run check_robot too):
/// - [sphere_robot.count]: at least min_spheres collision spheres.
/// - [sphere_robot.link], [sphere_robot.radius], [sphere_robot.center]: every sphere's link lies in
///   [0, num_links()), its radius is finite and > 0, its centre finite.
/// - [sphere_robot.stable]: collision_spheres() returns the same spheres when called twice.
/// - [sphere_robot.exclusion_reflexive]: self_collision_excluded(a, a) for every link a;
///   [sphere_robot.exclusion_symmetric]: self_collision_excluded(a, b) == self_collision_excluded(b, a).
///
/// What the suite needs of the type: only the concept (it calls nothing else), a robot whose kinematics is smooth
/// within its limits (the finite differences), and for a tight check that its arithmetic is double precision.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <latch>
#include <limits>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"
#include "nodtamp/se3/so3.hpp"
#include "nodtamp/testing/conformance_report.hpp"

namespace nodtamp::testing {

struct RobotConformanceSettings {
  std::uint64_t seed = 0;          ///< seeds every random configuration of the suite
  int samples = 20;                ///< random configurations within the limits (Jacobian, kinematics, threads)
  int near_limit_samples = 10;     ///< configurations with joints `step` from a limit
  double step = 1e-6;              ///< central-difference step h (rad for revolute joints, m for prismatic)
  double jacobian_tolerance = 1e-6;    ///< max |J - J_fd| <= this * max(1, max |J|)
  double rigid_tolerance = 1e-9;       ///< |R^T R - I|, |det R - 1| and the last row of a pose
  double link_frames_tolerance = 1e-9; ///< max |R_frame - R_pose|, |t_frame - t_pose|
  double limit_tolerance = 1e-12;      ///< random configurations may exceed a limit by this * max(1, |limit|)
  int threads = 3;                     ///< threads of the concurrency check; 1 skips it
};

/// Throws InvalidArgument naming the field unless the settings are usable.
inline void validate(const RobotConformanceSettings& s) {
  if (s.samples < 1) detail::fail("RobotConformanceSettings.samples must be >= 1");
  if (s.near_limit_samples < 0) detail::fail("RobotConformanceSettings.near_limit_samples must be >= 0");
  if (!(s.step > 0.0) || !std::isfinite(s.step)) detail::fail("RobotConformanceSettings.step must be finite and > 0");
  if (!(s.jacobian_tolerance > 0.0)) detail::fail("RobotConformanceSettings.jacobian_tolerance must be > 0");
  if (!(s.rigid_tolerance > 0.0)) detail::fail("RobotConformanceSettings.rigid_tolerance must be > 0");
  if (!(s.link_frames_tolerance > 0.0)) detail::fail("RobotConformanceSettings.link_frames_tolerance must be > 0");
  if (!(s.limit_tolerance >= 0.0)) detail::fail("RobotConformanceSettings.limit_tolerance must be >= 0");
  if (s.threads < 1 || s.threads > 64) detail::fail("RobotConformanceSettings.threads must lie in [1, 64]");
}

struct SphereRobotConformanceSettings {
  int min_spheres = 1;  ///< a sphere robot with fewer spheres than this fails [sphere_robot.count]
};

inline void validate(const SphereRobotConformanceSettings& s) {
  if (s.min_spheres < 0) detail::fail("SphereRobotConformanceSettings.min_spheres must be >= 0");
}

namespace conformance_detail {

/// Runs body(t) for t = 0..threads-1 on that many std::threads released together (a latch), so that the calls
/// overlap; returns what each thread threw ("" for none).
template <class Body>
std::vector<std::string> run_concurrently(int threads, Body&& body) {
  std::vector<std::string> errors(static_cast<std::size_t>(threads));
  std::latch start(threads);
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      start.arrive_and_wait();
      try {
        body(t);
      } catch (...) {
        errors[static_cast<std::size_t>(t)] = "threw: " + describe(std::current_exception());
      }
    });
  }
  for (auto& th : pool) th.join();
  return errors;
}

inline se3::Pose nan_pose() {
  se3::Pose T;
  T.matrix().setConstant(std::numeric_limits<double>::quiet_NaN());
  return T;
}

inline bool all_nan(const Eigen::Matrix4d& m) { return m.array().isNaN().all(); }

/// Why T is not a finite rigid transform, or "" when it is.
inline std::string pose_problem(const se3::Pose& T, double tol) {
  if (!T.matrix().allFinite()) return "contains NaN or infinite values";
  if ((T.matrix().row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > tol)
    return "last row is " + format(T.matrix().row(3)) + ", not [0, 0, 0, 1]";
  const double orthonormality = (T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormality > tol) return "rotation is not orthonormal (max |R^T R - I| = " + format(orthonormality) + ")";
  const double det = T.linear().determinant();
  if (std::abs(det - 1.0) > tol) return "rotation has determinant " + format(det) + ", not 1";
  return {};
}

/// Configurations for the Jacobian check: each joint h (+ a margin) inside its lower or upper limit or uniform in
/// between, so that q +- h e_j stays within the limits.
template <class Configuration>
Configuration near_limit_configuration(const Configuration& lo, const Configuration& hi, double h, Rng& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Configuration q = lo;
  for (Eigen::Index i = 0; i < lo.size(); ++i) {
    const double inset = 1.5 * h;
    if (hi[i] - lo[i] < 2.0 * inset) {
      q[i] = 0.5 * (lo[i] + hi[i]);
      continue;
    }
    const double pick = u(rng);
    q[i] = pick < 1.0 / 3.0 ? lo[i] + inset : pick < 2.0 / 3.0 ? hi[i] - inset : lo[i] + inset + (hi[i] - lo[i] - 2 * inset) * u(rng);
  }
  return q;
}

}  // namespace conformance_detail

/// Runs the Robot conformance checks (see the file comment) on `robot`; never throws for a non-conforming robot
/// (a robot that throws is reported as a failure of the check that called it). Throws InvalidArgument for bad
/// settings.
template <robot::Robot R>
ConformanceReport check_robot(const R& robot, const RobotConformanceSettings& settings = {}) {
  using Configuration = typename R::Configuration;
  namespace cd = conformance_detail;
  validate(settings);
  ConformanceReport report;
  report.subject = "Robot";

  int dof = 0, links = 0;
  cd::guarded(report, "robot.dof", [&] {
    dof = robot.dof();
    report.expect(dof >= 1, "robot.dof", [&] { return "dof() = " + std::to_string(dof) + ", must be >= 1"; });
  });
  cd::guarded(report, "robot.num_links", [&] {
    links = robot.num_links();
    report.expect(links >= 1, "robot.num_links", [&] { return "num_links() = " + std::to_string(links) + ", must be >= 1"; });
  });
  if (dof < 1 || links < 1) {
    report.note("dof() or num_links() unusable: the other checks did not run");
    return report;
  }

  // ---- limits --------------------------------------------------------------------------------------------
  Configuration lo, hi;
  bool limits_ok = false;
  cd::guarded(report, "robot.limits", [&] {
    lo = robot.lower_limits();
    hi = robot.upper_limits();
    const bool sizes = lo.size() == dof && hi.size() == dof;
    report.expect(sizes, "robot.limits", [&] {
      return "lower_limits() has " + std::to_string(lo.size()) + " and upper_limits() " + std::to_string(hi.size()) +
             " entries; dof() = " + std::to_string(dof);
    });
    if (!sizes) return;
    const bool finite = lo.allFinite() && hi.allFinite();
    report.expect(finite, "robot.limits", [&] { return "limits are not finite: lower " + cd::format(lo) + ", upper " + cd::format(hi); });
    bool ordered = true;
    for (int i = 0; i < dof; ++i)
      ordered &= report.expect(lo[i] <= hi[i], "robot.limits", [&] {
        return "joint " + std::to_string(i) + ": lower limit " + cd::format(lo[i]) + " > upper limit " + cd::format(hi[i]);
      });
    limits_ok = finite && ordered;
  });
  if (!limits_ok) {
    report.note("the limits are unusable: the checks that sample configurations did not run");
    return report;
  }
  const auto within_limits = [&](const Configuration& q) {
    for (int i = 0; i < dof; ++i) {
      const double slack_lo = settings.limit_tolerance * std::max(1.0, std::abs(lo[i]));
      const double slack_hi = settings.limit_tolerance * std::max(1.0, std::abs(hi[i]));
      if (!(q[i] >= lo[i] - slack_lo && q[i] <= hi[i] + slack_hi)) return false;
    }
    return true;
  };

  // ---- random_configuration --------------------------------------------------------------------------------
  std::vector<Configuration> samples;
  cd::guarded(report, "robot.random_configuration", [&] {
    Rng rng(settings.seed), twin(settings.seed);
    for (int s = 0; s < settings.samples; ++s) {
      const Configuration q = robot.random_configuration(rng);
      const bool sized = q.size() == dof;
      report.expect(sized, "robot.random_configuration", [&] {
        return "draw " + std::to_string(s) + " has " + std::to_string(q.size()) + " entries, dof() = " + std::to_string(dof);
      });
      if (!sized) continue;
      report.expect(q.allFinite() && within_limits(q), "robot.random_configuration", [&] {
        return "draw " + std::to_string(s) + " = " + cd::format(q) + " is not within the limits [" + cd::format(lo) +
               ", " + cd::format(hi) + "]";
      });
      const Configuration again = robot.random_configuration(twin);
      report.expect(again.size() == q.size() && again == q, "robot.random_reproducible", [&] {
        return "draw " + std::to_string(s) + " from an engine seeded " + std::to_string(settings.seed) + " is " +
               cd::format(q) + " once and " + cd::format(again) + " from a second engine with the same seed";
      });
      if (q.allFinite() && within_limits(q)) samples.push_back(q);
    }
    if (samples.size() >= 2) {
      for (int i = 0; i < dof; ++i) {
        if (!(lo[i] < hi[i])) continue;
        const bool varies = std::any_of(samples.begin(), samples.end(), [&](const Configuration& q) { return q[i] != samples[0][i]; });
        report.expect(varies, "robot.random_varies", [&] {
          return "joint " + std::to_string(i) + " is " + cd::format(samples[0][i]) + " in all " +
                 std::to_string(samples.size()) + " draws although its limits are [" + cd::format(lo[i]) + ", " +
                 cd::format(hi[i]) + "]";
        });
      }
    }
  });
  if (samples.empty()) {
    report.note("random_configuration gave no usable configuration: the kinematics checks did not run");
    return report;
  }
  std::vector<Configuration> near_limits;
  {
    Rng rng(settings.seed ^ 0x6e6561726c696dULL);  // "nearlim": its own stream, independent of the draws above
    for (int s = 0; s < settings.near_limit_samples; ++s)
      near_limits.push_back(cd::near_limit_configuration(lo, hi, settings.step, rng));
  }
  // Kinematics is also checked at the limit vectors themselves (no finite differences there).
  std::vector<Configuration> kinematics_at = samples;
  kinematics_at.insert(kinematics_at.end(), near_limits.begin(), near_limits.end());
  kinematics_at.push_back(lo);
  kinematics_at.push_back(hi);

  // ---- link_poses and tool_pose ---------------------------------------------------------------------------
  for (const Configuration& q : kinematics_at) {
    cd::guarded(report, "robot.link_poses", [&] {
      std::vector<se3::Pose> poses(static_cast<std::size_t>(links) + 1, cd::nan_pose());
      robot.link_poses(q, std::span<se3::Pose>(poses).first(static_cast<std::size_t>(links)));
      for (int l = 0; l < links; ++l) {
        const std::string problem = cd::pose_problem(poses[static_cast<std::size_t>(l)], settings.rigid_tolerance);
        report.expect(problem.empty(), "robot.link_poses", [&] {
          return "link " + std::to_string(l) + " at q = " + cd::format(q) + ": " + problem +
                 (cd::all_nan(poses[static_cast<std::size_t>(l)].matrix()) ? " (not written)" : "");
        });
      }
      report.expect(cd::all_nan(poses.back().matrix()), "robot.link_poses", [&] {
        return "link_poses wrote past the num_links() = " + std::to_string(links) + " poses of its span at q = " + cd::format(q);
      });
    });
    cd::guarded(report, "robot.tool_pose", [&] {
      const se3::Pose T = robot.tool_pose(q);
      const std::string problem = cd::pose_problem(T, settings.rigid_tolerance);
      report.expect(problem.empty(), "robot.tool_pose", [&] { return "at q = " + cd::format(q) + ": " + problem; });
    });
  }

  // ---- tool_jacobian against central differences ------------------------------------------------------------
  std::vector<Configuration> jacobian_at = samples;
  jacobian_at.insert(jacobian_at.end(), near_limits.begin(), near_limits.end());
  const double h = settings.step;
  for (const Configuration& q : jacobian_at) {
    cd::guarded(report, "robot.jacobian", [&] {
      const Eigen::Matrix<double, 6, Eigen::Dynamic> J = robot.tool_jacobian(q);
      const bool sized = J.cols() == dof;
      report.expect(sized, "robot.jacobian_size", [&] {
        return "tool_jacobian is 6 x " + std::to_string(J.cols()) + ", dof() = " + std::to_string(dof);
      });
      if (!sized) return;
      if (!report.expect(J.allFinite(), "robot.jacobian", [&] { return "not finite at q = " + cd::format(q); })) return;
      const double scale = std::max(1.0, J.cwiseAbs().maxCoeff());
      for (int j = 0; j < dof; ++j) {
        Configuration plus = q, minus = q;
        plus[j] += h;
        minus[j] -= h;
        const se3::Pose Tp = robot.tool_pose(plus), Tm = robot.tool_pose(minus);
        Eigen::Matrix<double, 6, 1> numeric;
        numeric.head<3>() = (Tp.translation() - Tm.translation()) / (2.0 * h);
        numeric.tail<3>() = so3::log(Tp.linear() * Tm.linear().transpose()) / (2.0 * h);
        const Eigen::Matrix<double, 6, 1> analytic = J.col(j);
        const double linear_error = (analytic.head<3>() - numeric.head<3>()).cwiseAbs().maxCoeff();
        const double angular_error = (analytic.tail<3>() - numeric.tail<3>()).cwiseAbs().maxCoeff();
        const double tolerance = settings.jacobian_tolerance * scale;
        report.expect(linear_error <= tolerance && angular_error <= tolerance, "robot.jacobian", [&] {
          return "column " + std::to_string(j) + " (joint " + std::to_string(j) + ") at q = " + cd::format(q) +
                 " differs from central differences of tool_pose (h = " + cd::format(h) + "): linear rows " +
                 cd::format(analytic.head<3>()) + " vs " + cd::format(numeric.head<3>()) + ", angular rows " +
                 cd::format(analytic.tail<3>()) + " vs " + cd::format(numeric.tail<3>()) + "; error " +
                 cd::format(std::max(linear_error, angular_error)) + " > tolerance " + cd::format(tolerance);
        });
      }
    });
  }

  // ---- several threads on the same const robot --------------------------------------------------------------
  if (settings.threads > 1) {
    cd::guarded(report, "robot.threads", [&] {
      std::vector<se3::Pose> poses;
      std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>> jacobians;
      for (const Configuration& q : jacobian_at) {
        poses.push_back(robot.tool_pose(q));
        jacobians.push_back(robot.tool_jacobian(q));
      }
      const std::size_t n = jacobian_at.size();
      std::vector<std::vector<se3::Pose>> thread_poses(static_cast<std::size_t>(settings.threads), std::vector<se3::Pose>(n));
      std::vector<std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>>> thread_jacobians(
          static_cast<std::size_t>(settings.threads), std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>>(n));
      const auto errors = cd::run_concurrently(settings.threads, [&](int t) {
        for (std::size_t k = 0; k < n; ++k) {
          const std::size_t i = (k + static_cast<std::size_t>(t) * n / static_cast<std::size_t>(settings.threads)) % n;
          thread_poses[static_cast<std::size_t>(t)][i] = robot.tool_pose(jacobian_at[i]);
          thread_jacobians[static_cast<std::size_t>(t)][i] = robot.tool_jacobian(jacobian_at[i]);
        }
      });
      for (int t = 0; t < settings.threads; ++t) {
        const auto ts = static_cast<std::size_t>(t);
        if (!report.expect(errors[ts].empty(), "robot.threads", [&] { return "thread " + std::to_string(t) + " " + errors[ts]; }))
          continue;
        for (std::size_t i = 0; i < n; ++i) {
          report.expect(thread_poses[ts][i].matrix() == poses[i].matrix() && thread_jacobians[ts][i] == jacobians[i],
                        "robot.threads", [&] {
                          return "tool_pose or tool_jacobian at q = " + cd::format(jacobian_at[i]) + " on thread " +
                                 std::to_string(t) + " differs from the single-threaded result (max difference " +
                                 cd::format(std::max((thread_poses[ts][i].matrix() - poses[i].matrix()).cwiseAbs().maxCoeff(),
                                                     (thread_jacobians[ts][i] - jacobians[i]).cwiseAbs().maxCoeff())) + ")";
                        });
        }
      }
    });
  }

  // ---- optional: link_frames (RobotWithLinkFrames) --------------------------------------------------------------
  if constexpr (robot::RobotWithLinkFrames<R>) {
    for (const Configuration& q : kinematics_at) {
      cd::guarded(report, "robot.link_frames", [&] {
        std::vector<se3::Pose> poses(static_cast<std::size_t>(links));
        robot.link_poses(q, poses);
        const double nan = std::numeric_limits<double>::quiet_NaN();
        std::vector<robot::LinkFrame> frames(static_cast<std::size_t>(links),
                                             robot::LinkFrame{Eigen::Matrix3d::Constant(nan), Eigen::Vector3d::Constant(nan)});
        robot.link_frames(q, frames);
        for (int l = 0; l < links; ++l) {
          const auto& f = frames[static_cast<std::size_t>(l)];
          const auto& T = poses[static_cast<std::size_t>(l)];
          const double error = std::max((f.R - T.linear()).cwiseAbs().maxCoeff(), (f.t - T.translation()).cwiseAbs().maxCoeff());
          report.expect(error <= settings.link_frames_tolerance, "robot.link_frames", [&] {
            return "link " + std::to_string(l) + " at q = " + cd::format(q) + ": link_frames differs from link_poses by " +
                   (std::isnan(error) ? std::string("NaN (not written?)") : cd::format(error)) + " > " +
                   cd::format(settings.link_frames_tolerance) + " (t " + cd::format(f.t) + " vs " + cd::format(T.translation()) + ")";
          });
        }
      });
    }
  } else {
    report.note("not a robot::RobotWithLinkFrames: robot.link_frames not checked");
  }

  // ---- optional: hand and fingers (RobotWithHand) -----------------------------------------------------------
  if constexpr (robot::RobotWithHand<R>) {
    cd::guarded(report, "robot.hand", [&] {
      const int hand = robot.hand_link();
      report.expect(hand >= 0 && hand < links, "robot.hand", [&] {
        return "hand_link() = " + std::to_string(hand) + " is not in [0, " + std::to_string(links) + ")";
      });
      const std::vector<int> fingers = robot.finger_links();
      for (int f : fingers)
        report.expect(f >= 0 && f < links, "robot.hand", [&] {
          return "finger_links() holds " + std::to_string(f) + ", not in [0, " + std::to_string(links) + ")";
        });
    });
  } else {
    report.note("not a robot::RobotWithHand: robot.hand not checked");
  }
  return report;
}

/// Runs the SphereRobot conformance checks (see the file comment) on `robot`: its collision spheres and its
/// self-collision exclusions. The Robot checks are check_robot's.
template <robot::SphereRobot R>
ConformanceReport check_sphere_robot(const R& robot, const SphereRobotConformanceSettings& settings = {}) {
  namespace cd = conformance_detail;
  validate(settings);
  ConformanceReport report;
  report.subject = "SphereRobot";
  cd::guarded(report, "sphere_robot.spheres", [&] {
    const int links = robot.num_links();
    const std::span<const robot::LinkSphere> spheres = robot.collision_spheres();
    report.expect(static_cast<long>(spheres.size()) >= settings.min_spheres, "sphere_robot.count", [&] {
      return "collision_spheres() has " + std::to_string(spheres.size()) + " spheres, fewer than " +
             std::to_string(settings.min_spheres);
    });
    for (std::size_t i = 0; i < spheres.size(); ++i) {
      const robot::LinkSphere& s = spheres[i];
      report.expect(s.link >= 0 && s.link < links, "sphere_robot.link", [&] {
        return "sphere " + std::to_string(i) + " is on link " + std::to_string(s.link) + ", not in [0, " +
               std::to_string(links) + ")";
      });
      report.expect(std::isfinite(s.radius) && s.radius > 0.0, "sphere_robot.radius", [&] {
        return "sphere " + std::to_string(i) + " (link " + std::to_string(s.link) + ") has radius " + cd::format(s.radius) +
               ", must be finite and > 0";
      });
      report.expect(s.center.allFinite(), "sphere_robot.center", [&] {
        return "sphere " + std::to_string(i) + " (link " + std::to_string(s.link) + ") has centre " + cd::format(s.center);
      });
    }
    const std::span<const robot::LinkSphere> again = robot.collision_spheres();
    bool same = again.size() == spheres.size();
    for (std::size_t i = 0; same && i < spheres.size(); ++i)
      same = again[i].link == spheres[i].link && again[i].radius == spheres[i].radius && again[i].center == spheres[i].center;
    report.expect(same, "sphere_robot.stable", [&] { return "collision_spheres() returned different spheres when called twice"; });

    for (int a = 0; a < links; ++a) {
      report.expect(static_cast<bool>(robot.self_collision_excluded(a, a)), "sphere_robot.exclusion_reflexive", [&] {
        return "self_collision_excluded(" + std::to_string(a) + ", " + std::to_string(a) + ") is false: a link never collides with itself";
      });
      for (int b = a + 1; b < links; ++b) {
        const bool ab = robot.self_collision_excluded(a, b), ba = robot.self_collision_excluded(b, a);
        report.expect(ab == ba, "sphere_robot.exclusion_symmetric", [&] {
          return "self_collision_excluded(" + std::to_string(a) + ", " + std::to_string(b) + ") = " + (ab ? "true" : "false") +
                 " but self_collision_excluded(" + std::to_string(b) + ", " + std::to_string(a) + ") = " + (ba ? "true" : "false");
        });
      }
    }
  });
  return report;
}

}  // namespace nodtamp::testing

#pragma once
/// @file fcl_checker.hpp
/// A validity checker built on FCL, the way a MoveIt/OMPL user would build one: one fcl::Sphere collision object
/// per robot sphere, the obstacles in a DynamicAABBTree broadphase manager (point clouds as one fcl::Sphere per
/// point, boxes as fcl::Box, meshes as fcl::BVHModel<OBBRSS>). It answers the same question as collision::Scene
/// (environment only: no self-collision, no held objects), and exists as a reference and for meshes, which Scene
/// does not handle. It is much slower than Scene on spheres and clouds (see docs/motion.md).
///
/// Thread safety: valid() moves the robot's FCL objects, so one FclChecker must not be queried from two threads.

#include <fcl/fcl.h>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "nodtamp/collision/link_kinematics.hpp"
#include "nodtamp/collision/primitives.hpp"
#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::collision {

template <robot::SphereRobot R>
class FclChecker {
 public:
  using Configuration = typename R::Configuration;

  explicit FclChecker(R robot) : robot_(std::move(robot)) {
    for (const auto& s : robot_.collision_spheres()) {
      auto geometry = std::make_shared<fcl::Sphered>(s.radius);
      robot_objects_.push_back(std::make_unique<fcl::CollisionObjectd>(geometry));
      sphere_link_.push_back(s.link);
      sphere_center_.push_back(s.center);
    }
    manager_ = std::make_unique<fcl::DynamicAABBTreeCollisionManagerd>();
  }
  FclChecker(const FclChecker&) = delete;
  FclChecker& operator=(const FclChecker&) = delete;

  void add_sphere(const Eigen::Vector3d& center, double radius) {
    require_sphere(Sphere{center, radius}, "FclChecker sphere");
    add_object(std::make_shared<fcl::Sphered>(radius), se3::make_pose(Eigen::Matrix3d::Identity(), center));
  }
  void add_box(const Box& box) {
    require_box(box, "FclChecker box");
    add_object(std::make_shared<fcl::Boxd>(2.0 * box.half_extents), box.world_T_box);
  }
  /// Every point a sphere of `radius` (what Scene models with a SphereCloud).
  void add_cloud(const Eigen::Matrix3Xd& points, double radius) {
    if (!points.allFinite()) detail::fail("FclChecker cloud contains NaN or infinite points");
    auto geometry = std::make_shared<fcl::Sphered>(radius);
    for (Eigen::Index i = 0; i < points.cols(); ++i)
      add_object(geometry, se3::make_pose(Eigen::Matrix3d::Identity(), points.col(i)), false);
    manager_->setup();
  }
  /// A triangle mesh (vertices 3 x V, triangles 3 x F of vertex indices), placed at world_T_mesh.
  void add_mesh(const Eigen::Matrix3Xd& vertices, const Eigen::Matrix3Xi& triangles, const se3::Pose& world_T_mesh) {
    auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    std::vector<fcl::Vector3d> v(vertices.cols());
    std::vector<fcl::Triangle> t(triangles.cols());
    for (Eigen::Index i = 0; i < vertices.cols(); ++i) v[i] = vertices.col(i);
    for (Eigen::Index i = 0; i < triangles.cols(); ++i) {
      if ((triangles.col(i).array() < 0).any() || (triangles.col(i).array() >= vertices.cols()).any())
        detail::fail("FclChecker mesh triangle " + std::to_string(i) + " indexes a missing vertex");
      t[i] = fcl::Triangle(triangles(0, i), triangles(1, i), triangles(2, i));
    }
    model->beginModel();
    model->addSubModel(v, t);
    model->endModel();
    add_object(model, world_T_mesh);
  }

  const R& robot() const { return robot_; }

  bool valid(const Configuration& q) const {
    if (!q.allFinite() || (q.array() < robot_.lower_limits().array()).any() ||
        (q.array() > robot_.upper_limits().array()).any())
      return false;
    frames_.resize(robot_.num_links());
    LinkKinematics<R>::compute(robot_, q, scratch_, frames_);
    for (std::size_t i = 0; i < robot_objects_.size(); ++i) {
      const LinkFrame& f = frames_[sphere_link_[i]];
      robot_objects_[i]->setTranslation(f.R * sphere_center_[i] + f.t);
      robot_objects_[i]->computeAABB();
      fcl::DefaultCollisionData<double> data;
      manager_->collide(robot_objects_[i].get(), &data, fcl::DefaultCollisionFunction<double>);
      if (data.result.isCollision()) return false;
    }
    return true;
  }
  bool motion_valid(const Configuration& a, const Configuration& b, double resolution) const {
    std::uint64_t states = 0;
    return motion_valid(a, b, resolution, states);
  }
  bool motion_valid(const Configuration& a, const Configuration& b, double resolution, std::uint64_t& states) const {
    return motion_valid_by_bisection(a, b, resolution, [this](const Configuration& q) { return valid(q); }, states);
  }

 private:
  void add_object(std::shared_ptr<fcl::CollisionGeometryd> geometry, const se3::Pose& pose, bool setup = true) {
    auto object = std::make_unique<fcl::CollisionObjectd>(geometry, pose.linear(), pose.translation());
    object->computeAABB();
    manager_->registerObject(object.get());
    obstacles_.push_back(std::move(object));
    if (setup) manager_->setup();
  }

  R robot_;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> robot_objects_;
  std::vector<int> sphere_link_;
  std::vector<Eigen::Vector3d> sphere_center_;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> obstacles_;
  std::unique_ptr<fcl::DynamicAABBTreeCollisionManagerd> manager_;
  mutable std::vector<se3::Pose> scratch_;
  mutable std::vector<LinkFrame> frames_;
};

}  // namespace nodtamp::collision

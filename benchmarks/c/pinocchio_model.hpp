// A chain read from a text file (gravity z, then per joint: "revolute(1)/prismatic(0) axis(3) R(9, row-major) p(3)
// mass com(3) I(9) armature"): benchmarks/forward_dynamics.py's model_text. An axis along +x/+y/+z gets
// Pinocchio's aligned joint, as its URDF parser does.
#pragma once
#include <pinocchio/multibody.hpp>
#include <fstream>
#include <string>
#include <vector>

static pinocchio::Model read_model(const char* path) {
  pinocchio::Model model;
  std::ifstream in(path);
  double gz;
  in >> gz;
  model.gravity.linear(Eigen::Vector3d(0, 0, gz));
  int revolute;
  pinocchio::JointIndex parent = 0;
  std::vector<double> armature;
  while (in >> revolute) {
    Eigen::Vector3d axis, p, com;
    Eigen::Matrix3d R, I;
    double m, arm;
    in >> axis[0] >> axis[1] >> axis[2];
    for (int i = 0; i < 9; ++i) in >> R(i / 3, i % 3);
    in >> p[0] >> p[1] >> p[2] >> m >> com[0] >> com[1] >> com[2];
    for (int i = 0; i < 9; ++i) in >> I(i / 3, i % 3);
    in >> arm;
    armature.push_back(arm);
    pinocchio::SE3 place(R, p);
    std::string name = "j" + std::to_string(parent);
    if (!revolute) parent = model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), place, name);
    else if (axis == Eigen::Vector3d::UnitX()) parent = model.addJoint(parent, pinocchio::JointModelRX(), place, name);
    else if (axis == Eigen::Vector3d::UnitY()) parent = model.addJoint(parent, pinocchio::JointModelRY(), place, name);
    else if (axis == Eigen::Vector3d::UnitZ()) parent = model.addJoint(parent, pinocchio::JointModelRZ(), place, name);
    else parent = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), place, name);
    model.appendBodyToJoint(parent, pinocchio::Inertia(m, com, I), pinocchio::SE3::Identity());
  }
  for (int i = 0; i < model.nv; ++i) model.armature[i] = armature[i];
  return model;
}

// The floor for a generated forward dynamics: Pinocchio's aba per call from C++ (-O3 -march=native), on a chain
// read from a text file (gravity z, then per joint: "revolute(1)/prismatic(0) axis(3) R(9, row-major) p(3) mass
// com(3) I(9) armature"). An axis along +x/+y/+z gets Pinocchio's aligned joint, as its URDF parser does.
// argv: model file, calls per round. Prints the ns per call (best of 7 rounds), then q̈ at the first state.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

static void state(Eigen::VectorXd& q, Eigen::VectorXd& v, Eigen::VectorXd& tau, long k) {
  for (int i = 0; i < q.size(); ++i) { q[i] = 0.1 * i + 1e-6 * k; v[i] = 0.2 - 0.05 * i; tau[i] = 0.3; }
}

int main(int argc, char** argv) {
  pinocchio::Model model;
  std::ifstream in(argv[1]);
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
  pinocchio::Data data(model);
  long reps = std::atol(argv[2]);
  Eigen::VectorXd q = pinocchio::neutral(model), v(model.nv), tau(model.nv);
  double best = 1e30, sink = 0;
  for (int round = 0; round < 7; ++round) {
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < reps; ++k) {
      state(q, v, tau, k);
      pinocchio::aba(model, data, q, v, tau);
      sink += data.ddq[0];
    }
    double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() / reps;
    if (ns < best) best = ns;
  }
  state(q, v, tau, 0);
  pinocchio::aba(model, data, q, v, tau);
  std::printf("%.1f %g\n", best, sink);
  for (int i = 0; i < model.nv; ++i) std::printf("%.17g ", data.ddq[i]);
  std::printf("\n");
}

// The hand-written C++ floor of a robot's simulate() run on Pinocchio (#24, aim 3): the same closed loop as
// tdcsym's compiled loop, written as tests/oracle.py's pinocchio_tdc_loop writes it in numpy — TDC (27) with
// D̄* = diag(α), Ẍ(t−T) by difference, commanded memory, position or pose task (orientation error vex(R_d Rᵀ)/2),
// τ = sat(K_T JᵀF + (I − JᵀJ̄ᵀ)τ₀) with the posture torque through J̄ (Λ J D⁻¹, D by CRBA) when redundant, the
// bound (41) (m = 3: the extreme eigenvalues of J D⁻¹ Jᵀ by Eigen's closed-form 3×3 solver; m = 6: J D⁻¹ Jᵀ and
// J D⁻¹ K_T Jᵀ kept per sample, as the compiled loop outputs them), the manipulability (QR of Jᵀ), the halt checks,
// and n_sub RK4 steps of Pinocchio's aba (friction subtracted) per sample with τ held.
//
// argv: model file (pinocchio_model.hpp's format), run file, rounds, output file. The run file: n m N n_sub T h Kp Kd
// K_null k_q, then α (m), k_T (n), τ_max (n), Coulomb (n), viscous (n), q0 (n), the tool's R (9, row-major) and
// p (3) in the last joint's frame, then N rows of X_d Ẋ_d Ẍ_d (9 each). Prints the best and the median ms of the
// rounds; writes q and τ per sample of the last round (N rows of 2n numbers).
#include "pinocchio_model.hpp"
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Run {
  int n, m;
  long N, n_sub;
  double T, h, Kp, Kd, K_null, k_q;
  VectorXd alpha, kT, tau_max, coulomb, viscous, q0;
  Eigen::Matrix3d R_tool;
  Eigen::Vector3d p_tool;
  MatrixXd refs;  // N × 9
};

static Run read_run(const char* path) {
  Run r;
  std::ifstream in(path);
  in >> r.n >> r.m >> r.N >> r.n_sub >> r.T >> r.h >> r.Kp >> r.Kd >> r.K_null >> r.k_q;
  auto vec = [&](VectorXd& v, int size) { v.resize(size); for (int i = 0; i < size; ++i) in >> v[i]; };
  vec(r.alpha, r.m); vec(r.kT, r.n); vec(r.tau_max, r.n); vec(r.coulomb, r.n); vec(r.viscous, r.n); vec(r.q0, r.n);
  for (int i = 0; i < 9; ++i) in >> r.R_tool(i / 3, i % 3);
  in >> r.p_tool[0] >> r.p_tool[1] >> r.p_tool[2];
  r.refs.resize(r.N, 9);
  for (long k = 0; k < r.N; ++k)
    for (int j = 0; j < 9; ++j) in >> r.refs(k, j);
  return r;
}

static Eigen::Vector3d vex(const Eigen::Matrix3d& S) {
  return 0.5 * Eigen::Vector3d(S(2, 1) - S(1, 2), S(0, 2) - S(2, 0), S(1, 0) - S(0, 1));
}

// one run; q and τ per sample into out (N × 2n), the bound's numbers into sink (so that nothing is optimised away)
static void run(const pinocchio::Model& model, pinocchio::Data& data, pinocchio::FrameIndex frame, const Run& r,
                MatrixXd& out, double& sink) {
  const int n = r.n, m = r.m;
  const bool pose = m == 6, redundant = n > m;
  VectorXd q = r.q0, qd = VectorXd::Zero(n), F_prev = VectorXd::Zero(m), Xdot_prev = VectorXd::Zero(m);
  pinocchio::framesForwardKinematics(model, data, q);
  const Eigen::Matrix3d R_d = data.oMf[frame].rotation();
  MatrixXd J6(6, n), D(n, n), gains(m, m);
  VectorXd x(2 * n), k1(2 * n), k2(2 * n), k3(2 * n), k4(2 * n), xa(2 * n);
  auto f = [&](const VectorXd& s, const VectorXd& u, VectorXd& dx) {
    const VectorXd v = s.tail(n);
    VectorXd fric(n);
    for (int i = 0; i < n; ++i) fric[i] = r.coulomb[i] * ((v[i] > 0) - (v[i] < 0)) + r.viscous[i] * v[i];
    pinocchio::aba(model, data, s.head(n), v, u - fric);
    dx.head(n) = v;
    dx.tail(n) = data.ddq;
  };
  bool halted = false;
  for (long k = 0; k < r.N; ++k) {
    pinocchio::computeJointJacobians(model, data, q);
    pinocchio::updateFramePlacements(model, data);
    J6.setZero();
    pinocchio::getFrameJacobian(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
    const MatrixXd J = J6.topRows(m);
    const Eigen::Vector3d X = data.oMf[frame].translation();
    const VectorXd Xdot = J * qd;
    VectorXd e(m), e_d(m), acc(m);
    const Eigen::Vector3d Xd = r.refs.row(k).segment<3>(0), Xd_d = r.refs.row(k).segment<3>(3);
    const Eigen::Vector3d Xd_dd = r.refs.row(k).segment<3>(6);
    if (pose) {
      e << Xd - X, vex(R_d * data.oMf[frame].rotation().transpose());
      e_d << Xd_d - Xdot.head<3>(), -Xdot.tail<3>();
      acc << Xd_dd, Eigen::Vector3d::Zero();
    } else {
      e = Xd - X; e_d = Xd_d - Xdot; acc = Xd_dd;
    }
    const VectorXd V = acc + r.Kd * e_d + r.Kp * e;
    const VectorXd F = r.alpha.cwiseProduct(V) + F_prev - r.alpha.cwiseProduct((Xdot - Xdot_prev) / r.T);
    VectorXd command = r.kT.cwiseProduct(J.transpose() * F);
    pinocchio::crba(model, data, q);
    D = data.M.selfadjointView<Eigen::Upper>();
    const Eigen::LDLT<MatrixXd> ldlt(D);
    const MatrixXd DJ = ldlt.solve(J.transpose());  // D⁻¹Jᵀ
    const MatrixXd mobility = J * DJ;               // J D⁻¹ Jᵀ = Λ⁻¹
    if (redundant) {
      const MatrixXd Jbar_T = mobility.ldlt().solve(DJ.transpose());
      const VectorXd tau0 = -r.K_null * (qd + r.k_q * (q - r.q0));
      command += tau0 - J.transpose() * (Jbar_T * tau0);
    }
    const VectorXd tau = command.cwiseMax(-r.tau_max).cwiseMin(r.tau_max);
    // the bound (41): isotropic m = 3 in closed form (ρ = ‖A‖₂ = max |1 − α k_T μ|, λ_min(D*) = 1/μ_max)
    if (m == 3) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(Eigen::Matrix3d(mobility), Eigen::EigenvaluesOnly);
      const double c = r.alpha[0] * r.kT[0];
      sink += std::max(std::fabs(1 - c * eig.eigenvalues()[0]), std::fabs(1 - c * eig.eigenvalues()[2]))
              + 1 / eig.eigenvalues()[2];
    } else {
      gains = J * ldlt.solve(r.kT.asDiagonal() * J.transpose());  // J D⁻¹ K_T Jᵀ
      sink += mobility(0, 0) + gains(0, 0);
    }
    const Eigen::HouseholderQR<MatrixXd> qr(J.transpose());
    double manip = 1;
    for (int i = 0; i < m; ++i) manip *= qr.matrixQR()(i, i);
    manip = std::fabs(manip);
    const double s = q.cwiseAbs().sum() + qd.cwiseAbs().sum();
    const int flag = !(s < 1e12) ? 1 : qd.norm() > 50 ? 2 : e.head<3>().norm() > 0.5 ? 3 : manip < 1e-6 ? 4 : 0;
    out.row(k) << q.transpose(), tau.transpose();
    if (halted || flag) { halted = true; continue; }
    F_prev = F;
    Xdot_prev = Xdot;
    x << q, qd;
    for (long i = 0; i < r.n_sub; ++i) {  // RK4 with τ held
      f(x, tau, k1);
      xa = x + r.h / 2 * k1; f(xa, tau, k2);
      xa = x + r.h / 2 * k2; f(xa, tau, k3);
      xa = x + r.h * k3; f(xa, tau, k4);
      x += r.h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    q = x.head(n);
    qd = x.tail(n);
  }
}

int main(int argc, char** argv) {
  pinocchio::Model model = read_model(argv[1]);
  const Run r = read_run(argv[2]);
  const int rounds = std::atoi(argv[3]);
  model.addFrame(pinocchio::Frame("tool", model.njoints - 1, 0, pinocchio::SE3(r.R_tool, r.p_tool),
                                  pinocchio::OP_FRAME));
  pinocchio::Data data(model);
  const pinocchio::FrameIndex frame = model.getFrameId("tool");
  MatrixXd out(r.N, 2 * r.n);
  std::vector<double> ms;
  double sink = 0;
  for (int round = 0; round < rounds; ++round) {
    auto t0 = std::chrono::steady_clock::now();
    run(model, data, frame, r, out, sink);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  std::printf("%.3f %.3f %g\n", ms[0], ms[ms.size() / 2], sink);
  std::FILE* fo = std::fopen(argv[4], "w");
  for (long k = 0; k < r.N; ++k) {
    for (int j = 0; j < 2 * r.n; ++j) std::fprintf(fo, "%.17g ", out(k, j));
    std::fprintf(fo, "\n");
  }
  std::fclose(fo);
}

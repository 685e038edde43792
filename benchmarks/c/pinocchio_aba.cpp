// The floor for a generated forward dynamics: Pinocchio's aba per call from C++ (-O3 -march=native), on a chain
// read from a text file (pinocchio_model.hpp).
// argv: model file, calls per round. Prints the ns per call (best of 7 rounds), then q̈ at the first state.
#include "pinocchio_model.hpp"
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>

static void state(Eigen::VectorXd& q, Eigen::VectorXd& v, Eigen::VectorXd& tau, long k) {
  for (int i = 0; i < q.size(); ++i) { q[i] = 0.1 * i + 1e-6 * k; v[i] = 0.2 - 0.05 * i; tau[i] = 0.3; }
}

int main(int argc, char** argv) {
  pinocchio::Model model = read_model(argv[1]);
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

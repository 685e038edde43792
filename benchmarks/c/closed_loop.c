/* The plain-C floor of one simulate() run: the same closed loop as tdcsym's compiled loop — TDC (27)
 * with D̄* = αI, Ẍ(t−T) by difference, commanded memory, τ = sat(k_T JᵀF, ±τ_max), zero-order hold,
 * RK4 plant with Table 1 friction, the instability checks and the per-sample outputs (X, q, q̇, τ, F,
 * ‖A‖₂, ρ(A), λ_min(D*), det J, flag) — written directly in C over closed-form dynamics.
 *
 * The dynamics come from "arm_closed_form.h" (D, C, G, fk, J of the Table 1 arm as plain C expressions
 * in c_i = cos q_i, s_i = sin q_i, written by benchmarks/simulate.py with SymPy's CSE from the same
 * derivation; no CasADi). The loop, the 3×3 solve and the symmetric 3×3 eigenvalues are written here.
 * Built as a shared object and called from benchmarks/simulate.py, in the same process as simulate().
 */
#include <math.h>
#include <string.h>
#include "arm_closed_form.h"

#define N_OUT 20

static void solve3(const double A[9], const double b[3], double x[3]) {
    /* Gaussian elimination with partial pivoting on a copy (row-major A) */
    double M[3][4];
    for (int i = 0; i < 3; ++i) { for (int j = 0; j < 3; ++j) M[i][j] = A[3 * i + j]; M[i][3] = b[i]; }
    for (int c = 0; c < 3; ++c) {
        int p = c;
        for (int r = c + 1; r < 3; ++r) if (fabs(M[r][c]) > fabs(M[p][c])) p = r;
        if (p != c) for (int j = 0; j < 4; ++j) { double t = M[c][j]; M[c][j] = M[p][j]; M[p][j] = t; }
        for (int r = c + 1; r < 3; ++r) {
            double f = M[r][c] / M[c][c];
            for (int j = c; j < 4; ++j) M[r][j] -= f * M[c][j];
        }
    }
    for (int i = 2; i >= 0; --i) {
        double s = M[i][3];
        for (int j = i + 1; j < 3; ++j) s -= M[i][j] * x[j];
        x[i] = s / M[i][i];
    }
}

static void sym_eig3(const double M[9], double ev[3]) {
    /* ascending eigenvalues of a symmetric 3×3 matrix, trigonometric method */
    double p1 = M[1] * M[1] + M[2] * M[2] + M[5] * M[5];
    double q = (M[0] + M[4] + M[8]) / 3;
    double p2 = (M[0] - q) * (M[0] - q) + (M[4] - q) * (M[4] - q) + (M[8] - q) * (M[8] - q) + 2 * p1;
    double p = sqrt(p2 / 6);
    if (p == 0) { ev[0] = ev[1] = ev[2] = q; return; }
    double B[9];
    for (int i = 0; i < 9; ++i) B[i] = (M[i] - (i % 4 == 0 ? q : 0)) / p;
    double det = B[0] * (B[4] * B[8] - B[5] * B[7]) - B[1] * (B[3] * B[8] - B[5] * B[6])
               + B[2] * (B[3] * B[7] - B[4] * B[6]);
    double r = det / 2;
    r = r < -1 ? -1 : (r > 1 ? 1 : r);
    double phi = acos(r) / 3;
    ev[2] = q + 2 * p * cos(phi);
    ev[0] = q + 2 * p * cos(phi + 2 * M_PI / 3);
    ev[1] = 3 * q - ev[0] - ev[2];
}

static void accel(const double q[3], const double qd[3], const double tau[3], double qdd[3]) {
    double cs[6] = {cos(q[0]), cos(q[1]), cos(q[2]), sin(q[0]), sin(q[1]), sin(q[2])};
    double D[9], C[3], G[3], rhs[3];
    arm_D(cs, D);
    arm_C(cs, qd, C);
    arm_G(cs, G);
    for (int i = 0; i < 3; ++i) {
        double fr = 0.3 * qd[i] + 0.5 * (qd[i] > 0 ? 1.0 : (qd[i] < 0 ? -1.0 : 0.0));
        rhs[i] = tau[i] - C[i] - G[i] - fr;
    }
    /* D is block diagonal for this arm (D12 = D13 = 0, checked by the benchmark): 1 + 2×2 by Cramer */
    qdd[0] = rhs[0] / D[0];
    double det = D[4] * D[8] - D[5] * D[7];
    qdd[1] = (rhs[1] * D[8] - D[5] * rhs[2]) / det;
    qdd[2] = (D[4] * rhs[2] - D[7] * rhs[1]) / det;
}

/* refs: (n, 9) row-major X_d, Ẋ_d, Ẍ_d; outs: (n, N_OUT) row-major. Returns the number of samples run. */
long floor_run(const double q0[3], const double* refs, long n, long n_sub, double h, double T, double alpha,
               double kT, double Kp, double Kd, double tau_max, double* outs) {
    double q[3], qd[3] = {0, 0, 0}, F_prev[3] = {0, 0, 0}, Xdot_prev[3] = {0, 0, 0};
    memcpy(q, q0, sizeof(q));
    int halted = 0;
    for (long k = 0; k < n; ++k) {
        const double* r = refs + 9 * k;
        double* o = outs + N_OUT * k;
        double cs[6] = {cos(q[0]), cos(q[1]), cos(q[2]), sin(q[0]), sin(q[1]), sin(q[2])};
        double J[9], X[3], D[9], Xdot[3], e[3], e_d[3], F[3], tau[3];
        arm_J(cs, J);
        arm_fk(cs, X);
        arm_D(cs, D);
        for (int i = 0; i < 3; ++i) Xdot[i] = J[3 * i] * qd[0] + J[3 * i + 1] * qd[1] + J[3 * i + 2] * qd[2];
        for (int i = 0; i < 3; ++i) {
            e[i] = r[i] - X[i];
            e_d[i] = r[3 + i] - Xdot[i];
            double V = r[6 + i] + Kd * e_d[i] + Kp * e[i];
            F[i] = alpha * V + F_prev[i] - alpha * (Xdot[i] - Xdot_prev[i]) / T;
        }
        for (int j = 0; j < 3; ++j) {
            double t = kT * (J[j] * F[0] + J[3 + j] * F[1] + J[6 + j] * F[2]);
            tau[j] = t > tau_max ? tau_max : (t < -tau_max ? -tau_max : t);
        }
        /* the bound: mobility M = J D⁻¹ Jᵀ (symmetric); A = I − α k_T M has eigenvalues 1 − α k_T μ */
        double Dinv_JT[9], M[9], col[3], x[3], mu[3];
        for (int j = 0; j < 3; ++j) {
            for (int i = 0; i < 3; ++i) col[i] = J[3 * j + i];
            solve3(D, col, x);
            for (int i = 0; i < 3; ++i) Dinv_JT[3 * i + j] = x[i];
        }
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                M[3 * i + j] = J[3 * i] * Dinv_JT[j] + J[3 * i + 1] * Dinv_JT[3 + j] + J[3 * i + 2] * Dinv_JT[6 + j];
        sym_eig3(M, mu);
        double rho = 0;
        for (int i = 0; i < 3; ++i) { double a = fabs(1 - alpha * kT * mu[i]); rho = a > rho ? a : rho; }
        double det = J[0] * (J[4] * J[8] - J[5] * J[7]) - J[1] * (J[3] * J[8] - J[5] * J[6])
                   + J[2] * (J[3] * J[7] - J[4] * J[6]);
        double s6 = fabs(q[0]) + fabs(q[1]) + fabs(q[2]) + fabs(qd[0]) + fabs(qd[1]) + fabs(qd[2]);
        double nqd = sqrt(qd[0] * qd[0] + qd[1] * qd[1] + qd[2] * qd[2]);
        double ne = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
        int flag = !(s6 < 1e12) ? 1 : nqd > 50 ? 2 : ne > 0.5 ? 3 : fabs(det) < 1e-6 ? 4 : 0;
        memcpy(o, X, sizeof(X)); memcpy(o + 3, q, sizeof(q)); memcpy(o + 6, qd, sizeof(qd));
        memcpy(o + 9, tau, sizeof(tau)); memcpy(o + 12, F, sizeof(F));
        o[15] = rho; o[16] = rho; o[17] = 1 / mu[2]; o[18] = det; o[19] = halted ? 9 : flag;
        if (halted || flag) { halted = 1; continue; }
        memcpy(F_prev, F, sizeof(F));
        memcpy(Xdot_prev, Xdot, sizeof(Xdot));
        for (long s = 0; s < n_sub; ++s) {   /* RK4 with τ held */
            double k1q[3], k1v[3], k2q[3], k2v[3], k3q[3], k3v[3], k4q[3], k4v[3], qa[3], va[3];
            memcpy(k1q, qd, sizeof(qd)); accel(q, qd, tau, k1v);
            for (int i = 0; i < 3; ++i) { qa[i] = q[i] + h / 2 * k1q[i]; va[i] = qd[i] + h / 2 * k1v[i]; }
            memcpy(k2q, va, sizeof(va)); accel(qa, va, tau, k2v);
            for (int i = 0; i < 3; ++i) { qa[i] = q[i] + h / 2 * k2q[i]; va[i] = qd[i] + h / 2 * k2v[i]; }
            memcpy(k3q, va, sizeof(va)); accel(qa, va, tau, k3v);
            for (int i = 0; i < 3; ++i) { qa[i] = q[i] + h * k3q[i]; va[i] = qd[i] + h * k3v[i]; }
            memcpy(k4q, va, sizeof(va)); accel(qa, va, tau, k4v);
            for (int i = 0; i < 3; ++i) {
                q[i] += h / 6 * (k1q[i] + 2 * k2q[i] + 2 * k3q[i] + k4q[i]);
                qd[i] += h / 6 * (k1v[i] + 2 * k2v[i] + 2 * k3v[i] + k4v[i]);
            }
        }
    }
    return n;
}

/* The hand-written plain-C floor of one simulate() run of the paper's arm (Table 1, slender rods): the same
 * closed loop as tdcsym's compiled loop — TDC (27) with D̄* = αI, Ẍ(t−T) by difference, commanded memory,
 * τ = sat(k_T JᵀF, ±τ_max), zero-order hold, RK4 plant with Table 1 friction, the instability checks and the
 * per-sample outputs (X, q, q̇, τ, F, ‖A‖₂, ρ(A), λ_min(D*), det J, flag).
 *
 * Nothing here is generated: the dynamics are written out by hand from the arm's geometry (joint 1 a yaw about
 * z, joints 2 and 3 pitch joints; r = l2 c2 + l3 c23 the horizontal reach), so that D12 = D13 = 0 and the plant
 * solves a 1 + 2×2 system. The bound uses the same structure: in the frame (radial, azimuthal, vertical) turned
 * by q1, M = J D⁻¹ Jᵀ splits into r²/D11 (azimuthal) and the 2×2 P = Jp Dp⁻¹ Jpᵀ of the vertical plane, whose
 * eigenvalues are tr/2 ± √(tr²/4 − det): no cubic, no trigonometry. With D̄* = αI and K_T = k_T I the matrix
 * A = I − αk_T M of (41) is symmetric, so ‖A‖₂ = ρ(A) = max |1 − αk_T μ| over M's eigenvalues μ, and
 * λ_min(D*) = 1/μ_max.
 *
 * Built as a shared object and called from benchmarks/simulate.py, in the same process as simulate(), which
 * checks it against simulate() sample by sample.
 */
#include <math.h>
#include <string.h>

#define N_OUT 20

typedef struct {
    double m2, m3, l1, l2, l3, g, viscous, coulomb;
} Arm;

typedef struct {   /* the configuration's trigonometry and reach, computed once per evaluation */
    double c1, s1, c2, s2, c3, s3, c23, s23, r, h2, h3;  /* h2 = l2 s2 + l3 s23, h3 = l3 s23 */
} Trig;

static inline void trig(const Arm* a, const double q[3], Trig* t) {
    t->c1 = cos(q[0]); t->s1 = sin(q[0]);
    t->c2 = cos(q[1]); t->s2 = sin(q[1]);
    t->c3 = cos(q[2]); t->s3 = sin(q[2]);
    t->c23 = t->c2 * t->c3 - t->s2 * t->s3;
    t->s23 = t->s2 * t->c3 + t->c2 * t->s3;
    t->r = a->l2 * t->c2 + a->l3 * t->c23;
    t->h3 = a->l3 * t->s23;
    t->h2 = a->l2 * t->s2 + t->h3;
}

/* D (its four non-zero entries: D11, D22, D23, D33) of the rods: link 2 and 3 kinetic energy, I_i = m_i l_i²/12 */
static inline void inertia(const Arm* a, const Trig* t, double* D11, double* D22, double* D23, double* D33) {
    const double I3 = a->m3 * a->l3 * a->l3 / 12, r3 = a->l2 * t->c2 + 0.5 * a->l3 * t->c23;
    *D11 = a->m2 * a->l2 * a->l2 / 3 * t->c2 * t->c2 + a->m3 * r3 * r3 + I3 * t->c23 * t->c23;
    *D33 = a->m3 * a->l3 * a->l3 / 3;
    *D23 = a->m3 * (a->l3 * a->l3 / 4 + 0.5 * a->l2 * a->l3 * t->c3) + I3;
    *D22 = a->m2 * a->l2 * a->l2 / 3 + a->m3 * (a->l2 * a->l2 + a->l3 * a->l3 / 4 + a->l2 * a->l3 * t->c3) + I3;
}

/* q̈ from D q̈ = τ − C − G − friction, C from the Christoffel symbols of D (only D11(q2, q3), D22(q3), D23(q3)) */
static inline void accel(const Arm* a, const double q[3], const double qd[3], const double tau[3], double qdd[3]) {
    Trig t;
    trig(a, q, &t);
    double D11, D22, D23, D33;
    inertia(a, &t, &D11, &D22, &D23, &D33);
    const double I3 = a->m3 * a->l3 * a->l3 / 12, r3 = a->l2 * t.c2 + 0.5 * a->l3 * t.c23;
    const double A2 = a->m2 * a->l2 * a->l2 / 3;
    /* ∂D11/∂q2, ∂D11/∂q3, ∂D22/∂q3 = 2 ∂D23/∂q3 */
    const double dA = -2 * A2 * t.c2 * t.s2 - 2 * a->m3 * r3 * (a->l2 * t.s2 + 0.5 * a->l3 * t.s23)
                      - 2 * I3 * t.c23 * t.s23;
    const double dB = -a->m3 * r3 * a->l3 * t.s23 - 2 * I3 * t.c23 * t.s23;
    const double dD = -a->m3 * a->l2 * a->l3 * t.s3;
    const double C1 = dA * qd[0] * qd[1] + dB * qd[0] * qd[2];
    const double C2 = -0.5 * dA * qd[0] * qd[0] + dD * qd[1] * qd[2] + 0.5 * dD * qd[2] * qd[2];
    const double C3 = -0.5 * dB * qd[0] * qd[0] - 0.5 * dD * qd[1] * qd[1];
    const double G2 = a->g * (a->m2 * 0.5 * a->l2 * t.c2 + a->m3 * (a->l2 * t.c2 + 0.5 * a->l3 * t.c23));
    const double G3 = a->g * a->m3 * 0.5 * a->l3 * t.c23;
    double rhs[3];
    const double C[3] = {C1, C2, C3}, G[3] = {0, G2, G3};
    for (int i = 0; i < 3; ++i) {
        double sgn = qd[i] > 0 ? 1.0 : (qd[i] < 0 ? -1.0 : 0.0);
        rhs[i] = tau[i] - C[i] - G[i] - (a->viscous * qd[i] + a->coulomb * sgn);
    }
    qdd[0] = rhs[0] / D11;
    const double det = D22 * D33 - D23 * D23;
    qdd[1] = (rhs[1] * D33 - D23 * rhs[2]) / det;
    qdd[2] = (D22 * rhs[2] - D23 * rhs[1]) / det;
}

/* refs: (n, 9) row-major X_d, Ẋ_d, Ẍ_d; outs: (n, N_OUT) row-major. Returns the number of samples run. */
long floor_run(const double* arm, const double q0[3], const double* refs, long n, long n_sub, double h, double T,
               double alpha, double kT, double Kp, double Kd, double tau_max, int bound, double* outs) {
    const Arm a = {arm[0], arm[1], arm[2], arm[3], arm[4], arm[5], arm[6], arm[7]};
    double q[3], qd[3] = {0, 0, 0}, F_prev[3] = {0, 0, 0}, Xdot_prev[3] = {0, 0, 0};
    memcpy(q, q0, sizeof(q));
    int halted = 0;
    for (long k = 0; k < n; ++k) {
        const double* ref = refs + 9 * k;
        double* o = outs + N_OUT * k;
        Trig t;
        trig(&a, q, &t);
        /* fk and J = ∂fk/∂q, fk = (c1 r, s1 r, l1 + h2) */
        const double X[3] = {t.c1 * t.r, t.s1 * t.r, a.l1 + t.h2};
        const double J[9] = {-t.s1 * t.r, -t.c1 * t.h2, -t.c1 * t.h3,
                             t.c1 * t.r, -t.s1 * t.h2, -t.s1 * t.h3,
                             0, t.r, a.l3 * t.c23};
        double Xdot[3], e[3], F[3], tau[3];
        for (int i = 0; i < 3; ++i) Xdot[i] = J[3 * i] * qd[0] + J[3 * i + 1] * qd[1] + J[3 * i + 2] * qd[2];
        for (int i = 0; i < 3; ++i) {
            e[i] = ref[i] - X[i];
            const double V = ref[6 + i] + Kd * (ref[3 + i] - Xdot[i]) + Kp * e[i];
            F[i] = alpha * V + F_prev[i] - alpha * (Xdot[i] - Xdot_prev[i]) / T;
        }
        for (int j = 0; j < 3; ++j) {
            const double u = kT * (J[j] * F[0] + J[3 + j] * F[1] + J[6 + j] * F[2]);
            tau[j] = u > tau_max ? tau_max : (u < -tau_max ? -tau_max : u);
        }
        /* the bound: μ_az = r²/D11 and the eigenvalues of P = Jp Dp⁻¹ Jpᵀ, Jp = [[−h2, −h3], [r, l3 c23]];
         * bound = 0 leaves it out (NaN in its outputs), to measure what it costs */
        const double a11 = -t.h2, a12 = -t.h3, a21 = t.r, a22 = a.l3 * t.c23;
        double rho = NAN, lam_min = NAN;
        if (bound) {
            double D11, D22, D23, D33;
            inertia(&a, &t, &D11, &D22, &D23, &D33);
            const double mu_az = t.r * t.r / D11;
            const double dp = D22 * D33 - D23 * D23;             /* Dp⁻¹ = [[D33, −D23], [−D23, D22]] / dp */
            const double P11 = (a11 * a11 * D33 - 2 * a11 * a12 * D23 + a12 * a12 * D22) / dp;
            const double P22 = (a21 * a21 * D33 - 2 * a21 * a22 * D23 + a22 * a22 * D22) / dp;
            const double P12 = (a11 * a21 * D33 - (a11 * a22 + a12 * a21) * D23 + a12 * a22 * D22) / dp;
            const double half = 0.5 * (P11 + P22), dev = sqrt(0.25 * (P11 - P22) * (P11 - P22) + P12 * P12);
            const double mu_lo = fmin(mu_az, half - dev), mu_hi = fmax(mu_az, half + dev);
            const double c = alpha * kT;
            rho = fmax(fabs(1 - c * mu_lo), fabs(1 - c * mu_hi));
            lam_min = 1 / mu_hi;
        }
        const double det = -t.r * (a11 * a22 - a12 * a21);  /* det J = −r det Jp (J = R_z(q1) · [az; Jp]) */
        const double s6 = fabs(q[0]) + fabs(q[1]) + fabs(q[2]) + fabs(qd[0]) + fabs(qd[1]) + fabs(qd[2]);
        const double nqd = sqrt(qd[0] * qd[0] + qd[1] * qd[1] + qd[2] * qd[2]);
        const double ne = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
        const int flag = !(s6 < 1e12) ? 1 : nqd > 50 ? 2 : ne > 0.5 ? 3 : fabs(det) < 1e-6 ? 4 : 0;
        memcpy(o, X, sizeof(X)); memcpy(o + 3, q, sizeof(q)); memcpy(o + 6, qd, sizeof(qd));
        memcpy(o + 9, tau, sizeof(tau)); memcpy(o + 12, F, sizeof(F));
        o[15] = rho; o[16] = rho; o[17] = lam_min; o[18] = det; o[19] = halted ? 9 : flag;
        if (halted || flag) { halted = 1; continue; }
        memcpy(F_prev, F, sizeof(F));
        memcpy(Xdot_prev, Xdot, sizeof(Xdot));
        for (long s = 0; s < n_sub; ++s) {   /* RK4 with τ held */
            double k1v[3], k2v[3], k3v[3], k4v[3], qa[3], va[3], k2q[3], k3q[3], k4q[3];
            accel(&a, q, qd, tau, k1v);
            for (int i = 0; i < 3; ++i) { qa[i] = q[i] + h / 2 * qd[i]; va[i] = qd[i] + h / 2 * k1v[i]; }
            memcpy(k2q, va, sizeof(va)); accel(&a, qa, va, tau, k2v);
            for (int i = 0; i < 3; ++i) { qa[i] = q[i] + h / 2 * k2q[i]; va[i] = qd[i] + h / 2 * k2v[i]; }
            memcpy(k3q, va, sizeof(va)); accel(&a, qa, va, tau, k3v);
            for (int i = 0; i < 3; ++i) { qa[i] = q[i] + h * k3q[i]; va[i] = qd[i] + h * k3v[i]; }
            memcpy(k4q, va, sizeof(va)); accel(&a, qa, va, tau, k4v);
            for (int i = 0; i < 3; ++i) {
                q[i] += h / 6 * (qd[i] + 2 * k2q[i] + 2 * k3q[i] + k4q[i]);
                qd[i] += h / 6 * (k1v[i] + 2 * k2v[i] + 2 * k3v[i] + k4v[i]);
            }
        }
    }
    return n;
}

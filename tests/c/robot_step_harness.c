/* Replays recorded measurements through a robot's exported tdc_step (compile with -DHEADER='"tdcsym_x.h"'
   -DN=joints -DM=task size -DPOSE=0|1 -DREDUNDANT=0|1), keeping its state (F, Xdot), printing tau.
   stdin: alpha[M] kT[N] Kp Kd T tau_max[N] (K_null k_q q0[N] if REDUNDANT), then one line per sample:
   q[N] qd[N] X_d[3] (R_d[9] column-major if POSE) Xd_d[M] Xdd_d[M]. The robot starts at rest: Xdot_prev = 0. */
#include <stdio.h>
#include <stdlib.h>
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define F(name) CAT(PREFIX, name) /* the export's name prefix (-DPREFIX=…) */
#include HEADER

#define N_PAR (M + N + 3 + N + (REDUNDANT ? 2 + N : 0))
#define N_IN (2 * N + 3 + (POSE ? 9 : 0) + 2 * M)

static int read(double* x, int k) {
    for (int i = 0; i < k; ++i)
        if (scanf("%lf", &x[i]) != 1) return 0;
    return 1;
}

int main(void) {
    double par[N_PAR], in[N_IN], F_prev[M] = {0}, Xdot_prev[M] = {0}, tau[N], F[M], Xdot[M];
    if (!read(par, N_PAR)) return 2;
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    F(tdc_step_work)(&sz_arg, &sz_res, &sz_iw, &sz_w);
    const double** arg = malloc(sizeof(double*) * (size_t)(sz_arg + 20));
    double** res = malloc(sizeof(double*) * (size_t)(sz_res + 3));
    casadi_int* iw = malloc(sizeof(casadi_int) * (size_t)(sz_iw + 1));
    double* w = malloc(sizeof(double) * (size_t)(sz_w + 1));
    const double *alpha = par, *kT = par + M, *Kp = kT + N, *Kd = Kp + 1, *T = Kd + 1, *tau_max = T + 1;
    while (read(in, N_IN)) {
        int a = 0;
        const double* p = in;
        arg[a++] = p; p += N;             /* q */
        arg[a++] = p; p += N;             /* qd */
        arg[a++] = p; p += 3;             /* X_d */
        if (POSE) { arg[a++] = p; p += 9; } /* R_d */
        arg[a++] = p; p += M;             /* Xd_d */
        arg[a++] = p;                     /* Xdd_d */
        arg[a++] = F_prev; arg[a++] = Xdot_prev; arg[a++] = alpha; arg[a++] = kT; arg[a++] = Kp;
        arg[a++] = Kd; arg[a++] = T; arg[a++] = tau_max;
        if (REDUNDANT) { arg[a++] = tau_max + N; arg[a++] = tau_max + N + 1; arg[a++] = tau_max + N + 2; }
        res[0] = tau; res[1] = F; res[2] = Xdot;
        if (F(tdc_step)(arg, res, iw, w, 0)) return 3;
        for (int i = 0; i < N; ++i) printf("%.17g%c", tau[i], i + 1 < N ? ' ' : '\n');
        for (int i = 0; i < M; ++i) { F_prev[i] = F[i]; Xdot_prev[i] = Xdot[i]; }
    }
    return 0;
}

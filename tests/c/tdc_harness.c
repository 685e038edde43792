/* Replays recorded measurements through the exported tdc_step, keeping its state, printing tau.
   stdin: alpha kT1 kT2 kT3 Kp Kd T tau_max, then one line per sample: q[3] qd[3] Xd[3] Xd_d[3] Xd_dd[3] */
#include <stdio.h>
#include <stdlib.h>
#ifndef PREFIX
#define PREFIX arm_
#endif
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define F(name) CAT(PREFIX, name) /* the export's name prefix (-DPREFIX=…) */
#include "tdcsym_arm.h"

int main(void) {
    double alpha, kT[3], Kp, Kd, T, tau_max;
    if (scanf("%lf %lf %lf %lf %lf %lf %lf %lf", &alpha, &kT[0], &kT[1], &kT[2], &Kp, &Kd, &T, &tau_max) != 8)
        return 2;
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    F(tdc_step_work)(&sz_arg, &sz_res, &sz_iw, &sz_w);
    const double **arg = malloc(sizeof(double *) * (sz_arg > 13 ? sz_arg : 13));
    double **res = malloc(sizeof(double *) * (sz_res > 3 ? sz_res : 3));
    casadi_int *iw = malloc(sizeof(casadi_int) * (sz_iw + 1));
    double *w = malloc(sizeof(double) * (sz_w + 1));
    double in[15], F_prev[3] = {0, 0, 0}, Xdot_prev[3] = {0, 0, 0}, tau[3], F[3], Xdot[3];
    int first = 1;
    while (1) {
        for (int i = 0; i < 15; ++i)
            if (scanf("%lf", &in[i]) != 1) return 0;
        const double *a[13] = {in, in + 3, in + 6, in + 9, in + 12, F_prev, Xdot_prev, &alpha, kT, &Kp, &Kd, &T,
                               &tau_max};
        for (int i = 0; i < 13; ++i) arg[i] = a[i];
        res[0] = tau; res[1] = F; res[2] = Xdot;
        if (first) { /* Xdot_prev := J q̇ at the first sample, so that Ẍ(−T) = 0 */
            F(tdc_step)(arg, res, iw, w, 0);
            for (int i = 0; i < 3; ++i) Xdot_prev[i] = Xdot[i];
            first = 0;
        }
        F(tdc_step)(arg, res, iw, w, 0);
        printf("%.17g %.17g %.17g\n", tau[0], tau[1], tau[2]);
        for (int i = 0; i < 3; ++i) { F_prev[i] = F[i]; Xdot_prev[i] = Xdot[i]; }
    }
}

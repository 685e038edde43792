/* The floor: D, C, G of the exported code called from C in a tight loop (no Python). Prints ns/call. */
#include <stdio.h>
#include <time.h>
#include "tdcsym_arm.h"

static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }

int main(void) {
    double q[3] = {0.7, 0.7, -1.5}, qd[3] = {0.3, -0.2, 0.5}, Dm[9], Cv[3], Gv[3], w[4096];
    casadi_int iw[64];
    const int n = 2000000;
    double sink = 0;
    const double *aD[1] = {q}; double *rD[1] = {Dm};
    const double *aC[2] = {q, qd}; double *rC[1] = {Cv};
    const double *aG[1] = {q}; double *rG[1] = {Gv};
    double t0 = now();
    for (int i = 0; i < n; ++i) { q[0] += 1e-9; D(aD, rD, iw, w, 0); sink += Dm[0]; }
    double t1 = now();
    for (int i = 0; i < n; ++i) { q[0] += 1e-9; C(aC, rC, iw, w, 0); sink += Cv[0]; }
    double t2 = now();
    for (int i = 0; i < n; ++i) { q[0] += 1e-9; G(aG, rG, iw, w, 0); sink += Gv[0]; }
    double t3 = now();
    printf("%.1f %.1f %.1f %g\n", (t1 - t0) / n * 1e9, (t2 - t1) / n * 1e9, (t3 - t2) / n * 1e9, sink);
    return 0;
}

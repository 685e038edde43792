/* A compiled CasADi function called from a plain C loop (dlopen): argv shared object, function name, n, calls per
 * round. Its first inputs get q, q̇, τ (n each, changed every call), every output a buffer, the work arrays the
 * sizes its _work reports. Prints the ns per call (best of 7 rounds). */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef long long casadi_int;
typedef int (*fn_t)(const double**, double**, casadi_int*, double*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
int main(int argc, char** argv) {
  void* h = dlopen(argv[1], RTLD_NOW);
  if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
  char name[256]; snprintf(name, sizeof name, "%s_work", argv[2]);
  fn_t f = (fn_t)dlsym(h, argv[2]); work_t work = (work_t)dlsym(h, name);
  int n = atoi(argv[3]); long reps = atol(argv[4]);
  casadi_int sa, sr, si, sw; work(&sa, &sr, &si, &sw);
  const double** arg = calloc(sa + 3, sizeof(double*)); double** res = calloc(sr + 8, sizeof(double*));
  casadi_int* iw = calloc(si + 1, sizeof(casadi_int)); double* w = calloc(sw + 1, sizeof(double));
  typedef casadi_int (*count_t)(void);
  snprintf(name, sizeof name, "%s_n_out", argv[2]);
  casadi_int n_out = ((count_t)dlsym(h, name))();
  static double q[256], qd[256], tau[256], out[8][1 << 14]; double sink = 0, best = 1e30;
  arg[0] = q; arg[1] = qd; arg[2] = tau;
  for (casadi_int i = 0; i < n_out && i < 8; ++i) res[i] = out[i];
  for (int round = 0; round < 7; ++round) {
    struct timespec t0, t1; clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < reps; ++k) {
      for (int i = 0; i < n; ++i) { q[i] = 0.1 * i + 1e-6 * k; qd[i] = 0.2 - 0.05 * i; tau[i] = 0.3; }
      f(arg, res, iw, w, 0); sink += out[0][0];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / reps;
    if (ns < best) best = ns;
  }
  printf("%.1f %g\n", best, sink);
  return 0;
}

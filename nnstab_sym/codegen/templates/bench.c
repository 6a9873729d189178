/* The C side of `nnstab bench` (compiled against generated/; not shipped). */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include "nnstab.h"
#include "nnstab_scenario.h"
#include "nnstab_step_smooth.h"
#include "nnstab_step_exponential.h"

static double now(void) { struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts); return ts.tv_sec + 1e-9 * ts.tv_nsec; }
#define N 4096
#define REPEATS 31 /* of the step and controller loops (short: on a loaded machine a short run is likelier undisturbed) */
#define SCENARIO_EVERY 4 /* the 30 s scenario on every 4th repeat: 8 runs */
static double a[N], b[N];
volatile double sink;

static double op_ns(int op, long reps) {
  long r; int i; double t0, s = 0;
  for (i = 0; i < N; ++i) { a[i] = 0.5 + 1e-4 * i; b[i] = 1.0 + 1e-5 * i; }
  t0 = now();
  for (r = 0; r < reps; ++r) {
    switch (op) {
      case 0: for (i = 0; i < N; ++i) a[i] = a[i] + b[i] * 1e-9; break;           /* add (+ mul) */
      case 1: for (i = 0; i < N; ++i) a[i] = a[i] * b[i]; break;                  /* mul */
      case 2: for (i = 0; i < N; ++i) a[i] = b[i] / a[i]; break;                  /* div */
      case 3: for (i = 0; i < N; ++i) a[i] = exp(-a[i]); break;                   /* exp */
      case 4: for (i = 0; i < N; ++i) a[i] = sin(a[i]) + cos(b[i]); break;        /* sin + cos */
      case 5: for (i = 0; i < N; ++i) a[i] = sqrt(a[i] + b[i]); break;            /* sqrt (+ add) */
    }
    s += a[r % N];
  }
  sink = s;
  return (now() - t0) / ((double)reps * N) * 1e9;
}

int main(void) {
  static double traj[(SCENARIO_STEPS / SCENARIO_LOG_EVERY + 1) * NNSTAB_NX];
  static double w[100000];
  double x[NNSTAB_NX], y[NNSTAB_NX], t0, dtime, tstep = 1e30, traw = 1e30, tctl = 1e30, tsim = 1e30, tau[2], xr,
         W[NNSTAB_NW], V[NNSTAB_NV], pc[NNSTAB_NPC], tk, dt = 1e-3;
  const double *arg[4];
  double *res[1];
  casadi_int iw[16], sz_arg, sz_res, sz_iw, sz_w;
  int (*raw)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int) =
      SCENARIO_LAW == NNSTAB_SMOOTH ? nnstab_step_smooth : nnstab_step_exponential;
  long k, n = 1000;
  int i, rep;
  (SCENARIO_LAW == NNSTAB_SMOOTH ? nnstab_step_smooth_work : nnstab_step_exponential_work)(&sz_arg, &sz_res, &sz_iw,
                                                                                            &sz_w);
  if (sz_arg > 4 || sz_res > 1 || sz_iw > 16 || sz_w > 100000) return 1;
  for (i = 0; i < NNSTAB_NPC; ++i) pc[i] = 1.0;
  for (rep = 0; rep < REPEATS; ++rep) {  /* the best of REPEATS runs: timer noise only ever adds */
    memcpy(x, scenario_x0, sizeof x);
    t0 = now();
    for (k = 0; k < n; ++k) {  /* CasADi's generated function itself, no checks */
      tk = 1e-3 * k; arg[0] = x; arg[1] = &tk; arg[2] = &dt; arg[3] = scenario_p; res[0] = y;
      raw(arg, res, iw, w, 0);
      memcpy(x, y, sizeof x);
    }
    dtime = (now() - t0) / n * 1e6;
    if (dtime < traw) traw = dtime;
    memcpy(x, scenario_x0, sizeof x);
    t0 = now();
    for (k = 0; k < n; ++k) { nnstab_step(SCENARIO_LAW, x, 1e-3 * k, 1e-3, scenario_p, y); memcpy(x, y, sizeof x); }
    dtime = (now() - t0) / n * 1e6;
    if (dtime < tstep) tstep = dtime;
    t0 = now();
    for (k = 0; k < n; ++k)
      nnstab_control(SCENARIO_LAW, x, x + 3, 1e-3 * k, x[5], x + 6, x + 6 + NNSTAB_NW, 1e-3, pc, tau, &xr, W, V);
    dtime = (now() - t0) / n * 1e6;
    if (dtime < tctl) tctl = dtime;
    if (rep % SCENARIO_EVERY == 0) {
      t0 = now();
      nnstab_simulate(SCENARIO_LAW, scenario_x0, 0.0, SCENARIO_DT, scenario_p, SCENARIO_STEPS, SCENARIO_LOG_EVERY,
                      traj);
      dtime = now() - t0;
      if (dtime < tsim) tsim = dtime;
    }
  }
  printf("{\"step_us\": %.6g, \"raw_step_us\": %.6g, \"control_us\": %.6g, \"scenario_s\": %.6g, \"ops_ns\": [%.4g, %.4g, %.4g, %.4g, %.4g, %.4g], \"sink\": %g}\n",
         tstep, traw, tctl, tsim, op_ns(0, 4000), op_ns(1, 4000), op_ns(2, 4000), op_ns(3, 1000), op_ns(4, 1000),
         op_ns(5, 2000), traj[1] + tau[0] + y[0]);
  return 0;
}

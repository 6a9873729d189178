@{about}
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
@{preamble}
@{core}
/* max that keeps a NaN once seen, as NumPy's max does */
static double nan_max(double m, double v)
{
  return (v > m || v != v) ? v : m;
}

/* the loop's outputs o (NO rows of nl lanes) at state x and time t, and each lane's finiteness of x and o (the
 * metrics' observe reads them at every logged row) */
static void outputs_at(int nl, const double *x, const double *pb, double t, double *o, double *fin)
{
  if (nl == NNSTAB_LANES) outputs_lanes(x, t, pb, nl, (double (*)[NNSTAB_LANES])o);
  else outputs_one(x, t, pb, nl, (double (*)[1])o);
  finite_lanes(nl, x, o, fin);
}

@{metrics}

static void run_lanes(int nl, long r0, const double *x0, const double *p, long ld, double dt, long n_logs,
                      long log_every, @{metric_params}, double *metrics, double *x_final)
{
  double xa[NX * NNSTAB_LANES], xb[NX * NNSTAB_LANES], pb[NP * NNSTAB_LANES];
  double *cur = xa, *nxt = xb, *tmp;
  const double dlog = dt * (double)log_every;
  lane_acc acc[NNSTAB_LANES];
  long i, k;
  int l, j;
  for (j = 0; j < NX; ++j) for (l = 0; l < nl; ++l) cur[j * nl + l] = x0[j * ld + r0 + l];
  for (j = 0; j < NP; ++j) for (l = 0; l < nl; ++l) pb[j * nl + l] = p[j * ld + r0 + l];
  for (l = 0; l < nl; ++l) acc_start(&acc[l]);
  observe(nl, cur, pb, 0.0, @{metric_args}, acc);
  for (i = 0; i < n_logs; ++i) {
    /* the times `nnstab simulate` steps and logs at: (dt * log_every) * i + dt * k */
    const double tl = dlog * (double)i;
    for (k = 0; k < log_every; ++k) {
      const double t = tl + dt * (double)k;
      if (nl == NNSTAB_LANES) step_lanes(cur, t, dt, pb, nl, (double (*)[NNSTAB_LANES])nxt);
      else step_one(cur, t, dt, pb, nl, (double (*)[1])nxt);
      tmp = cur; cur = nxt; nxt = tmp;
    }
    observe(nl, cur, pb, tl + dlog, @{metric_args}, acc);
  }
  for (l = 0; l < nl; ++l) {
    acc_metrics(&acc[l], cur, nl, l, metrics + r0 + l, ld);
    if (x_final) for (j = 0; j < NX; ++j) x_final[j * ld + r0 + l] = cur[j * nl + l];
  }
}

/* One RK4 step for n robots at one time t (entry j of robot r at a[j * ld + r]); x_next must not overlap x. */
int @{fn_step}(long n, const double *x, double t, double dt, const double *p, long ld, double *x_next)
{
  return step_many(n, x, t, dt, p, ld, x_next);
}

/* n_logs * log_every RK4 steps for n robots from t = 0: the metrics per robot (rows of ld) and the final
 * states (x_final, may be NULL); @{metric_doc}. */
int @{fn_simulate}(long n, const double *x0, const double *p, long ld, double dt, long n_logs, long log_every,
                   @{metric_params}, double *metrics, double *x_final)
{
  const long nb = n / NNSTAB_LANES;
  long b, r;
  if (n < 0 || ld < n || n_logs < 0 || log_every < 1 || !x0 || !p || !metrics) return 3;
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic)
#endif
  for (b = 0; b < nb; ++b)
    run_lanes(NNSTAB_LANES, b * NNSTAB_LANES, x0, p, ld, dt, n_logs, log_every, @{metric_args}, metrics, x_final);
  for (r = nb * NNSTAB_LANES; r < n; ++r)
    run_lanes(1, r, x0, p, ld, dt, n_logs, log_every, @{metric_args}, metrics, x_final);
  return 0;
}

/* One robot's run as @{fn_simulate} steps it (equal to its lane bit for bit), logged: the state
 * (n_logs + 1 rows of NX) and the outputs (n_logs + 1 rows of NO) at t = 0, log_every * dt, ... */
int @{fn_trajectory}(const double *x0, const double *p, double dt, long n_logs, long log_every, double *x_log,
                     double *o_log)
{
  return run_logged(x0, p, dt, n_logs, log_every, x_log, o_log);
}

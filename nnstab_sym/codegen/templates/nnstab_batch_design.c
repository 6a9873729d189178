/* The batched kernel of a design's loop (law @{law}, platform @{platform}, N_h = @{n_hidden}, its reference).
 * Generated on demand by nnstab_sym.codegen.batched_design from the SX instruction lists of the
 * design's RK4 step and of its loop's outputs (built under generated/build/, not committed); do not
 * edit.  The lane functions are those of nnstab_batch.h's kernels; the per-run metrics are the
 * tracking metrics of nnstab_sym.simulation.integrate.tracking_metrics, at the logged rows. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
@{lanes}
@{core}
#define NTAU @{n_tau}
#define NM @{nm}

/* max that keeps a NaN once seen, as NumPy's max does */
static double nan_max(double m, double v)
{
  return (v > m || v != v) ? v : m;
}

typedef struct {
  double sum2, pos_max, e3_max, out, within_from, tau, z, ep, finite;
  long n_after;
} lane_acc;

/* one logged row at time t: the position error |(e1, e2)| after the transient (RMS, max), max |e3| after
 * it, the time from which the position error stays below the band, max |tau_i|, max |Z|, finiteness */
static void observe(int nl, const double *x, const double *pb, double t, double transient, double band,
                    lane_acc *acc)
{
  double o[NO * NNSTAB_LANES], fin[NNSTAB_LANES];
  int l, j;
  if (nl == NNSTAB_LANES) outputs_lanes(x, t, pb, nl, (double (*)[NNSTAB_LANES])o);
  else outputs_one(x, t, pb, nl, (double (*)[1])o);
  finite_lanes(nl, x, o, fin);
  for (l = 0; l < nl; ++l) {
    lane_acc *a = &acc[l];
    const double e0 = o[(@{row_ep} + 0) * nl + l], e1 = o[(@{row_ep} + 1) * nl + l], e2 = o[(@{row_ep} + 2) * nl + l];
    const double pos = hypot(e0, e1);
    if (fin[l] == 0.0) a->finite = 0.0;
    if (t >= transient) {
      a->sum2 += pos * pos;
      a->n_after += 1;
      a->pos_max = nan_max(a->pos_max, pos);
      a->e3_max = nan_max(a->e3_max, fabs(e2));
    }
    if (pos >= band) a->out = 1.0;  /* a NaN error is not >= band: numpy's err >= band neither */
    else if (a->out != 0.0) { a->within_from = t; a->out = 0.0; }
    for (j = 0; j < NTAU; ++j) a->tau = nan_max(a->tau, fabs(o[(@{row_tau} + j) * nl + l]));
    a->z = nan_max(a->z, o[@{row_z} * nl + l]);
    a->ep = sqrt(e0 * e0 + e1 * e1 + e2 * e2);
  }
}

static void run_lanes(int nl, long r0, const double *x0, const double *p, long ld, double dt, long n_logs,
                      long log_every, double transient, double band, double *metrics, double *x_final)
{
  double xa[NX * NNSTAB_LANES], xb[NX * NNSTAB_LANES], pb[NP * NNSTAB_LANES];
  double *cur = xa, *nxt = xb, *tmp;
  const double dlog = dt * (double)log_every;
  lane_acc acc[NNSTAB_LANES];
  long i, k;
  int l, j;
  for (j = 0; j < NX; ++j) for (l = 0; l < nl; ++l) cur[j * nl + l] = x0[j * ld + r0 + l];
  for (j = 0; j < NP; ++j) for (l = 0; l < nl; ++l) pb[j * nl + l] = p[j * ld + r0 + l];
  for (l = 0; l < nl; ++l) {
    acc[l].sum2 = 0.0; acc[l].pos_max = -INFINITY; acc[l].e3_max = -INFINITY; acc[l].out = 0.0;
    acc[l].within_from = 0.0; acc[l].tau = -INFINITY; acc[l].z = -INFINITY; acc[l].ep = NAN; acc[l].finite = 1.0;
    acc[l].n_after = 0;
  }
  observe(nl, cur, pb, 0.0, transient, band, acc);
  for (i = 0; i < n_logs; ++i) {
    /* the times `nnstab simulate` steps and logs at: (dt * log_every) * i + dt * k */
    const double tl = dlog * (double)i;
    for (k = 0; k < log_every; ++k) {
      const double t = tl + dt * (double)k;
      if (nl == NNSTAB_LANES) step_lanes(cur, t, dt, pb, nl, (double (*)[NNSTAB_LANES])nxt);
      else step_one(cur, t, dt, pb, nl, (double (*)[1])nxt);
      tmp = cur; cur = nxt; nxt = tmp;
    }
    observe(nl, cur, pb, tl + dlog, transient, band, acc);
  }
  for (l = 0; l < nl; ++l) {
    const lane_acc *a = &acc[l];
    double *m = metrics + r0 + l;
    const int any = a->n_after > 0;
    m[0 * ld] = any ? sqrt(a->sum2 / (double)a->n_after) : NAN;
    m[1 * ld] = any ? a->pos_max : NAN;
    m[2 * ld] = any ? a->e3_max : NAN;
    m[3 * ld] = a->out != 0.0 ? NAN : a->within_from;
    m[4 * ld] = a->ep;
    m[5 * ld] = a->tau;
    m[6 * ld] = a->z;
    m[7 * ld] = a->finite;
    if (x_final) for (j = 0; j < NX; ++j) x_final[j * ld + r0 + l] = cur[j * nl + l];
  }
}

/* One RK4 step for n robots at one time t (entry j of robot r at a[j * ld + r]); x_next must not overlap x. */
int nnstab_batchd_step(long n, const double *x, double t, double dt, const double *p, long ld, double *x_next)
{
  return step_many(n, x, t, dt, p, ld, x_next);
}

/* n_logs * log_every RK4 steps for n robots from t = 0: the NM metrics per robot (rows of ld) and the
 * final states (x_final, may be NULL); transient (s) and band (m) as the design's [task]. */
int nnstab_batchd_simulate(long n, const double *x0, const double *p, long ld, double dt, long n_logs,
                           long log_every, double transient, double band, double *metrics, double *x_final)
{
  const long nb = n / NNSTAB_LANES;
  long b, r;
  if (n < 0 || ld < n || n_logs < 0 || log_every < 1 || !x0 || !p || !metrics) return 3;
  for (b = 0; b < nb; ++b) run_lanes(NNSTAB_LANES, b * NNSTAB_LANES, x0, p, ld, dt, n_logs, log_every, transient,
                                     band, metrics, x_final);
  for (r = nb * NNSTAB_LANES; r < n; ++r) run_lanes(1, r, x0, p, ld, dt, n_logs, log_every, transient, band,
                                                    metrics, x_final);
  return 0;
}

/* One robot's run as nnstab_batchd_simulate steps it (equal to its lane bit for bit), logged: the state
 * (n_logs + 1 rows of NX) and the outputs (n_logs + 1 rows of NO) at t = 0, log_every * dt, ... */
int nnstab_batchd_trajectory(const double *x0, const double *p, double dt, long n_logs, long log_every,
                             double *x_log, double *o_log)
{
  return run_logged(x0, p, dt, n_logs, log_every, x_log, o_log);
}

/* the tracking metrics of nnstab_sym.simulation.integrate.tracking_metrics, at the logged rows: the RMS and max of
 * the position error |(e1, e2)| after the transient, max |e3| after it, the time from which the position error
 * stays below the band, the final |e_p|, max |tau_i|, max |Z|, finiteness */
#define NTAU @{n_tau}

typedef struct {
  double sum2, pos_max, e3_max, out, within_from, tau, z, ep, finite;
  long n_after;
} lane_acc;

static void acc_start(lane_acc *a)
{
  a->sum2 = 0.0; a->pos_max = -INFINITY; a->e3_max = -INFINITY; a->out = 0.0; a->within_from = 0.0;
  a->tau = -INFINITY; a->z = -INFINITY; a->ep = NAN; a->finite = 1.0; a->n_after = 0;
}

static void observe(int nl, const double *x, const double *pb, double t, double transient, double band,
                    lane_acc *acc)
{
  double o[NO * NNSTAB_LANES], fin[NNSTAB_LANES];
  int l, j;
  outputs_at(nl, x, pb, t, o, fin);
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

/* lane l's metrics, from its accumulator (its final state is not needed), into m[i * ld] */
static void acc_metrics(const lane_acc *a, const double *cur, int nl, int l, double *m, long ld)
{
  const int any = a->n_after > 0;
  (void)cur; (void)nl; (void)l;
  m[0 * ld] = any ? sqrt(a->sum2 / (double)a->n_after) : NAN;
  m[1 * ld] = any ? a->pos_max : NAN;
  m[2 * ld] = any ? a->e3_max : NAN;
  m[3 * ld] = a->out != 0.0 ? NAN : a->within_from;
  m[4 * ld] = a->ep;
  m[5 * ld] = a->tau;
  m[6 * ld] = a->z;
  m[7 * ld] = a->finite;
}

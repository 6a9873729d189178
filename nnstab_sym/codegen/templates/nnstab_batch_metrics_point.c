/* the point-stabilization metrics of nnstab_sym.simulation.integrate.metrics, at the logged rows (the order of
 * nnstab_batch.h's list): final |e_p|, the time it first enters and the time from which it stays in the eps ball,
 * the final |(x, y)| and |theta|, max |tau_i|, max |Z|, the RMS of |e_c|, the switches of g, finiteness */
typedef struct {
  double ep, enter, stay_from, tau, z, ec2, switches, finite, inside, g;
  long rows;
} lane_acc;

static void acc_start(lane_acc *a)
{
  a->enter = NAN; a->stay_from = NAN; a->tau = -INFINITY; a->z = -INFINITY; a->ec2 = 0.0; a->switches = 0.0;
  a->finite = 1.0; a->inside = 0.0; a->g = 0.0; a->ep = NAN; a->rows = 0;
}

static void observe(int nl, const double *x, const double *pb, double t, double eps, lane_acc *acc)
{
  double o[NO * NNSTAB_LANES], fin[NNSTAB_LANES];
  int l;
  outputs_at(nl, x, pb, t, o, fin);
  for (l = 0; l < nl; ++l) {
    lane_acc *a = &acc[l];
    const double e0 = o[(@{row_ep} + 0) * nl + l], e1 = o[(@{row_ep} + 1) * nl + l], e2 = o[(@{row_ep} + 2) * nl + l];
    const double c0 = o[(@{row_ec} + 0) * nl + l], c1 = o[(@{row_ec} + 1) * nl + l];
    const double ep = sqrt(e0 * e0 + e1 * e1 + e2 * e2), ec = sqrt(c0 * c0 + c1 * c1);
    const double g = o[@{row_g} * nl + l] != 0.0 ? 1.0 : 0.0;
    const int inside = eps > 0 && ep < eps;
    if (fin[l] == 0.0) a->finite = 0.0;
    if (inside && a->enter != a->enter) a->enter = t;
    if (inside && (a->rows == 0 || !a->inside)) a->stay_from = t;
    if (a->rows > 0 && g != a->g) a->switches += 1.0;
    a->inside = inside;
    a->g = g;
    a->ep = ep;
    a->tau = nan_max(nan_max(a->tau, fabs(o[@{row_tau} * nl + l])), fabs(o[(@{row_tau} + 1) * nl + l]));
    a->z = nan_max(a->z, o[@{row_z} * nl + l]);
    a->ec2 += ec * ec;
    a->rows += 1;
  }
}

/* lane l's metrics, from its accumulator and its final state cur, into m[i * ld] */
static void acc_metrics(const lane_acc *a, const double *cur, int nl, int l, double *m, long ld)
{
  m[0 * ld] = a->ep;
  m[1 * ld] = a->enter;
  m[2 * ld] = a->inside ? a->stay_from : NAN;
  m[3 * ld] = hypot(cur[0 * nl + l], cur[1 * nl + l]);
  m[4 * ld] = fabs(cur[2 * nl + l]);
  m[5 * ld] = a->tau;
  m[6 * ld] = a->z;
  m[7 * ld] = sqrt(a->ec2 / (double)a->rows);
  m[8 * ld] = a->switches;
  m[9 * ld] = a->finite;
}

#ifdef __FAST_MATH__
#error "nnstab_batch: build without -ffast-math (its lanes follow IEEE operations in program order and its finite metric needs IEEE NaN/inf)"
#endif
#ifdef __clang__
#pragma STDC FP_CONTRACT OFF
#endif

/* helpers a law's program may not use: no unused-function warning (clang warns for static inline); always
 * inlined, as the lane loop vectorises only with its calls inlined (GCC's own heuristics stopped inlining
 * nn_sincos_fast into a 4-lane body, which then ran 3.7 times slower, and they depend on the body's size) */
#ifdef __GNUC__
#define NN_INLINE static inline __attribute__((unused, always_inline))
#else
#define NN_INLINE static inline
#endif

#define NX @{nx}
#define NP @{n_p}
#define NO @{n_o}
#define LOOP for (l = 0; l < NL; ++l)

NN_INLINE uint64_t nn_bits(double d)
{
  uint64_t u;
  memcpy(&u, &d, sizeof u);
  return u;
}

NN_INLINE double nn_double(uint64_t u)
{
  double d;
  memcpy(&d, &u, sizeof d);
  return d;
}

/* Selects by masking bits, not by conditionals: a conditional in the lane loop lets the compiler
 * duplicate the code after it for each outcome (jump threading), which the if-converted loop then
 * computes under masks.  A comparison's value is taken as a double (1.0 or 0.0), not an int: an int
 * widened to 64 bits stops the vectoriser of SSE2/AVX2 targets. */
NN_INLINE uint64_t nn_mask(double c01)
{
  return (uint64_t)0 - ((nn_bits(c01) >> 61) & 1); /* 1.0 = 0x3ff0...: bit 61 set; 0.0: clear */
}

NN_INLINE double nn_ifm(uint64_t m, double a, double b)
{
  return nn_double((nn_bits(a) & m) | (nn_bits(b) & ~m));
}

/* c01 ? a : b for c01 = 1.0 or 0.0 */
NN_INLINE double nn_if(double c01, double a, double b)
{
  return nn_ifm(nn_mask(c01), a, b);
}

/* c ? b : 0: b's bits masked, so -0.0, inf and NaN pass exactly as the conditional passes them */
NN_INLINE double nn_select(double c, double b)
{
  return nn_double(nn_bits(b) & nn_mask((double)(c != 0.0)));
}

/* fmin, fmax as selects (C99's: a NaN operand gives the other one) */
NN_INLINE double nn_fmax(double a, double b)
{
  return nn_if((double)(a > b) + (double)(b != b), a, b);
}

NN_INLINE double nn_fmin(double a, double b)
{
  return nn_if((double)(a < b) + (double)(b != b), a, b);
}

/* the base of a^(m/4) by sqrt: -0 -> +0 and -inf -> +inf, where pow's results are those of +0, +inf */
NN_INLINE double nn_pow_base(double a)
{
  return nn_if((double)(a == -INFINITY), INFINITY, a + 0.0);
}

/* ---- exp, tanh, sin, cos: the kernel's own, in plain C without branches (the compiler vectorises
 * them inside the lane loop), within ~2 ulp of glibc's; each lane's result is therefore within
 * ~1e-15 of nnstab_step_@{law}'s, not bit for bit.  They are IEEE operations in program order (no
 * contraction: -ffp-contract=off, the default of -std=c99 with gcc), so a lane gives the same bits
 * vectorised or not, whatever the vector width.  exp: Cody-Waite reduction x = n ln2 + r, |r| <= ln2/2, e^r - 1 =
 * r + r^2 Q(r) with Q of degree 10 (Chebyshev fit, error 1.4e-18), scaled by 2^n in two factors
 * (so that subnormal results round once and overflow gives inf); tanh from the same e^r - 1;
 * sin, cos: fdlibm's reduction by pi/2 in two rounds (good to 118 bits for |x| <= NN_TRIG_MAX) and
 * its kernels with the tail (musl's __sin, __cos). */
#define NN_SHIFT 6755399441055744.0 /* 1.5 * 2^52: (x + NN_SHIFT) - NN_SHIFT rounds x to an integer */
#define NN_INVLN2 1.4426950408889634
#define NN_LN2HI 6.93147180369123816490e-01 /* 0x3fe62e42fee00000: n * NN_LN2HI is exact */
#define NN_LN2LO 1.90821492927058770002e-10
#define NN_E0 0.5
#define NN_E1 0.1666666666666667
#define NN_E2 0.04166666666666667
#define NN_E3 0.008333333333326141
#define NN_E4 0.0013888888888883752
#define NN_E5 0.00019841269874800493
#define NN_E6 2.4801587325533363e-05
#define NN_E7 2.7557255425746435e-06
#define NN_E8 2.7557273661348637e-07
#define NN_E9 2.5105206373957107e-08
#define NN_E10 2.0914679376584005e-09

/* e^r - 1 for |r| <= ln2/2 */
NN_INLINE double nn_expm1_reduced(double r)
{
  double q = NN_E10;
  q = q * r + NN_E9;
  q = q * r + NN_E8;
  q = q * r + NN_E7;
  q = q * r + NN_E6;
  q = q * r + NN_E5;
  q = q * r + NN_E4;
  q = q * r + NN_E3;
  q = q * r + NN_E2;
  q = q * r + NN_E1;
  q = q * r + NN_E0;
  return r + r * r * q;
}

NN_INLINE double nn_exp(double x)
{
  /* beyond [-746, 710] the result is 0 or inf; a NaN passes both comparisons */
  const double xc = nn_if((double)(x < -746.0), -746.0, nn_if((double)(x > 710.0), 710.0, x));
  const double kd = xc * NN_INVLN2 + NN_SHIFT, n = kd - NN_SHIFT;
  const double r = (xc - n * NN_LN2HI) - n * NN_LN2LO;
  /* k = n + 2048 in [972, 3072]; 2^n = 2^floor(n/2) * 2^ceil(n/2), both normal */
  const uint64_t k = nn_bits(kd) - nn_bits(NN_SHIFT) + 2048, h = k >> 1;
  return (1.0 + nn_expm1_reduced(r)) * nn_double((h - 1) << 52) * nn_double((k - h - 1) << 52);
}

NN_INLINE double nn_tanh(double x)
{
  /* tanh |x| = e / (e + 2), e = e^(2|x|) - 1; tanh(20) rounds to 1, so 2|x| is capped at 40 (n <= 58) */
  const double y2 = 2.0 * fabs(x), y = nn_if((double)(y2 > 40.0), 40.0, y2);
  const double kd = y * NN_INVLN2 + NN_SHIFT, n = kd - NN_SHIFT;
  const double r = (y - n * NN_LN2HI) - n * NN_LN2LO;
  const double s = nn_double((nn_bits(kd) - nn_bits(NN_SHIFT) + 1023) << 52);
  const double e = s * nn_expm1_reduced(r) + (s - 1.0);
  const uint64_t sign = (uint64_t)1 << 63;
  return nn_double((nn_bits(e / (e + 2.0)) & ~sign) | (nn_bits(x) & sign));
}

#define NN_TRIG_MAX 1647099.0 /* < 2^20 pi/2: the reduction's products n * NN_PIO2_1, n * NN_PIO2_2 are exact */
#define NN_INVPIO2 6.36619772367581382433e-01
#define NN_PIO2_1 1.57079632673412561417e+00  /* 0x3ff921fb54400000 */
#define NN_PIO2_2 6.07710050630396597660e-11  /* 0x3dd0b4611a600000 */
#define NN_PIO2_2T 2.02226624879595063154e-21 /* pi/2 - NN_PIO2_1 - NN_PIO2_2, to 1e-37 */
#define NN_S1 -1.66666666666666324348e-01
#define NN_S2 8.33333333332248946124e-03
#define NN_S3 -1.98412698298579493134e-04
#define NN_S4 2.75573137070700676789e-06
#define NN_S5 -2.50507602534068634195e-08
#define NN_S6 1.58969099521155010221e-10
#define NN_C1 4.16666666666666019037e-02
#define NN_C2 -1.38888888888741095749e-03
#define NN_C3 2.48015872894767294178e-05
#define NN_C4 -2.75573143513906633035e-07
#define NN_C5 2.08757232129817482790e-09
#define NN_C6 -1.13596475577881948265e-11

/* sin or cos of x (odd = 0: sin, 1: cos) for |x| <= NN_TRIG_MAX (inf and NaN give NaN) */
NN_INLINE double nn_sincos_fast(double x, uint64_t odd)
{
  const double kd = x * NN_INVPIO2 + NN_SHIFT, fn = kd - NN_SHIFT;
  const uint64_t q = nn_bits(kd) + odd; /* the quadrant, + 1 for cos */
  const double t = x - fn * NN_PIO2_1, w1 = fn * NN_PIO2_2, r = t - w1;
  const double w = fn * NN_PIO2_2T - ((t - r) - w1);
  const double y0 = r - w, y1 = (r - y0) - w; /* x - fn pi/2 = y0 + y1 */
  const double z = y0 * y0, zz = z * z, v = z * y0;
  const double rs = NN_S2 + z * (NN_S3 + z * NN_S4) + z * zz * (NN_S5 + z * NN_S6);
  const double sn = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * NN_S1);
  const double rc = z * (NN_C1 + z * (NN_C2 + z * NN_C3)) + zz * zz * (NN_C4 + z * (NN_C5 + z * NN_C6));
  const double hz = 0.5 * z, c1 = 1.0 - hz;
  const double cs = c1 + (((1.0 - c1) - hz) + (z * rc - y0 * y1));
  return nn_double(nn_bits(nn_ifm((uint64_t)0 - (q & 1), cs, sn)) ^ ((q & 2) << 62)); /* q & 2: the sign */
}

/* 1.0 for a finite |x| > NN_TRIG_MAX (the block is redone with the exact body), else 0.0 */
NN_INLINE double nn_trig_big(double x)
{
  return (double)(fabs(x) > NN_TRIG_MAX) * (double)(fabs(x) <= DBL_MAX);
}

NN_INLINE double nn_sin(double x)
{
  return nn_trig_big(x) != 0.0 ? sin(x) : nn_sincos_fast(x, 0);
}

NN_INLINE double nn_cos(double x)
{
  return nn_trig_big(x) != 0.0 ? cos(x) : nn_sincos_fast(x, 1);
}

/* Each function reads input entry j of lane l at in[j * ld + l] (s1, s2: scalars for every lane)
 * and writes output row j of lane l at o[j][l] (rows of NL: the compiler sees that rows do not
 * overlap, which it cannot for a runtime stride).  The block functions return nonzero when a lane
 * had a finite sin/cos argument beyond NN_TRIG_MAX (the block is then redone lane by lane by the
 * exact functions, which call libm there); the exact ones return 0. */
#define NL NNSTAB_LANES
#define NN_SIN(x) nn_sincos_fast(x, 0)
#define NN_COS(x) nn_sincos_fast(x, 1)
static int step_block(const double *restrict x, double s1, double s2, const double *restrict p, long ld,
                      double (*restrict o)[NL])
{
  (void)s1; (void)s2;
@{step_block}
}

static int outputs_block(const double *restrict x, double s1, const double *restrict p, long ld,
                         double (*restrict o)[NL])
{
  (void)s1;
@{out_block}
}
#undef NN_SIN
#undef NN_COS
#undef NL

#define NL 1
#define NN_SIN(x) nn_sin(x)
#define NN_COS(x) nn_cos(x)
static int step_one(const double *restrict x, double s1, double s2, const double *restrict p, long ld,
                    double (*restrict o)[NL])
{
  (void)s1; (void)s2;
@{step_one}
}

static int outputs_one(const double *restrict x, double s1, const double *restrict p, long ld,
                       double (*restrict o)[NL])
{
  (void)s1;
@{out_one}
}
#undef NN_SIN
#undef NN_COS
#undef NL

/* NNSTAB_LANES robots: the vectorised block, or lane by lane when it asks */
static void step_lanes(const double *restrict x, double t, double dt, const double *restrict p, long ld,
                       double (*restrict o)[NNSTAB_LANES])
{
  double o1[NX][1];
  int l, j;
  if (!step_block(x, t, dt, p, ld, o)) return;
  for (l = 0; l < NNSTAB_LANES; ++l) {
    step_one(x + l, t, dt, p + l, ld, o1);
    for (j = 0; j < NX; ++j) o[j][l] = o1[j][0];
  }
}

static void outputs_lanes(const double *restrict x, double t, const double *restrict p, long ld,
                          double (*restrict o)[NNSTAB_LANES])
{
  double o1[NO][1];
  int l, j;
  if (!outputs_block(x, t, p, ld, o)) return;
  for (l = 0; l < NNSTAB_LANES; ++l) {
    outputs_one(x + l, t, p + l, ld, o1);
    for (j = 0; j < NO; ++j) o[j][l] = o1[j][0];
  }
}

/* One RK4 step for n robots at one time t (entry j of robot r at a[j * ld + r]): blocks of NNSTAB_LANES, then one
 * lane at a time; x_next must not overlap x; 3 on a bad argument. */
static int step_many(long n, const double *x, double t, double dt, const double *p, long ld, double *x_next)
{
  double o[NX * NNSTAB_LANES];
  long b, r;
  int j, l;
  if (n < 0 || ld < n || !x || !p || !x_next) return 3;
  for (b = 0; b + NNSTAB_LANES <= n; b += NNSTAB_LANES) {
    step_lanes(x + b, t, dt, p + b, ld, (double (*)[NNSTAB_LANES])o);
    for (j = 0; j < NX; ++j) for (l = 0; l < NNSTAB_LANES; ++l) x_next[j * ld + b + l] = o[j * NNSTAB_LANES + l];
  }
  for (r = b; r < n; ++r) {
    step_one(x + r, t, dt, p + r, ld, (double (*)[1])o);
    for (j = 0; j < NX; ++j) x_next[j * ld + r] = o[j];
  }
  return 0;
}

/* One robot's run, stepped as the lanes step it (equal to its lane bit for bit), logged: the state (n_logs + 1
 * rows of NX) and the outputs (n_logs + 1 rows of NO) at t = 0, log_every * dt, ...; 3 on a bad argument. */
static int run_logged(const double *x0, const double *p, double dt, long n_logs, long log_every, double *x_log,
                      double *o_log)
{
  double xa[NX], xb[NX], o[NO];
  double *cur = xa, *nxt = xb, *tmp;
  const double dlog = dt * (double)log_every;
  long i, k;
  int j;
  if (n_logs < 0 || log_every < 1 || !x0 || !p || !x_log || !o_log) return 3;
  memcpy(cur, x0, sizeof xa);
  for (i = 0; i <= n_logs; ++i) {
    if (i > 0) {
      const double tl = dlog * (double)(i - 1);
      for (k = 0; k < log_every; ++k) {
        step_one(cur, tl + dt * (double)k, dt, p, 1, (double (*)[1])nxt);
        tmp = cur; cur = nxt; nxt = tmp;
      }
    }
    outputs_one(cur, i > 0 ? dlog * (double)(i - 1) + dlog : 0.0, p, 1, (double (*)[1])o);
    for (j = 0; j < NX; ++j) x_log[i * NX + j] = cur[j];
    for (j = 0; j < NO; ++j) o_log[i * NO + j] = o[j];
  }
  return 0;
}

/* fin[l] = 1.0 when the NX states and NO outputs of lane l are all finite, else 0.0 (fabs(v) <= DBL_MAX is
 * false for inf and NaN alone): one loop over the rows with the lanes inside, without a branch, which
 * vectorises; tested entry by entry with a branch, the check of a logged row cost 6 % of a study's run */
static void finite_lanes(int nl, const double *x, const double *o, double *fin)
{
  int j, l;
  for (l = 0; l < nl; ++l) fin[l] = 1.0;
  for (j = 0; j < NX; ++j) for (l = 0; l < nl; ++l) fin[l] *= (double)(fabs(x[j * nl + l]) <= DBL_MAX);
  for (j = 0; j < NO; ++j) for (l = 0; l < nl; ++l) fin[l] *= (double)(fabs(o[j * nl + l]) <= DBL_MAX);
}

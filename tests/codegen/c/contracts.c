/* Probes of the contracts of nnstab.h (see tests/test_c_contracts.py): NaN and +-inf at every entry of
 * every array argument and at every scalar, bad law values, NULL pointers, out-of-range arguments,
 * divergence, the order of the checks; on every non-zero return no byte of any output may change, on
 * return 0 every output entry is written and finite and nothing past the outputs is.
 * Built with any flags (-O2, -O3 -ffast-math, sanitizers): NaN and inf are made from their bits and
 * every test of a value here reads bits, so -ffast-math cannot fold the probes themselves away.
 * Prints one line per failed probe, then "probes: N run, F failed"; exits 1 if any failed. */
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include "nnstab.h"
#include "nnstab_scenario.h"

#define NX NNSTAB_NX
#define NP NNSTAB_NP
#define NPC NNSTAB_NPC
#define NW NNSTAB_NW
#define NV NNSTAB_NV
#define MAX_IN (NX + NP + 2)
#define MAX_ROWS 64
#define MAX_OUT ((MAX_ROWS + 1) * NX)   /* the largest output, and more: a guard never written */
#define SENTINEL 0x5a                    /* every byte of an output buffer before a call */

enum kind { ANY, POS, NONNEG };

static const unsigned long long BAD[] = {  /* quiet NaN, -NaN, signalling NaN, NaN payload, +inf, -inf */
  0x7ff8000000000000ULL, 0xfff8000000000000ULL, 0x7ff0000000000001ULL, 0x7fffffffffffffffULL,
  0x7ff0000000000000ULL, 0xfff0000000000000ULL};
static const unsigned long long NOT_POSITIVE[] = {  /* +0, -0, -1, -DBL_MAX, -smallest denormal */
  0x0000000000000000ULL, 0x8000000000000000ULL, 0xbff0000000000000ULL, 0xffefffffffffffffULL,
  0x8000000000000001ULL};
static const unsigned long long POSITIVE[] = {  /* smallest denormal, smallest normal, 1, DBL_MAX */
  0x0000000000000001ULL, 0x0010000000000000ULL, 0x3ff0000000000000ULL, 0x7fefffffffffffffULL};
static const int BAD_LAWS[] = {2, 3, 4, 7, -1, 1000, INT_MAX, INT_MIN};

static long n_run, n_failed;
static long sim_steps = 5, sim_log = 2;  /* the n_steps and log_every of nnstab_simulate calls */

static unsigned long long to_bits(double v) { unsigned long long b; memcpy(&b, &v, sizeof b); return b; }
static int finite_bits(double v) { return ((to_bits(v) >> 52) & 0x7ff) != 0x7ff; }
static void put(double *dst, unsigned long long b) { memcpy(dst, &b, sizeof b); }

static const double *in_ptr(const double *p, int i, int null_arg) { return i == null_arg ? NULL : p; }
static double *out_ptr(double *p, int i, int null_arg) { return i == null_arg ? NULL : p; }

/* ------------------------------------------------------------------ the five functions, flattened
 * Each takes its inputs from one array in[] (slots below) and writes its outputs to out[]; pointer
 * argument number null_arg (in the order of the declaration) is passed as NULL. */
static int call_step(int law, const double *in, double *out, int n) {
  return nnstab_step((nnstab_law)law, in_ptr(in, 0, n), in[NX], in[NX + 1], in_ptr(in + NX + 2, 1, n),
                     out_ptr(out, 2, n));
}

static int call_simulate(int law, const double *in, double *out, int n) {
  return nnstab_simulate((nnstab_law)law, in_ptr(in, 0, n), in[NX], in[NX + 1], in_ptr(in + NX + 2, 1, n),
                         sim_steps, sim_log, out_ptr(out, 2, n));
}

#define C_T 5
#define C_XR 6
#define C_W 7
#define C_V (7 + NW)
#define C_DT (7 + NW + NV)
#define C_P (8 + NW + NV)
static int call_control(int law, const double *in, double *out, int n) {
  return nnstab_control((nnstab_law)law, in_ptr(in, 0, n), in_ptr(in + 3, 1, n), in[C_T], in[C_XR],
                        in_ptr(in + C_W, 2, n), in_ptr(in + C_V, 3, n), in[C_DT], in_ptr(in + C_P, 4, n),
                        out_ptr(out, 5, n), out_ptr(out + 2, 6, n), out_ptr(out + 3, 7, n),
                        out_ptr(out + 3 + NW, 8, n));
}

static int call_law_smooth(int law, const double *in, double *out, int n) {
  (void)law;
  return nnstab_law_smooth_eval(in_ptr(in, 0, n), in[3], in[4], in_ptr(in + 5, 1, n), in_ptr(in + 7, 2, n),
                                out_ptr(out, 3, n), out_ptr(out + 2, 4, n));
}

static int call_law_exponential(int law, const double *in, double *out, int n) {
  (void)law;
  return nnstab_law_exponential_eval(in_ptr(in, 0, n), in_ptr(in + 3, 1, n), in[5], out_ptr(out, 2, n),
                                     out_ptr(out + 2, 3, n));
}

struct api {
  const char *name;
  int (*call)(int law, const double *in, double *out, int null_arg);
  int has_law, n_in, n_out, n_ptr;
  double in[MAX_IN];          /* a valid input: status 0 */
  unsigned char kind[MAX_IN]; /* the range of each input entry beyond finiteness */
  double diverging[MAX_IN];   /* finite, in range, and a non-finite result: status 2 */
};

static int n_out(const struct api *f) {
  if (f->call != call_simulate) return f->n_out;
  return sim_steps >= 0 && sim_log >= 1 && sim_steps / sim_log < MAX_ROWS ? (int)(sim_steps / sim_log + 1) * NX : 0;
}

static void fail(const struct api *f, const char *what, int j, int status) {
  ++n_failed;
  printf("FAIL %s: %s (entry %d): status %d\n", f->name, what, j, status);
  fflush(stdout);  /* before a crash, if a later probe crashes */
}

/* One call; want >= 0: that status; want = -1: accepted (0 or 2, neither 1, 3 nor 4).  Checks the
 * outputs: untouched unless 0; on 0 every entry written and finite; past them, never written. */
static int probe(const struct api *f, int law, const double *in, int null_arg, int want, const char *what, int j) {
  static double out[MAX_OUT];
  unsigned char sentinel[sizeof(double)];
  int status, i, m = n_out(f), ok;
  memset(out, SENTINEL, sizeof out);
  memset(sentinel, SENTINEL, sizeof sentinel);
  status = f->call(law, in, out, null_arg);
  ++n_run;
  ok = want >= 0 ? status == want : status == NNSTAB_OK || status == NNSTAB_DIVERGED;
  for (i = 0; i < MAX_OUT; ++i) {
    int untouched = memcmp(out + i, sentinel, sizeof sentinel) == 0;
    if (status != NNSTAB_OK || i >= m) ok &= untouched;
    else ok &= !untouched && finite_bits(out[i]);
  }
  if (!ok) fail(f, what, j, status);
  return status;
}

/* ------------------------------------------------------------------ the generic probes */
static void probe_all(const struct api *f) {
  double in[MAX_IN];
  int j, k;
  const int law = SCENARIO_LAW;
  probe(f, law, f->in, -1, NNSTAB_OK, "valid input", -1);
  if (f->has_law) probe(f, 1 - law, f->in, -1, NNSTAB_OK, "valid input, the other law", -1);
  for (j = 0; j < f->n_in; ++j) {
    for (k = 0; k < (int)(sizeof BAD / sizeof BAD[0]); ++k) {
      memcpy(in, f->in, sizeof in);
      put(in + j, BAD[k]);
      probe(f, law, in, -1, NNSTAB_NONFINITE, "NaN or inf input", j);
    }
    if (f->kind[j] == POS || f->kind[j] == NONNEG) {
      for (k = 0; k < (int)(sizeof NOT_POSITIVE / sizeof NOT_POSITIVE[0]); ++k) {
        int zero = (NOT_POSITIVE[k] << 1) == 0;
        memcpy(in, f->in, sizeof in);
        put(in + j, NOT_POSITIVE[k]);
        if (f->kind[j] == POS) probe(f, law, in, -1, NNSTAB_RANGE, "must be > 0", j);
        else probe(f, law, in, -1, zero ? -1 : NNSTAB_RANGE, zero ? "0 is >= 0" : "must be >= 0", j);
      }
    }
    for (k = 0; k < (int)(sizeof POSITIVE / sizeof POSITIVE[0]); ++k) {  /* in every range */
      memcpy(in, f->in, sizeof in);
      put(in + j, POSITIVE[k]);
      /* but nnstab_simulate's final time t0 + n_steps * dt overflows at dt = DBL_MAX */
      probe(f, law, in, -1, f->call == call_simulate && j == NX + 1 && k == 3 ? NNSTAB_RANGE : -1,
            "a positive finite value is accepted", j);
    }
    if (f->kind[j] == ANY) {
      for (k = 0; k < (int)(sizeof NOT_POSITIVE / sizeof NOT_POSITIVE[0]); ++k) {
        memcpy(in, f->in, sizeof in);
        put(in + j, NOT_POSITIVE[k]);
        probe(f, law, in, -1, -1, "any finite value is accepted", j);
      }
    }
  }
  if (f->has_law)
    for (k = 0; k < (int)(sizeof BAD_LAWS / sizeof BAD_LAWS[0]); ++k)
      probe(f, BAD_LAWS[k], f->in, -1, NNSTAB_BAD_LAW, "bad law", BAD_LAWS[k]);
  for (j = 0; j < f->n_ptr; ++j) probe(f, law, f->in, j, NNSTAB_RANGE, "NULL pointer", j);
  probe(f, law, f->diverging, -1, NNSTAB_DIVERGED, "diverging input", -1);
  /* the order of the checks: law, NULL, finiteness, ranges, computation */
  memcpy(in, f->diverging, sizeof in);
  put(in + f->n_in - 1, BAD[0]);
  probe(f, law, in, -1, NNSTAB_NONFINITE, "NaN before the computation", f->n_in - 1);
  probe(f, law, in, 0, NNSTAB_RANGE, "NULL before NaN", 0);
  if (f->has_law) probe(f, 7, in, 0, NNSTAB_BAD_LAW, "bad law before NULL", 0);
  for (j = 0; j < f->n_in; ++j)
    if (f->kind[j] == POS) {
      memcpy(in, f->diverging, sizeof in);
      put(in + j, NOT_POSITIVE[2]);
      probe(f, law, in, -1, NNSTAB_RANGE, "range before the computation", j);
      put(in + (j == 0 ? 1 : 0), BAD[4]);
      probe(f, law, in, -1, NNSTAB_NONFINITE, "NaN before the range", j);
      break;
    }
}

/* ------------------------------------------------------------------ nnstab_simulate's own probes */
static int same_bits(const double *a, const double *b, int n) { return memcmp(a, b, n * sizeof(double)) == 0; }

static void probe_simulate(const struct api *f) {
  static double traj[MAX_OUT], y[NX], guard[NX];
  double x[NX], in[MAX_IN];
  double dts[] = {0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0};
  long k, rows;
  int status = 0, i, found = 0;
  const int law = SCENARIO_LAW;
  /* return 0: the rows are those of a loop of nnstab_step, bit for bit; n_steps = 0 writes row 0 only */
  for (sim_steps = 0; sim_steps <= 7; ++sim_steps)
    for (sim_log = 1; sim_log <= 3; ++sim_log) {
      rows = sim_steps / sim_log + 1;
      memset(traj, SENTINEL, sizeof traj);
      memset(guard, SENTINEL, sizeof guard);
      status = nnstab_simulate(law, f->in, f->in[NX], f->in[NX + 1], f->in + NX + 2, sim_steps, sim_log, traj);
      ++n_run;
      memcpy(x, f->in, sizeof x);
      i = status == NNSTAB_OK && same_bits(traj, x, NX) && same_bits(traj + rows * NX, guard, NX);
      for (k = 0; k < sim_steps; ++k) {
        i &= nnstab_step(law, x, f->in[NX] + f->in[NX + 1] * (double)k, f->in[NX + 1], f->in + NX + 2, y) == 0;
        memcpy(x, y, sizeof x);
        if ((k + 1) % sim_log == 0) i &= same_bits(traj + NX * ((k + 1) / sim_log), x, NX);
      }
      if (!i) fail(f, "rows equal a loop of nnstab_step, nothing written past them", (int)sim_steps, status);
    }
  /* traj may overlap x0 and p: both inside traj itself, the same rows as into a separate buffer */
  sim_steps = 4; sim_log = 2;
  memset(traj, SENTINEL, sizeof traj);
  status = nnstab_simulate(law, f->in, f->in[NX], f->in[NX + 1], f->in + NX + 2, sim_steps, sim_log, traj);
  memcpy(traj + MAX_OUT - 3 * NX, traj, 3 * NX * sizeof(double));  /* the 3 rows, kept */
  memcpy(traj, f->in, MAX_IN * sizeof(double));
  status |= nnstab_simulate(law, traj, f->in[NX], f->in[NX + 1], traj + NX + 2, sim_steps, sim_log, traj);
  ++n_run;
  if (status != NNSTAB_OK || !same_bits(traj, traj + MAX_OUT - 3 * NX, 3 * NX))
    fail(f, "traj overlapping x0 and p", 0, status);
  /* n_steps, log_every and the final time */
  for (sim_log = 1, sim_steps = -1; sim_steps >= -2; --sim_steps) probe(f, law, f->in, -1, NNSTAB_RANGE, "n_steps < 0", (int)sim_steps);
  for (sim_steps = 5, sim_log = 0; sim_log >= -1; --sim_log) probe(f, law, f->in, -1, NNSTAB_RANGE, "log_every < 1", (int)sim_log);
  sim_steps = LONG_MAX; sim_log = 1;  /* t0 + n_steps * dt = 0.3 + 9.2e18 * 1e300: inf */
  memcpy(in, f->in, sizeof in);
  put(in + NX + 1, 0x7e37e43c8800759cULL);  /* dt = 1e300 */
  probe(f, law, in, -1, NNSTAB_RANGE, "t0 + n_steps * dt not finite", 0);
  put(in + NX, 0x7fefffffffffffffULL);  /* t0 = DBL_MAX, dt = smallest denormal, 1 step: finite */
  put(in + NX + 1, 0x0000000000000001ULL);
  sim_steps = 1;
  probe(f, law, in, -1, -1, "t0 + n_steps * dt = DBL_MAX is finite", 0);
  /* divergence in the middle of the run: the first step of a diverging dt that diverges at step 4 or
   * later (found with nnstab_step); nnstab_simulate must return 2 and leave every row untouched */
  for (i = 0; i < (int)(sizeof dts / sizeof dts[0]) && !found; ++i) {
    memcpy(x, f->in, sizeof x);
    for (k = 0; k < MAX_ROWS - 2; ++k) {
      status = nnstab_step(law, x, f->in[NX] + dts[i] * (double)k, dts[i], f->in + NX + 2, y);
      if (status) break;
      memcpy(x, y, sizeof x);
    }
    if (status == NNSTAB_DIVERGED && k >= 4) {
      found = 1;
      printf("nnstab_simulate diverges at dt = %g, step %ld\n", dts[i], k);
      memcpy(in, f->in, sizeof in);
      in[NX + 1] = dts[i];
      for (sim_log = 1; sim_log <= 3; ++sim_log) {
        sim_steps = k + 1;  /* steps 0 .. k: step k diverges */
        probe(f, law, in, -1, NNSTAB_DIVERGED, "divergence at a late step leaves traj untouched", (int)k);
        sim_steps = k;  /* one step fewer: no divergence */
        probe(f, law, in, -1, NNSTAB_OK, "the steps before the divergence", (int)k);
      }
    }
  }
  if (!found) fail(f, "no dt found that diverges at step 4 or later", 0, -1);
  sim_steps = 5; sim_log = 2;
}

/* ------------------------------------------------------------------ outputs overlapping inputs */
static void probe_in_place(const struct api *step, const struct api *control) {
  double x[NX], y[NX], in[MAX_IN], out[3 + NW + NV], sep[3 + NW + NV];
  int s1, s2;
  memcpy(x, step->in, sizeof x);  /* x_next == x */
  s1 = nnstab_step(SCENARIO_LAW, step->in, step->in[NX], step->in[NX + 1], step->in + NX + 2, y);
  s2 = nnstab_step(SCENARIO_LAW, x, step->in[NX], step->in[NX + 1], step->in + NX + 2, x);
  ++n_run;
  if (s1 || s2 || !same_bits(x, y, NX)) fail(step, "x_next == x", 0, s2);
  memcpy(in, control->in, sizeof in);  /* W_next == W, V_next == V, x_r_next == &x_r */
  s1 = call_control(SCENARIO_LAW, control->in, sep, -1);
  s2 = nnstab_control(SCENARIO_LAW, in, in + 3, in[C_T], in[C_XR], in + C_W, in + C_V, in[C_DT], in + C_P, out,
                      in + C_XR, in + C_W, in + C_V);
  ++n_run;
  if (s1 || s2 || !same_bits(out, sep, 2) || !same_bits(in + C_XR, sep + 2, 1) || !same_bits(in + C_W, sep + 3, NW)
      || !same_bits(in + C_V, sep + 3 + NW, NV))
    fail(control, "W_next == W, V_next == V, x_r_next == &x_r", 0, s2);
}

/* ------------------------------------------------------------------ the inputs */
static void fill(double *dst, const double *src, int n) { memcpy(dst, src, n * sizeof(double)); }

static void setup(struct api *f) {
  int i;
  memset(f->kind, ANY, sizeof f->kind);
  if (f->call == call_step || f->call == call_simulate) {
    fill(f->in, scenario_x0, NX);
    f->in[NX] = 0.3;
    f->in[NX + 1] = 1e-3;
    fill(f->in + NX + 2, scenario_p, NP);
    f->kind[NX + 1] = POS;
    for (i = 0; i < NP; ++i)
      f->kind[NX + 2 + i] = (NNSTAB_P_POSITIVE >> i) & 1 ? POS : (NNSTAB_P_NONNEG >> i) & 1 ? NONNEG : ANY;
    memcpy(f->diverging, f->in, sizeof f->in);
    f->diverging[NX + 1] = 1e300;
  } else if (f->call == call_control) {
    fill(f->in, scenario_x0, 3);
    fill(f->in + 3, scenario_x0 + 3, 2);
    f->in[C_T] = 0.3;
    f->in[C_XR] = scenario_x0[5];
    fill(f->in + C_W, scenario_x0 + 6, NW);
    fill(f->in + C_V, scenario_x0 + 6 + NW, NV);
    f->in[C_DT] = 1e-3;
    for (i = 0; i < NPC; ++i) f->in[C_P + i] = 1.0;
    f->kind[C_DT] = POS;
    for (i = 0; i < NPC; ++i)
      f->kind[C_P + i] = (NNSTAB_PC_POSITIVE >> i) & 1 ? POS : (NNSTAB_PC_NONNEG >> i) & 1 ? NONNEG : ANY;
    memcpy(f->diverging, f->in, sizeof f->in);
    for (i = 0; i < NW; ++i) f->diverging[C_W + i] = 1e300;  /* W + dt * W_dot overflows */
    f->diverging[C_DT] = 1e308;
  } else if (f->call == call_law_smooth) {
    static const double v[] = {0.3, -0.2, 0.1, 0.5, 0.1, 0.2, 0.1, 10.0, 5.0, 4.0};
    fill(f->in, v, 10);
    f->kind[7] = f->kind[8] = f->kind[9] = POS;
    memcpy(f->diverging, f->in, sizeof f->in);
    f->diverging[0] = f->diverging[3] = 1e308;
  } else {
    static const double v[] = {0.3, 1.0, 0.2, 0.1, 0.0, 0.5};
    fill(f->in, v, 6);
    memcpy(f->diverging, f->in, sizeof f->in);
    f->diverging[0] = f->diverging[1] = f->diverging[2] = 1e300;
  }
}

int main(void) {
  static struct api fs[] = {
    {"nnstab_step", call_step, 1, NX + 2 + NP, NX, 3, {0}, {0}, {0}},
    {"nnstab_simulate", call_simulate, 1, NX + 2 + NP, 0, 3, {0}, {0}, {0}},
    {"nnstab_control", call_control, 1, C_P + NPC, 3 + NW + NV, 9, {0}, {0}, {0}},
    {"nnstab_law_smooth_eval", call_law_smooth, 0, 10, 4, 5, {0}, {0}, {0}},
    {"nnstab_law_exponential_eval", call_law_exponential, 0, 6, 4, 4, {0}, {0}, {0}},
  };
  int i;
  for (i = 0; i < (int)(sizeof fs / sizeof fs[0]); ++i) {
    setup(&fs[i]);
    probe_all(&fs[i]);
    if (fs[i].call == call_simulate) probe_simulate(&fs[i]);
  }
  probe_in_place(&fs[0], &fs[2]);
  printf("probes: %ld run, %ld failed\n", n_run, n_failed);
  return n_failed != 0;
}

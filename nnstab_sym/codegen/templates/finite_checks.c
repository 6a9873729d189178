typedef int (*nnstab_fn)(const double **arg, double **res, long long int *iw, double *w, int mem);

/* Every check below reads the bits of a double, so that -ffast-math (which lets the compiler assume
 * no NaN or inf and fold isfinite() and comparisons with NaN away) cannot remove it. */
#define EXP_BITS 0x7ff0000000000000ULL
#define SIGN_BIT 0x8000000000000000ULL

static unsigned long long bits(const double *v) {
  unsigned long long b;
  memcpy(&b, v, sizeof b);
  return b;
}

/* An exponent of all ones (NaN, inf) plus one carries into the sign bit, any other does not. */
static unsigned long long carry(const double *v) {
  return (bits(v) & EXP_BITS) + 0x0010000000000000ULL;
}

/* 1 if no entry is NaN or infinite.  Branch-free, four entries at a time. */
static int all_finite(const double *v, long n) {
  unsigned long long a0 = 0, a1 = 0, a2 = 0, a3 = 0;
  long i;
  for (i = 0; i + 4 <= n; i += 4) {
    a0 |= carry(v + i); a1 |= carry(v + i + 1); a2 |= carry(v + i + 2); a3 |= carry(v + i + 3);
  }
  for (; i < n; ++i) a0 |= carry(v + i);
  return !((a0 | a1 | a2 | a3) >> 63);
}

static int finite_1(double v) { return all_finite(&v, 1); }

/* Finite and > 0: the bits lie strictly between those of +0 and +inf (a set sign bit is above). */
static int positive(double v) { return bits(&v) - 1 < EXP_BITS - 1; }

/* Finite and >= 0: +0 up to the largest double, or -0. */
static int nonnegative(double v) { return bits(&v) < EXP_BITS || bits(&v) == SIGN_BIT; }

/* Each p[i] in its range: > 0 where bit i of pos is set, >= 0 where bit i of nonneg is (finite: checked before). */
static int params_in_range(const double *p, int n, unsigned long long pos, unsigned long long nonneg) {
  int i, ok = 1;
  for (i = 0; i < n; ++i) {
    if ((pos >> i) & 1) ok &= positive(p[i]);
    else if ((nonneg >> i) & 1) ok &= nonnegative(p[i]);
  }
  return ok;
}

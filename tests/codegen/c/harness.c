/* Test harness for the generated C: reads records from stdin, writes results to stdout.
 * Each input record: law (double), t, dt, x[NNSTAB_NX], p[NNSTAB_NP]; output: status, x_next[NNSTAB_NX]. */
#include <stdio.h>
#include "nnstab.h"

int main(void) {
  double rec[3 + NNSTAB_NX + NNSTAB_NP], out[1 + NNSTAB_NX];
  while (fread(rec, sizeof(double), 3 + NNSTAB_NX + NNSTAB_NP, stdin) == 3 + NNSTAB_NX + NNSTAB_NP) {
    int i;
    for (i = 0; i < NNSTAB_NX; ++i) out[1 + i] = -12345.0;
    out[0] = (double)nnstab_step(rec[0] > 0.5 ? NNSTAB_EXPONENTIAL : NNSTAB_SMOOTH, rec + 3, rec[1], rec[2],
                                 rec + 3 + NNSTAB_NX, out + 1);
    fwrite(out, sizeof(double), 1 + NNSTAB_NX, stdout);
  }
  return 0;
}

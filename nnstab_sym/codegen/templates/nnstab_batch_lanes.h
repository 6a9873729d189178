/* NNSTAB_LANES, robots per vectorised block, is the build's choice (-DNNSTAB_LANES=n sets it): @{lanes}, one
 * AVX-512 register of doubles (four SSE2 ones), except on AVX2 without AVX-512, @{lanes_avx2}: one of its 16 ymm
 * registers, as `nnstab bench` measured it faster there (verify/bench/bench.md).  A robot's result does not
 * depend on it. */
#ifndef NNSTAB_LANES
#if defined(__AVX2__) && !defined(__AVX512F__)
#define NNSTAB_LANES @{lanes_avx2}
#else
#define NNSTAB_LANES @{lanes}
#endif
#endif

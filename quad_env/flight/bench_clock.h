/* The clocks of the timing programs (bench_law.c, bench_kalman.c): wall time in ns and, on x86,
 * the time-stamp counter (0 elsewhere). */
#ifndef QUAD_BENCH_CLOCK_H
#define QUAD_BENCH_CLOCK_H

#define _POSIX_C_SOURCE 199309L
#include <time.h>
#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
#define QB_TICKS() __rdtsc()
#else
#define QB_TICKS() 0ULL
#endif

static double qb_now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

#endif

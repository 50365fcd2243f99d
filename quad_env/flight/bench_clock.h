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

/* One timed block: started by qb_start, ended by qb_stop, which keeps the fastest block's wall
 * time and ticks per evaluation (a shared machine's other work only slows a block). */
typedef struct {
    double ns;
    unsigned long long ticks;
} qb_block;

static qb_block qb_start(void) {
    qb_block b = {qb_now_ns(), QB_TICKS()};
    return b;
}

static void qb_stop(qb_block b, int n, double *best_ns, double *best_ticks) {
    const unsigned long long t1 = QB_TICKS();
    const double ns = (qb_now_ns() - b.ns) / n, ticks = (double)(t1 - b.ticks) / n;
    if (ns < *best_ns) {
        *best_ns = ns;
        *best_ticks = ticks;
    }
}

#endif

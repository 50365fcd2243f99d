/* The cost of one agent step of the Kalman design (quad_kalman.c) on this machine: `quad-env
 * export-c --design kalman --bench` builds and runs it. The observation sweeps errors and a
 * reference so that no step is folded away; every step runs the steady-state gain after the first
 * QK_NSTART (the start gains cost the same); the figure is the fastest block's. */
#include "bench_clock.h"
#include <stdio.h>

#include "quad_kalman.h"

int main(void) {
    enum { N = 200000, BLOCKS = 20 };
    float obs[QK_OBS_DIM] = {0};
    float v[3];
    float sink = 0.0f;
    double best_ns = 1e300, best_ticks = 1e300;
    qk_state s;
    qk_reset(&s);
    for (int b = 0; b < BLOCKS; ++b) {
        const qb_block blk = qb_start();
        for (int i = 0; i < N; ++i) {
            const float e = 0.001f * (float)((i & 127) - 64);
            for (int k = 0; k < 3; ++k) {
                obs[QK_E_P + k] = e;
                obs[QK_E_V + k] = -0.5f * e;
                obs[QK_REF_ACC + k] = 0.01f * (float)(i & 31);
                obs[QK_REF_SNAP + k] = -0.02f * (float)(i & 15);
            }
            qk_step(&s, obs, v);
            sink += v[0] + v[2];
        }
        qb_stop(blk, N, &best_ns, &best_ticks);
    }
    printf("{\"ns_per_step\": %.2f, \"ticks_per_step\": %.1f, \"checksum\": %g}\n", best_ns, best_ticks, (double)sink);
    return 0;
}

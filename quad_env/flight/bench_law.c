/* The cost of one evaluation of the law (quad_law.c) on this machine: `quad-env export-c --bench`
 * builds and runs it. The state sweeps tilts and rates so that no evaluation is folded away; the
 * figure is the fastest block's. */
#include "bench_clock.h"
#include <stdio.h>

#include "quad_vehicle.h"

/* The fastest of BLOCKS blocks of N evaluations (a shared machine's other work only slows a block). */
int main(void) {
    enum { N = 200000, BLOCKS = 20 };
    float qpos[7] = {0.0f, 0.0f, 1.0f, 1.0f, 0.0f, 0.0f, 0.0f};
    float qvel[6] = {0.5f, -0.3f, 0.1f, 0.2f, -0.1f, 0.05f};
    ql_command cmd = {1.0f, -2.0f, 0.0f, 0.0f, 0.5f, 0.0f, 20.0f, 0.1f, 0.0f};
    float rotor[4];
    float sink = 0.0f;
    double best_ns = 1e300, best_ticks = 1e300;
    for (int b = 0; b < BLOCKS; ++b) {
        const qb_block blk = qb_start();
        for (int i = 0; i < N; ++i) {
            float tilt = 0.002f * (float)(i & 127); /* 0 .. 0.25 quaternion x */
            qpos[3] = 1.0f - 0.5f * tilt * tilt;
            qpos[4] = tilt;
            qvel[3] = 0.001f * (float)(i & 63);
            sink += (float)ql_law(0.001f * (float)(i & 15), qpos, qvel, &cmd, &QL_VEHICLE, rotor, 0) + rotor[0];
        }
        qb_stop(blk, N, &best_ns, &best_ticks);
    }
    printf("{\"ns_per_law\": %.2f, \"ticks_per_law\": %.1f, \"checksum\": %g}\n", best_ns, best_ticks, (double)sink);
    return 0;
}

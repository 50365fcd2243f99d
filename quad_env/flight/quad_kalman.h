/* The Kalman design of quad_env (baselines.kalman.KalmanDesign) as flight code: the steady-state
 * Kalman filter of each axis's error chain with its disturbance states, the paper's law (30),
 * (32), (33) on the filtered errors minus the cancelled disturbance and its rate, and the design's
 * guards (setpoint limits, tilt guard, thrust floor and ceiling). float32, fixed-size arrays, no
 * allocation, no dependency beyond <math.h>.
 *
 * quad_design.h (written by baselines.flight.export_design from a design object) holds one
 * design's matrices and gains: the filter's exact discretisation (QK_PHI, QK_GAMMA), its gains
 * from an episode's start to the steady state (QK_GAIN), the law's gains and the guards' bounds.
 * tests/test_flight_design.py compiles this file and holds it to the Python design on recorded
 * flights of both vehicles.
 *
 * One agent step: qk_observe (fold the observation in), qk_command (the design's v), a residual
 * agent adds its action here, qk_finish (the guards on the final v, clipped to the layer's Box and
 * recorded as the input the filter predicts with). qk_step is the three without a residual. The
 * observation is the env's "full" observation (quad_env.tasks.OBS: errors actual - reference,
 * world frame, z up); v goes to the linearising law (quad_law.h, ql_start_command).
 */
#ifndef QUAD_KALMAN_H
#define QUAD_KALMAN_H

#include "quad_design.h"

/* The filter's and law's state between agent steps. */
typedef struct {
    float x[3][QK_NX];       /* per axis (e_p, e_v, e_a, e_j, bias, gust[, bias rate]) */
    float ref[3][3];         /* the last observation's reference (acceleration, jerk, snap) per axis */
    float v[3];              /* the last applied (clipped) v */
    float d_hat[3];          /* the disturbance estimate bias + gust [m/s^2] */
    float rate[3];           /* its rate [m/s^3] (0 without the rate state) */
    float filtered[QK_OBS_DIM]; /* the observation with the filter's estimates in its error columns */
    int age;                 /* agent steps since the episode's first observation */
    int started;             /* 0 before the episode's first observation */
} qk_state;

/* Forget every estimate: the next observation starts a new episode. */
void qk_reset(qk_state *s);

/* Fold in the observation (QK_OBS_DIM floats) of this agent step. */
void qk_observe(qk_state *s, const float *obs);

/* The design's v (v_x, v_y [m/s^4], v_z [m/s^2]) before its guards, from the estimates. */
void qk_command(const qk_state *s, float v[3]);

/* The design's guards on v (in place), then v clipped to the layer's Box and recorded as applied. */
void qk_finish(qk_state *s, float v[3]);

/* qk_observe, qk_command and qk_finish: the design's v for this step's observation. */
void qk_step(qk_state *s, const float *obs, float v[3]);

#endif

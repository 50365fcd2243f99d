/* The Kalman design as flight code (quad_kalman.h): a line-by-line transcription of
 * baselines/kalman.py (KalmanBank.update with one hypothesis, KalmanDesign.command/finish),
 * baselines/linear_error.py (LinearErrorController.act) and baselines/guard.py (limit_setpoints,
 * guard_tilt with the "full" observation's drag terms). */
#include "quad_kalman.h"

#include <math.h>

#include "quad_design_tables.h"

/* The observation's error blocks, in the filter's measurement order (e_p, e_v, e_a, e_j). */
static const int ERR[4] = {QK_E_P, QK_E_V, QK_E_A, QK_E_J};

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

void qk_reset(qk_state *s) {
    for (int a = 0; a < 3; ++a) {
        for (int i = 0; i < QK_NX; ++i) s->x[a][i] = 0.0f;
        for (int i = 0; i < 3; ++i) s->ref[a][i] = 0.0f;
        s->v[a] = s->d_hat[a] = s->rate[a] = 0.0f;
    }
    for (int i = 0; i < QK_OBS_DIM; ++i) s->filtered[i] = 0.0f;
    s->age = 0;
    s->started = 0;
}

void qk_observe(qk_state *s, const float *obs) {
    if (!s->started) { /* the errors measured, the disturbance unknown */
        for (int a = 0; a < 3; ++a) {
            for (int i = 0; i < QK_NX; ++i) s->x[a][i] = i < 4 ? obs[ERR[i] + a] : 0.0f;
        }
        s->age = 0;
        s->started = 1;
    } else {
        const int k = s->age < QK_NSTART ? s->age : QK_NSTART; /* the gain at this step since the start */
        for (int a = 0; a < 3; ++a) {
            /* the inputs over the step: the applied v, the last reference's derivatives, its snap's slope */
            const float u[5] = {s->v[a], s->ref[a][0], s->ref[a][1], s->ref[a][2],
                                (obs[QK_REF_SNAP + a] - s->ref[a][2]) / QK_T};
            float prior[QK_NX], nu[4];
            for (int i = 0; i < QK_NX; ++i) {
                float acc = 0.0f;
                for (int j = 0; j < QK_NX; ++j) acc += QK_PHI[a][i][j] * s->x[a][j];
                for (int j = 0; j < 5; ++j) acc += QK_GAMMA[a][i][j] * u[j];
                prior[i] = acc;
            }
            for (int i = 0; i < 4; ++i) nu[i] = obs[ERR[i] + a] - prior[i];
            for (int i = 0; i < QK_NX; ++i) {
                float acc = prior[i];
                for (int j = 0; j < 4; ++j) acc += QK_GAIN[k][a][i][j] * nu[j];
                s->x[a][i] = acc;
            }
        }
        s->age += 1;
    }
    for (int i = 0; i < QK_OBS_DIM; ++i) s->filtered[i] = obs[i];
    for (int a = 0; a < 3; ++a) {
        s->ref[a][0] = obs[QK_REF_ACC + a];
        s->ref[a][1] = obs[QK_REF_JERK + a];
        s->ref[a][2] = obs[QK_REF_SNAP + a];
        for (int i = 0; i < 4; ++i) s->filtered[ERR[i] + a] = s->x[a][i];
        s->d_hat[a] = s->x[a][4] + s->x[a][5];
        s->rate[a] = QK_NX > 6 ? s->x[a][QK_NX - 1] : 0.0f;
    }
}

void qk_command(const qk_state *s, float v[3]) {
    const float *f = s->filtered;
    for (int a = 0; a < 2; ++a) { /* x, y: eq. (32)/(33) multiplied out */
        const float ep = f[QK_E_P + a], ev = f[QK_E_V + a], ea = f[QK_E_A + a], ej = f[QK_E_J + a];
        v[a] = f[QK_REF_SNAP + a] - QK_B[3] * ej - QK_B[2] * ea - QK_B[1] * ev - QK_B[0] * ep;
#if QK_HAS_LIMITS /* the cascade with clipped setpoints where one is reached (guard.limit_setpoints) */
        const float k4 = QK_B[3], k3 = QK_B[2] / QK_B[3], k2 = QK_B[1] / QK_B[2], k1 = QK_B[0] / QK_B[1];
        const float v_d = -k1 * ep, v_c = clampf(v_d, -QK_LIMITS[0], QK_LIMITS[0]);
        const float a_d = k2 * (v_c - ev), a_c = clampf(a_d, -QK_LIMITS[1], QK_LIMITS[1]);
        const float j_d = k3 * (a_c - ea), j_c = clampf(j_d, -QK_LIMITS[2], QK_LIMITS[2]);
        if (v_d != v_c || a_d != a_c || j_d != j_c) v[a] = f[QK_REF_SNAP + a] + k4 * (j_c - ej);
#endif
    }
    /* z: eq. (30) with the feedforward T/2 ahead and the layer's v_z filter inverted */
    const float h = 0.5f * QK_HOLD_DT, ep = f[QK_E_P + 2], ev = f[QK_E_V + 2], ea = f[QK_E_A + 2];
    const float acc = f[QK_REF_ACC + 2], jerk = f[QK_REF_JERK + 2], snap = f[QK_REF_SNAP + 2];
    float v_d = acc + h * jerk + 0.5f * h * h * snap - QK_A[1] * ev - QK_A[0] * ep;
    if (QK_VZ_BANDWIDTH > 0.0f) {
        const float w = QK_VZ_BANDWIDTH;
        const float v_d_dot = jerk + h * snap - QK_A[1] * ea - QK_A[0] * ev;
        const float v_d_ddot = snap - QK_A[1] * f[QK_E_J + 2] - QK_A[0] * ea;
        v_d = v_d + 2.0f / w * v_d_dot + v_d_ddot / (w * w);
    }
    v[2] = v_d;
    for (int a = 0; a < 3; ++a) v[a] = v[a] - QK_CANCEL[a] * s->d_hat[a] - QK_CANCEL_RATE[a] * s->rate[a];
}

void qk_finish(qk_state *s, float v[3]) {
#if QK_HAS_GUARD /* guard.guard_tilt: the tilt floor, the thrust floor, the thrust ceiling */
    const float *f = s->filtered;
    float acc[3], vel[3];
    for (int a = 0; a < 3; ++a) {
        acc[a] = f[QK_E_A + a] + f[QK_REF_ACC + a];
        vel[a] = f[QK_E_V + a] + f[QK_REF_VEL + a];
    }
    const float lateral = hypotf(acc[0] + QK_DRAG_PER_MASS[0] * vel[0], acc[1] + QK_DRAG_PER_MASS[1] * vel[1]);
    const float down = QK_DRAG_PER_MASS[2] * vel[2];
    const float floor_z = lateral / QK_TAN_TILT - QK_GRAVITY - down;
    if (v[2] < floor_z) v[2] = floor_z;
    if (QK_MIN_THRUST > 0.0f && v[2] < -(1.0f - QK_MIN_THRUST) * QK_GRAVITY) v[2] = -(1.0f - QK_MIN_THRUST) * QK_GRAVITY;
#if QK_HAS_CEILING
    const float top = QK_TOP_ACC, room = top * top - lateral * lateral;
    const float ceiling = sqrtf(room > 0.0f ? room : 0.0f) - QK_GRAVITY - down;
    const float cap = ceiling > floor_z ? ceiling : floor_z;
    if (v[2] > cap) v[2] = cap;
#endif
#endif
    for (int a = 0; a < 3; ++a) {
        v[a] = clampf(v[a], -QK_V_MAX[a], QK_V_MAX[a]);
        s->v[a] = v[a];
    }
}

void qk_step(qk_state *s, const float *obs, float v[3]) {
    qk_observe(s, obs);
    qk_command(s, v);
    qk_finish(s, v);
}

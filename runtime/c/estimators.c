/* The camera loop's pose estimators: the pose q^ a law acts on, from the measured image zm and the
 * law's model, brought to the present (a frame may be d periods old).  The table follows
 * ESTIMATORS in navservo/registry.py. */
#include <string.h>
#include "camera_loop.h"

#define OPT(name) (c->p->opt[NAV_CMP_OPT_##name])
#define EKF_PROCESS 1e-2                  /* process noise of the filter: m (rad) / s, a random walk */

int nav_estimate_frame(nav_loop_ctx *c, const double *zm, double *qh)
{
    nav_call(&c->work, navservo_pose_from_image, zm, c->p->model, NULL, qh, NULL, NULL, NULL);
    return isfinite(qh[0]) && isfinite(qh[1]) && isfinite(qh[2]) ? NAV_LAW_OK : NAV_LAW_UNUSABLE;
}

/* The single-frame estimate: c^-1(zm), moved to the present. */
static int estimate_frame(nav_loop_ctx *c, const double *zm, const double *moved, double *qh)
{
    int s = nav_estimate_frame(c, zm, qh);
    for (int i = 0; i < 3; ++i) qh[i] += moved[i];
    return s;
}

static void predict_frame(nav_loop_ctx *c, const double *moved) { (void)c, (void)moved; }

/* An extended Kalman filter on q with the known input: predict q + the model plant's displacement
 * (covariance + EKF_PROCESS^2 T I a period); correct with the measured image, z = c(q) + noise of
 * the perturbation's sigma, H = L = dz/dq at the pose the frame saw (the filter's pose moved back). */
static int estimate_ekf(nav_loop_ctx *c, const double *zm, const double *moved, double *qh)
{
    double sigma = fmax(OPT(NOISE), 1e-9), q[3], z[3], L[9], HP[9], S[9], X[9], r[3], K[9];
    if (!c->filtered) {                   /* start from the single frame: P = sigma^2 (L^T L)^-1 */
        int s = nav_estimate_frame(c, zm, q);
        if (s != NAV_LAW_OK) return s;
        nav_call(&c->work, navservo_interaction, q, c->p->model, NULL, z, L, NULL, NULL);
        double G[9], e[3];
        for (int i = 0; i < 9; ++i) G[i] = L[i % 3] * L[i / 3] + L[3 + i % 3] * L[3 + i / 3] + L[6 + i % 3] * L[6 + i / 3];
        for (int j = 0; j < 3; ++j) {
            for (int i = 0; i < 3; ++i) e[i] = sigma * sigma * (i == j);
            nav_solve3(G, e, r);
            for (int i = 0; i < 3; ++i) c->Pf[3 * i + j] = r[i];
        }
        for (int i = 0; i < 3; ++i) c->qf[i] = q[i] + moved[i];
        c->filtered = 1;
        memcpy(qh, c->qf, sizeof c->qf);
        return NAV_LAW_OK;
    }
    for (int i = 0; i < 3; ++i) q[i] = c->qf[i] - moved[i];
    nav_call(&c->work, navservo_interaction, q, c->p->model, NULL, z, L, NULL, NULL);
    if (isfinite(z[0]) && isfinite(z[1]) && isfinite(z[2])) {
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) {
            HP[3 * i + j] = 0;
            for (int k = 0; k < 3; ++k) HP[3 * i + j] += L[3 * i + k] * c->Pf[3 * k + j];
        }
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) {
            S[3 * i + j] = (i == j) * sigma * sigma;
            for (int k = 0; k < 3; ++k) S[3 * i + j] += HP[3 * i + k] * L[3 * j + k];
        }
        for (int j = 0; j < 3; ++j) {     /* X = S^-1 H P, K = X^T */
            double col[3] = {HP[j], HP[3 + j], HP[6 + j]}, out[3];
            nav_solve_spd3(S, col, out);
            for (int i = 0; i < 3; ++i) X[3 * i + j] = out[i];
        }
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) K[3 * i + j] = X[3 * j + i];
        for (int i = 0; i < 3; ++i) r[i] = zm[i] - z[i];
        for (int i = 0; i < 3; ++i) c->qf[i] += K[3 * i] * r[0] + K[3 * i + 1] * r[1] + K[3 * i + 2] * r[2];
        for (int i = 0; i < 9; ++i) {     /* P = P - K H P, kept symmetric */
            double kh = 0;
            for (int k = 0; k < 3; ++k) kh += K[3 * (i / 3) + k] * HP[3 * k + i % 3];
            X[i] = c->Pf[i] - kh;
        }
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) c->Pf[3 * i + j] = 0.5 * (X[3 * i + j] + X[3 * j + i]);
    }
    memcpy(qh, c->qf, sizeof c->qf);
    return NAV_LAW_OK;
}

static void predict_ekf(nav_loop_ctx *c, const double *moved)
{
    if (!c->filtered) return;
    for (int i = 0; i < 3; ++i) {
        c->qf[i] += moved[i];
        c->Pf[4 * i] += EKF_PROCESS * EKF_PROCESS * OPT(HOLD);
    }
}

#define NAV_ESTIMATOR_ENTRY(name) {estimate_##name, predict_##name},
const nav_estimator NAV_ESTIMATORS[NAV_N_ESTIMATOR] = {NAV_ESTIMATOR_LIST(NAV_ESTIMATOR_ENTRY)};

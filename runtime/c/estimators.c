/* The servo's pose estimators: the pose q^ a law acts on, from the measured image zm and the
 * law's model, brought to the present (a frame may be d periods old).  The table follows
 * ESTIMATORS in navservo/registry.py. */
#include <string.h>
#include "servo.h"

#define EKF_PROCESS 1e-2                  /* process noise of the filter: m (rad) / sqrt(s), a random walk */
#define EKF_ITERATIONS 5                  /* relinearisations of a measurement update */
#define NAV_FLIP_FIT 3                    /* Gauss-Newton steps fitting the flipped pose's position */
#define NAV_FLIP_CHI2 16.27               /* chi-square(3) at 99.9 %: a flipped pose's image within the noise */

int nav_estimate_frame(nav_servo *s, const double *zm, double *qh)
{
    return nav_pose_from_image(&s->work, s->model, zm, qh) ? NAV_LAW_OK : NAV_LAW_UNUSABLE;
}

/* The single-frame estimate: c^-1(zm), moved to the present. */
static int estimate_frame(nav_servo *s, const double *zm, const double *since, double *qh)
{
    int st = nav_estimate_frame(s, zm, qh);
    nav_servo_present(s, since, qh, qh);
    return st;
}

static void predict_frame(nav_servo *s) { (void)s; }

/* S = H P H^T + sigma^2 I and K = P H^T S^-1 for a 3x3 H (row-major), P symmetric. */
static void ekf_gain(const double *H, const double *P, double sigma, double *K)
{
    double HP[9] = {0}, Ht[9], S[9] = {0};
    nav_mat3_muladd(H, P, HP);
    nav_mat3_transpose(H, Ht);
    for (int i = 0; i < 3; ++i) S[4 * i] = sigma * sigma;
    nav_mat3_muladd(HP, Ht, S);
    for (int j = 0; j < 3; ++j) {         /* column j of K^T = S^-1 H P */
        double col[3] = {HP[j], HP[3 + j], HP[6 + j]}, out[3];
        nav_solve_spd3(S, col, out);
        for (int i = 0; i < 3; ++i) K[3 * j + i] = out[i];
    }
}

/* The affine ambiguity: if the flipped pose of q (navservo_flip_pose: the tilt to the line of sight
 * reversed), its position fitted to zm, is in V with an image within the noise of zm (chi-square
 * with 3 degrees of freedom at 99.9 %), it is a second hypothesis: P grows by d d^T, d the
 * difference, so the sigma points reach past it and the servo waits for frames that tell the two
 * apart. */
static void add_flip_hypothesis(nav_servo *s, const double *zm, double sigma, const double *q)
{
    double qf[3], zf[3], L[9], d[3], chi2 = 0;
    nav_call(&s->work, navservo_flip_pose, q, s->model, NULL, qf, NULL, NULL, NULL);
    for (int it = 0; it < NAV_FLIP_FIT; ++it) {   /* the flipped angle held, the position fitted to zm */
        double A[4] = {0}, b[2] = {0}, r[3];
        nav_call(&s->work, navservo_interaction, qf, s->model, NULL, zf, L, NULL, NULL);
        if (!(isfinite(zf[0]) && isfinite(zf[1]) && isfinite(zf[2]))) return;     /* outside V: no hypothesis */
        for (int i = 0; i < 3; ++i) r[i] = zm[i] - zf[i];
        for (int i = 0; i < 3; ++i) {
            A[0] += L[3 * i + 1] * L[3 * i + 1], A[1] += L[3 * i + 1] * L[3 * i + 2], A[3] += L[3 * i + 2] * L[3 * i + 2];
            b[0] += L[3 * i + 1] * r[i], b[1] += L[3 * i + 2] * r[i];
        }
        double det = A[0] * A[3] - A[1] * A[1];
        if (!(det > 0)) break;
        qf[1] += (A[3] * b[0] - A[1] * b[1]) / det;
        qf[2] += (A[0] * b[1] - A[1] * b[0]) / det;
    }
    nav_call(&s->work, navservo_interaction, qf, s->model, NULL, zf, L, NULL, NULL);
    if (!(isfinite(zf[0]) && isfinite(zf[1]) && isfinite(zf[2]))) return;
    for (int i = 0; i < 3; ++i) chi2 += (zf[i] - zm[i]) * (zf[i] - zm[i]) / (sigma * sigma);
    if (!(chi2 < NAV_FLIP_CHI2)) return;
    d[0] = remainder(qf[0] - q[0], 2 * M_PI), d[1] = qf[1] - q[1], d[2] = qf[2] - q[2];
    for (int i = 0; i < 9; ++i) s->P[i] += d[i / 3] * d[i % 3];
}

/* The filter's first pose and covariance, from one frame: c^-1(zm), and the covariance of c^-1 over
 * the unscented points zm +- sqrt(3) sigma e_i (the inverse is far from linear where theta is barely
 * observable); a point outside I falls back to the linearisation sigma^2 (L^T L)^-1. */
static int ekf_start(nav_servo *s, const double *zm, double sigma, double *q)
{
    double z[3], L[9], G[9], e[3], r[3], pts[6][3], h = sqrt(3.0) * sigma;
    int st = nav_estimate_frame(s, zm, q), ok = st == NAV_LAW_OK;
    if (!ok) return st;
    for (int k = 0; k < 6 && ok; ++k) {
        memcpy(z, zm, sizeof z);
        z[k / 2] += k % 2 ? -h : h;
        ok = nav_estimate_frame(s, z, pts[k]) == NAV_LAW_OK;
    }
    if (ok) {                             /* weights 1/6 on the six points, mean q (c^-1 of zm) */
        for (int i = 0; i < 9; ++i) {
            double acc = 0;
            for (int k = 0; k < 6; ++k) acc += (pts[k][i / 3] - q[i / 3]) * (pts[k][i % 3] - q[i % 3]);
            s->P[i] = acc / 6;
        }
        if (nav_det3(s->P) > 0) {
            add_flip_hypothesis(s, zm, sigma, q);
            return NAV_LAW_OK;
        }
    }
    nav_call(&s->work, navservo_interaction, q, s->model, NULL, z, L, NULL, NULL);
    nav_mat3_gram(L, G);
    for (int j = 0; j < 3; ++j) {
        for (int i = 0; i < 3; ++i) e[i] = sigma * sigma * (i == j);
        nav_solve3(G, e, r);
        for (int i = 0; i < 3; ++i) s->P[3 * i + j] = r[i];
    }
    add_flip_hypothesis(s, zm, sigma, q);
    return NAV_LAW_OK;
}

/* P = F P F^T for the unicycle's motion by d (sign +1) or back (-1): its arcs compose the pose with a motion fixed by
 * the commands, the camera's (onboard: q' = M q turns q's position by d_theta) or the base's (fixed: q' = q M,
 * whose position step turns with theta), so F = dq'/dq depends on d alone and a run of periods' is that of their
 * summed displacement. */
static void carry_covariance(nav_servo *s, const double *d, double sign)
{
    double F[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, Ft[9], FP[9], P[9] = {0};
    if (s->opt.camera == NAV_VIEW_ONBOARD)
        F[4] = F[8] = cos(d[0]), F[5] = -sin(sign * d[0]), F[7] = sin(sign * d[0]);
    else F[3] = -sign * d[2], F[6] = sign * d[1];
    nav_mat3_mul(F, s->P, FP);
    nav_mat3_transpose(F, Ft);
    nav_mat3_muladd(FP, Ft, P);
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) s->P[3 * i + j] = 0.5 * (P[3 * i + j] + P[3 * j + i]);
}

/* The filter's pose q of the frame brought to the present (nav_servo_present), with the unicycle's covariance. */
static void present_ekf(nav_servo *s, const double *since, const double *q, double *qh)
{
    nav_servo_present(s, since, q, qh);
    if (s->opt.plant != NAV_PLANT_UNICYCLE) return;
    double d[3] = {0, 0, 0};              /* the periods' displacements, as replayed */
    for (int j = 0; j < (int)s->opt.delay; ++j) for (int i = 0; i < 3; ++i) d[i] += s->moved[j][i];
    carry_covariance(s, d, 1);
}

/* An iterated extended Kalman filter on q with the known input: the servo moves the pose by the
 * model plant's displacement (predict grows the covariance by EKF_PROCESS^2 T I a period, the
 * unicycle's carried along its arc first); the measured image corrects it, z = c(q) + noise of the
 * assumed sigma, relinearised at each iterate (Gauss-Newton on the posterior), H = L = dz/dq at the
 * pose the frame saw (the pose now moved back, and the unicycle's covariance with it).  It starts
 * from one frame (ekf_start). */
static int estimate_ekf(nav_servo *s, const double *zm, const double *since, double *qh)
{
    double sigma = fmax(s->opt.noise, 1e-9), q0[3], qi[3], qlast[3], z[3], L[9], K[9], X[9];
    if (!s->have_pose || s->still > 0 || s->restart) {  /* at rest: n frames of one pose are one of sigma/sqrt(n) */
        if (!s->have_pose || s->restart) s->still = 0, s->restart = 0, memset(s->zsum, 0, sizeof s->zsum);
        double mean[3];
        for (int i = 0; i < 3; ++i) s->zsum[i] += zm[i];
        s->still++;
        for (int i = 0; i < 3; ++i) mean[i] = s->zsum[i] / s->still;
        int st = ekf_start(s, mean, sigma / sqrt((double)s->still), q0);
        present_ekf(s, since, q0, qh);
        return st;
    }
    for (int i = 0; i < 3; ++i) q0[i] = qi[i] = s->q[i] - since[i];
    int updated = 0;
    if (s->opt.plant == NAV_PLANT_UNICYCLE) carry_covariance(s, since, -1);    /* P of the pose the frame saw */
    for (int it = 0; it < EKF_ITERATIONS; ++it) {
        double r[3], Li[9], Ki[9], next[3], step = 0;
        nav_call(&s->work, navservo_interaction, qi, s->model, NULL, z, Li, NULL, NULL);
        if (!(isfinite(z[0]) && isfinite(z[1]) && isfinite(z[2]))) {   /* the iterate left V: keep the last */
            if (updated) memcpy(qi, qlast, sizeof qi);
            break;
        }
        memcpy(qlast, qi, sizeof qlast);
        ekf_gain(Li, s->P, sigma, Ki);
        double d[3] = {q0[0] - qi[0], q0[1] - qi[1], q0[2] - qi[2]}, Hd[3];
        nav_mat3_vec(Li, d, Hd);
        for (int i = 0; i < 3; ++i) r[i] = zm[i] - z[i] - Hd[i];    /* r = zm - c(qi) - H (q0 - qi) */
        memcpy(next, q0, sizeof next);
        nav_mat3_vecadd(Ki, r, next);                               /* next = q0 + K r */
        for (int i = 0; i < 3; ++i) step = fmax(step, fabs(next[i] - qi[i]));
        memcpy(qi, next, sizeof qi);
        memcpy(L, Li, sizeof L);
        memcpy(K, Ki, sizeof K);
        updated = 1;
        if (step <= 1e-12 * (1 + fabs(qi[1]) + fabs(qi[2]))) break;
    }
    if (updated) {
        double HP[9], KHP[9] = {0};       /* P = (I - K H) P, kept symmetric */
        nav_mat3_mul(L, s->P, HP);
        nav_mat3_muladd(K, HP, KHP);
        for (int i = 0; i < 9; ++i) X[i] = s->P[i] - KHP[i];
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) s->P[3 * i + j] = 0.5 * (X[3 * i + j] + X[3 * j + i]);
    }
    present_ekf(s, since, qi, qh);
    return NAV_LAW_OK;
}

static void predict_ekf(nav_servo *s)
{
    if (s->opt.plant == NAV_PLANT_UNICYCLE) carry_covariance(s, s->moved[0], 1);
    for (int i = 0; i < 3; ++i) s->P[4 * i] += EKF_PROCESS * EKF_PROCESS * s->opt.hold;
}

#define NAV_ESTIMATOR_ENTRY(name) {estimate_##name, predict_##name},
const nav_estimator NAV_ESTIMATORS[NAV_N_ESTIMATOR] = {NAV_ESTIMATOR_LIST(NAV_ESTIMATOR_ENTRY)};

/* A body in space: rotations (exp and log of SO(3)), the exact motion of a held twist, the pose error,
 * n x n solves, and the pose filter over camera frames of the sphere target.  A pose is the 12 values the
 * SE(3) generated functions take: R row-major, then p (the target frame in the camera frame). */
#include <string.h>
#include "nav.h"

void nav_rotation(const double *w, double *R)
{
    double K[9], K2[9], angle = nav_norm(w, 3), a, b;
    nav_skew(w, K);
    nav_mat3_mul(K, K, K2);
    if (angle < 1e-8) a = 1, b = 0.5;                      /* the series: I + K + K^2 / 2 */
    else a = sin(angle) / angle, b = (1 - cos(angle)) / (angle * angle);
    for (int i = 0; i < 9; ++i) R[i] = (i % 4 == 0) + a * K[i] + b * K2[i];
}

void nav_rotation_vector(const double *R, double *w)
{
    double s[3] = {R[7] - R[5], R[2] - R[6], R[3] - R[1]};      /* 2 sin(theta) u */
    double trace = R[0] + R[4] + R[8], angle = atan2(nav_norm(s, 3) / 2, (trace - 1) / 2);
    if (angle < 1e-8) {
        for (int i = 0; i < 3; ++i) w[i] = s[i] / 2;
        return;
    }
    if (angle < M_PI / 2) {
        for (int i = 0; i < 3; ++i) w[i] = angle / (2 * sin(angle)) * s[i];
        return;
    }
    /* R + R^T - (tr R - 1) I = 2 (1 - cos theta) u u^T: u from its largest column, signed as the skew part says */
    double S[9];
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) S[3 * i + j] = R[3 * i + j] + R[3 * j + i] - (i == j) * (trace - 1);
    int k = 0;
    for (int j = 1; j < 3; ++j) if (S[4 * j] > S[4 * k]) k = j;
    double axis[3] = {S[k], S[3 + k], S[6 + k]}, norm = nav_norm(axis, 3);
    double sign = axis[0] * s[0] + axis[1] * s[1] + axis[2] * s[2] < 0 ? -1 : 1;
    for (int i = 0; i < 3; ++i) w[i] = sign * angle * axis[i] / norm;
}

void nav_orthonormalize(double *R)
{
    for (int iteration = 0; iteration < NAV_ORTHONORMAL_ITERATIONS; ++iteration) {
        /* R^-T = cof(R) / det(R) */
        double d = nav_det3(R), C[9], change = 0;
        C[0] = R[4] * R[8] - R[5] * R[7], C[1] = R[5] * R[6] - R[3] * R[8], C[2] = R[3] * R[7] - R[4] * R[6];
        C[3] = R[2] * R[7] - R[1] * R[8], C[4] = R[0] * R[8] - R[2] * R[6], C[5] = R[1] * R[6] - R[0] * R[7];
        C[6] = R[1] * R[5] - R[2] * R[4], C[7] = R[2] * R[3] - R[0] * R[5], C[8] = R[0] * R[4] - R[1] * R[3];
        for (int i = 0; i < 9; ++i) {
            double next = (R[i] + C[i] / d) / 2;
            change = fmax(change, fabs(next - R[i]));
            R[i] = next;
        }
        if (!(change > 0x1p-52)) break;
    }
}

void nav_se3_held(const double *H, const double *u, double tau, double *out)
{
    double w[3] = {tau * u[3], tau * u[4], tau * u[5]}, turn[9];
    nav_rotation(w, turn);
    nav_mat3_mul(turn, H, out);
    for (int i = 0; i < 3; ++i) out[9 + i] = H[9 + i] + tau * u[i];
}

void nav_se3_held_rate(const double *H, const double *twist, const double *tau, double t, double *out, double *twist_out)
{
    /* w(s) = w + tau_w s: R(t) = exp([Omega]x) R, Omega = w t + tau_w t^2 / 2 - (w x tau_w) t^3 / 12 (Magnus) */
    const double *w = twist + 3, *a = tau + 3;
    double cross[3] = {w[1] * a[2] - w[2] * a[1], w[2] * a[0] - w[0] * a[2], w[0] * a[1] - w[1] * a[0]}, omega[3], turn[9];
    for (int i = 0; i < 3; ++i) omega[i] = w[i] * t + a[i] * t * t / 2 - cross[i] * t * t * t / 12;
    nav_rotation(omega, turn);
    nav_mat3_mul(turn, H, out);
    for (int i = 0; i < 3; ++i) out[9 + i] = H[9 + i] + twist[i] * t + tau[i] * t * t / 2;
    for (int i = 0; i < 6; ++i) twist_out[i] = twist[i] + tau[i] * t;
}

double nav_se3_error(const double *H, const double *goal, double radius)
{
    double trace = 0, d[3];
    for (int i = 0; i < 9; ++i) trace += H[i] * goal[i];             /* tr(R R*^T) */
    double angle = acos(fmin(1, fmax(-1, (trace - 1) / 2)));
    for (int i = 0; i < 3; ++i) d[i] = H[9 + i] - goal[9 + i];
    return fmax(angle, nav_norm(d, 3) / radius);
}

int nav_solve_n(int n, double *A, double *B, int m)
{
    for (int col = 0; col < n; ++col) {
        int pivot = col;
        for (int i = col + 1; i < n; ++i) if (fabs(A[n * i + col]) > fabs(A[n * pivot + col])) pivot = i;
        if (!(A[n * pivot + col] != 0)) return 0;
        if (pivot != col) {
            for (int j = 0; j < n; ++j) { double t = A[n * col + j]; A[n * col + j] = A[n * pivot + j]; A[n * pivot + j] = t; }
            for (int j = 0; j < m; ++j) { double t = B[m * col + j]; B[m * col + j] = B[m * pivot + j]; B[m * pivot + j] = t; }
        }
        for (int i = col + 1; i < n; ++i) {
            double f = A[n * i + col] / A[n * col + col];
            for (int j = col; j < n; ++j) A[n * i + j] -= f * A[n * col + j];
            for (int j = 0; j < m; ++j) B[m * i + j] -= f * B[m * col + j];
        }
    }
    for (int i = n - 1; i >= 0; --i)
        for (int j = 0; j < m; ++j) {
            double acc = B[m * i + j];
            for (int k = i + 1; k < n; ++k) acc -= A[n * i + k] * B[m * k + j];
            B[m * i + j] = acc / A[n * i + i];
        }
    for (int i = 0; i < n * m; ++i) if (!isfinite(B[i])) return 0;
    return 1;
}

/* ---- the pose filter ---------------------------------------------------------------- */

/* C = A B for A (r x k) and B (k x c), row-major; C must not be A or B. */
static void matmul(int r, int k, int c, const double *A, const double *B, double *C)
{
    for (int i = 0; i < r; ++i) for (int j = 0; j < c; ++j) {
        double acc = 0;
        for (int l = 0; l < k; ++l) acc += A[k * i + l] * B[c * l + j];
        C[c * i + j] = acc;
    }
}

/* C = A B^T for A (r x k) and B (c x k). */
static void matmul_t(int r, int k, int c, const double *A, const double *B, double *C)
{
    for (int i = 0; i < r; ++i) for (int j = 0; j < c; ++j) {
        double acc = 0;
        for (int l = 0; l < k; ++l) acc += A[k * i + l] * B[k * j + l];
        C[c * i + j] = acc;
    }
}

void nav_se3_filter_predict(nav_se3_filter *f, const double *u, double dt)
{
    if (!f->has) return;
    double H[12], F[36] = {0}, FP[36], q[6];
    memcpy(H, f->H, sizeof H);
    nav_se3_held(H, u, dt, f->H);
    double w[3] = {dt * u[3], dt * u[4], dt * u[5]}, turn[9];
    nav_rotation(w, turn);
    for (int i = 0; i < 3; ++i) {
        F[7 * i] = 1;
        for (int j = 0; j < 3; ++j) F[6 * (3 + i) + 3 + j] = turn[3 * i + j];
    }
    double e = f->motion_error * dt, vv = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    double ww = u[3] * u[3] + u[4] * u[4] + u[5] * u[5];
    for (int i = 0; i < 3; ++i) q[i] = e * e * vv, q[3 + i] = e * e * ww;
    matmul(6, 6, 6, F, f->P, FP);
    matmul_t(6, 6, 6, FP, F, f->P);
    for (int i = 0; i < 36; ++i) f->P[i] *= 1 + 1 / f->memory;
    for (int i = 0; i < 6; ++i) f->P[7 * i] += q[i];
    for (int i = 0; i < 6; ++i) if (!(f->P[7 * i] <= NAV_SE3_FORGET)) f->has = 0;     /* no knowledge left */
}

int nav_se3_filter_read(nav_work *work, const double *target, double noise, const double *zeta, double *H,
                        double *cov)
{
    double D[42], sigma[49] = {0}, DS[42];
    for (int i = 0; i < 7; ++i) if (!isfinite(zeta[i])) return 0;
    nav_call(work, navservo_se3_pose_from_image, zeta, target, NULL, H, D, NULL, NULL);
    for (int i = 0; i < 12; ++i) if (!isfinite(H[i])) return 0;
    for (int i = 0; i < 42; ++i) if (!isfinite(D[i])) return 0;
    double fs = target[0] * noise, across[2] = {-zeta[6], zeta[5]};    /* the tangent's angle moves tau across it */
    for (int i = 0; i < 5; ++i) sigma[8 * i] = i == 2 ? noise * noise : fs * fs;
    for (int i = 0; i < 2; ++i) for (int j = 0; j < 2; ++j) sigma[7 * (5 + i) + 5 + j] = noise * noise * across[i] * across[j];
    matmul(6, 7, 7, D, sigma, DS);
    matmul_t(6, 7, 6, DS, D, cov);
    for (int i = 0; i < 36; ++i) if (!isfinite(cov[i])) return 0;
    return 1;
}

int nav_se3_filter_update(nav_se3_filter *f, nav_work *work, const double *target, const double *zeta)
{
    double Hm[12], Rm[36];
    if (!nav_se3_filter_read(work, target, f->noise, zeta, Hm, Rm)) return 0;
    if (!f->has) {
        memcpy(f->H, Hm, sizeof Hm);
        memcpy(f->P, Rm, sizeof Rm);
        f->has = 1;
        return 1;
    }
    double y[6], E[9], S[36], X[36], K[36], d[6], A[36], AP[36], KR[36], P[36];
    for (int i = 0; i < 3; ++i) y[i] = Hm[9 + i] - f->H[9 + i];
    matmul_t(3, 3, 3, Hm, f->H, E);                               /* R_m R^T */
    nav_rotation_vector(E, y + 3);
    for (int i = 0; i < 36; ++i) S[i] = f->P[i] + Rm[i], X[i] = f->P[i];
    if (!nav_solve_n(6, S, X, 6)) return 0;                        /* X = (P + R_m)^-1 P, so K = P (P + R_m)^-1 = X^T */
    for (int i = 0; i < 6; ++i) for (int j = 0; j < 6; ++j) K[6 * i + j] = X[6 * j + i];
    matmul(6, 6, 1, K, y, d);
    double turn[9], R[9];
    nav_rotation(d + 3, turn);
    nav_mat3_mul(turn, f->H, R);
    memcpy(f->H, R, sizeof R);
    for (int i = 0; i < 3; ++i) f->H[9 + i] += d[i];
    for (int i = 0; i < 36; ++i) A[i] = (i % 7 == 0) - K[i];
    matmul(6, 6, 6, A, f->P, AP);                                 /* Joseph's form: stays symmetric, positive */
    matmul_t(6, 6, 6, AP, A, P);
    matmul(6, 6, 6, K, Rm, AP);
    matmul_t(6, 6, 6, AP, K, KR);
    for (int i = 0; i < 36; ++i) f->P[i] = P[i] + KR[i];
    return 1;
}

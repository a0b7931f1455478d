/* The servo's laws, one function each: the error signal e (and, second order, the
 * feedforward b) from the measured image zm, the estimated pose qh and the velocity qdot; the
 * loop makes the command u = -gain e (tau = -gain e - K_d qdot + b, second order).
 * The table follows LAWS in navservo/registry.py (NAV_LAW_LIST). */
#include <string.h>
#include "servo.h"


static int law_nf_paper(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e,
                        double *b);

/* the navigation function in the controller's metric (option "metric"); the image metric
 * G = L^T L + m(q) S (L = dz/dq, m(q) = nav_image_inertia, growing toward dV; nav_image_direction):
 * e = G^-1 J^T grad_z phi / (1 - phi) at the estimated pose; second order b = -G^-1 (J^T curv + plus)
 * (nav_image_drift), the mechanical system of kinetic energy q'^T G q' / 2 on the barrier potential, damped
 * more where it is fast (s->damping = nav_image_damping) and along the goal's stiff image directions
 * (s->brake = nav_image_brake); navservo's default */
static int law_nf(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e, double *b)
{
    nav_image_eval img;
    double x[6] = {qh[0], qh[1], qh[2], qdot[0], qdot[1], qdot[2]}, r[3];
    if (s->opt.metric == NAV_METRIC_IDENTITY) return law_nf_paper(s, zm, qh, qdot, e, b);
    (void)zm;
    s->evals++;
    s->certified = 1;
    if (!nav_image_at(&s->work, s->fn, x, s->model, s->goal, &img)) return NAV_LAW_UNUSABLE;
    double l = s->opt.metric_scale, plus[3];        /* G = L^T L + m diag(1, 1/l^2, 1/l^2) */
    int first = s->opt.plant != NAV_PLANT_SECOND_ORDER, stiffer = first ? s->boosts : 0;
    double m = nav_image_inertia(ldexp(s->opt.inertia, stiffer), ldexp(s->far_inertia, stiffer), img.phi);
    for (int i = 0; i < 3; ++i) r[i] = img.grad_z[i] / img.omp;
    nav_image_direction(img.L, m, l, r, NULL, e);
    nav_image_drift(img.L, s->far_inertia, img.phi, l, img.grad_z, qdot, plus);
    nav_image_direction(img.L, m, l, img.curv, plus, b);
    for (int i = 0; i < 3; ++i) b[i] = -b[i];
    double kinetic = nav_image_kinetic(img.L, m, l, qdot);
    s->damping = nav_image_damping(ldexp(s->opt.damping, first ? 0 : s->boosts), kinetic, s->opt.gain);
    s->energy = first ? nav_log_barrier(img.phi, img.omp) : s->opt.gain * nav_log_barrier(img.phi, img.omp) + kinetic;
    s->energy_jitter = 0;                 /* what NAV_SERVO_CONFIDENCE noise sigmas in each feature's image move U by */
    for (int i = 0; i < 3; ++i) s->energy_jitter += NAV_SERVO_CONFIDENCE * s->opt.noise * fabs(r[i]);
    if (s->opt.plant == NAV_PLANT_SECOND_ORDER)
        nav_image_brake(img.L, m, l, s->damping, s->damping_weights, img.omp, qdot, s->brake);
    return NAV_LAW_OK;
}

/* the navigation function in the paper's metric M = I: e = grad phi / (1 - phi) at the estimated pose */
static int law_nf_paper(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e,
                        double *b)
{
    double phi, omp, g[3];
    (void)zm, (void)qdot, (void)b;
    nav_call(&s->work, s->fn->eval, qh, s->model, s->goal, &phi, &omp, g, NULL);
    s->evals++;
    s->certified = 1;
    if (isnan(phi)) return NAV_LAW_UNUSABLE;
    for (int i = 0; i < 3; ++i) e[i] = g[i] / omp;
    return NAV_LAW_OK;
}

/* e = L^-1 (z - z*) for an interaction matrix L; NAV_LAW_SINGULAR where L is numerically singular. */
static int ibvs(nav_servo *s, const double *L, const double *zm, double *e)
{
    double r[3], scale = 0;
    s->evals++;
    for (int i = 0; i < 9; ++i) scale = fmax(scale, fabs(L[i]));
    if (!(fabs(nav_det3(L)) > 1e-12 * scale * scale * scale)) return NAV_LAW_SINGULAR;
    for (int i = 0; i < 3; ++i) r[i] = zm[i] - s->zstar[i];
    nav_solve3(L, r, e);
    return NAV_LAW_OK;
}

/* the model's interaction matrix L = dz/dq at q */
static void interaction(nav_servo *s, const double *q, double *L)
{
    double z[3];
    nav_call(&s->work, navservo_interaction, q, s->model, NULL, z, L, NULL, NULL);
}

/* IBVS with the current L(q^) */
static int law_ibvs_current(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e,
                            double *b)
{
    (void)qdot, (void)b;
    double L[9];
    interaction(s, qh, L);
    return ibvs(s, L, zm, e);
}

/* IBVS with the desired L(q^*) */
static int law_ibvs_desired(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e,
                            double *b)
{
    (void)qdot, (void)b;
    (void)qh;
    return ibvs(s, s->lstar, zm, e);
}

/* IBVS with the mean (L(q^) + L(q^*)) / 2 */
static int law_ibvs_mean(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e,
                         double *b)
{
    (void)qdot, (void)b;
    double L[9];
    interaction(s, qh, L);
    for (int i = 0; i < 9; ++i) L[i] = 0.5 * (L[i] + s->lstar[i]);
    return ibvs(s, L, zm, e);
}

/* PBVS: e = q^ - q^* (the angle modulo 2 pi) */
static int law_pbvs(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e,
                    double *b)
{
    (void)qdot, (void)b;
    (void)zm;
    for (int i = 0; i < 3; ++i) e[i] = qh[i] - s->qstar[i];
    e[0] = remainder(e[0], 2 * M_PI);
    return NAV_LAW_OK;
}

/* the polar law and nf-down drive the unicycle only (nav_unicycle_command) */
static int law_nf_down(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e, double *b)
{
    (void)s, (void)zm, (void)qh, (void)qdot, (void)e, (void)b;
    return NAV_LAW_UNUSABLE;
}

static int law_polar(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e, double *b)
{
    (void)s, (void)zm, (void)qh, (void)qdot, (void)e, (void)b;
    return NAV_LAW_UNUSABLE;
}

/* ---- the unicycle's laws: the command (v, omega, 0) itself ---- */

/* nf: the hybrid, in the mode s->across holds (across.c).  Mode down: u = -gain (B^T G B)^-1 B^T grad phi /
 * (1 - phi) (nav_unicycle_descent, the simulator's); across: u = r (sign w - s->across_descent d'), w and d' the
 * level set's and that direction's at unit speed (nav_level_direction), r = gain |B d| / (1 - phi), as the
 * simulator's (whose share of d' is NAV_ACROSS_DESCENT).  nf-down: mode down always.  Either way phi' <= 0 at qh. */
static int unicycle_nf(nav_servo *s, const double *qh, double *u)
{
    nav_plant_params pp = nav_servo_plant_params(s);
    nav_unicycle_metric m = {.image = s->opt.metric == NAV_METRIC_IMAGE, .inertia = s->opt.inertia,
                             .far_inertia = s->far_inertia, .scale = s->opt.metric_scale};
    double phi, omp, d[2], w[6];
    int hybrid = s->opt.law == NAV_LAW_NF;
    s->evals++;
    s->certified = 1;
    int st = nav_unicycle_descent(&s->work, s->fn, qh, s->model, s->goal, &m, &pp, &phi, &omp, d, w);
    s->seen_share = st > 0 ? w[5] : 1;
    s->seen_phi = phi;
    s->seen_omp = omp;
    if (st <= 0) return st == 0 ? NAV_LAW_UNUSABLE : NAV_LAW_SINGULAR;
    if (hybrid && s->across.mode == NAV_MODE_ACROSS) {
        double r = s->opt.gain / omp * w[4];
        u[0] = r * (s->across.sign * w[0] - s->across_descent * w[2]);
        u[1] = r * (s->across.sign * w[1] - s->across_descent * w[3]);
    } else {
        u[0] = -s->opt.gain * d[0] / omp;
        u[1] = -s->opt.gain * d[1] / omp;
    }
    return NAV_LAW_OK;
}

/* ibvs-current: u = -gain (L B)^+ (z - z*), L and B at the estimated pose (least squares: the image error's
 * part the admissible directions can move) */
static int unicycle_ibvs(nav_servo *s, const double *zm, const double *qh, double *u)
{
    nav_plant_params pp = nav_servo_plant_params(s);
    double L[9], B[6], M[6] = {0}, A[3] = {0}, b[2] = {0};
    interaction(s, qh, L);
    nav_unicycle_field(&pp, qh, B);
    s->evals++;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 2; ++j)
            for (int k = 0; k < 3; ++k) M[2 * i + j] += L[3 * i + k] * B[2 * k + j];
    for (int i = 0; i < 3; ++i) {
        double r = zm[i] - s->zstar[i];
        A[0] += M[2 * i] * M[2 * i], A[1] += M[2 * i] * M[2 * i + 1], A[2] += M[2 * i + 1] * M[2 * i + 1];
        b[0] += M[2 * i] * r, b[1] += M[2 * i + 1] * r;
    }
    double det = A[0] * A[2] - A[1] * A[1];
    if (!(det > NAV_ADMISSIBLE_CANCEL * A[0] * A[2] && isfinite(det))) return NAV_LAW_SINGULAR;
    u[0] = -s->opt.gain * (A[2] * b[0] - A[1] * b[1]) / det;
    u[1] = -s->opt.gain * (A[0] * b[1] - A[1] * b[0]) / det;
    return NAV_LAW_OK;
}

/* polar: the posture law on the base's pose relative to its goal pose, (heading psi, lateral b, forward a) from
 * the generated posture, in the goal's frame X = a (forward), Y = -b (to the left): rho = |(X, Y)|, alpha =
 * the goal's bearing from the heading, beta = -psi - alpha; v = k_rho rho, omega = k_alpha alpha + k_beta beta,
 * each angle in (-pi, pi]; where the goal is behind (|alpha| > pi/2) the base reverses: the same law for the
 * base turned around, v = -k_rho rho, alpha the goal's bearing from the heading psi + pi and beta its goal
 * heading (turned around too) relative to it, -psi - alpha (Corke, "Robotics, Vision and Control", driving to a
 * pose) */
static int unicycle_polar(nav_servo *s, const double *qh, double *u)
{
    nav_plant_params pp = nav_servo_plant_params(s);
    double p[3];
    nav_unicycle_posture(&pp, qh, s->qstar, p, NULL);
    s->evals++;
    double X = p[2], Y = -p[1], psi = p[0], rho = hypot(X, Y), v = NAV_POLAR_K_RHO * rho;
    double alpha = remainder(atan2(-Y, -X) - psi, 2 * M_PI);
    if (fabs(alpha) > M_PI / 2) {           /* backward: the bearing from psi + pi; beta's goal heading is pi */
        v = -v;
        alpha = remainder(atan2(-Y, -X) - psi - M_PI, 2 * M_PI);
    }
    double beta = remainder(-psi - alpha, 2 * M_PI);
    if (!(isfinite(v) && isfinite(alpha) && isfinite(beta))) return NAV_LAW_UNUSABLE;
    u[0] = s->opt.gain * v;
    u[1] = s->opt.gain * (NAV_POLAR_K_ALPHA * alpha + NAV_POLAR_K_BETA * beta);
    return NAV_LAW_OK;
}

int nav_unicycle_command(nav_servo *s, const double *zm, const double *qh, double *u)
{
    u[2] = 0;
    switch (s->opt.law) {
    case NAV_LAW_NF:
    case NAV_LAW_NF_DOWN: return unicycle_nf(s, qh, u);
    case NAV_LAW_IBVS_CURRENT: return unicycle_ibvs(s, zm, qh, u);
    case NAV_LAW_POLAR: return unicycle_polar(s, qh, u);
    default: return NAV_LAW_UNUSABLE;
    }
}

#define NAV_LAW_ENTRY(name) law_##name,
const nav_law_fn NAV_LAWS[NAV_N_LAW] = {NAV_LAW_LIST(NAV_LAW_ENTRY)};

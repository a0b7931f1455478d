/* The SE(3) camera loop: a pinhole camera watching the sphere target in the loop of one of several laws
 * (compare-se3).
 *
 * The body moves with the true camera and target; the law sees only the image, through its own model of them
 * (a wrong focal length reads the same pixels as other angles, nav_se3_as_model_reads), and reads its pose
 * from each frame (or from the pose filter over the frames).  Its goal is the image the true camera showed at
 * the goal pose, so a wrong model moves the law's path, not its end.
 */
#include <string.h>
#include "servo.h"

#define OPT(name) (p->o->name)
#define NAV_SE3_DIVERGED_AT 1e4           /* |p| beyond this many sphere radii is divergence */

/* The state (R, p) of the continuous loop to the integrator: the translation's three values are lengths. */
static const nav_dims SE3_STATE = {.nq = 6, .nt = 3, .nu = 6, .lengths = 7u << 9};

typedef struct {
    const nav_se3_problem *p;
    nav_work work;
    unsigned long long rng;               /* the noise stream */
} se3_ctx;

/* The true image of pose H (unmasked) and whether H is in V. */
static int sees(nav_work *work, const double *target, const double *H, double *zeta)
{
    double visible;
    nav_call(work, navservo_se3_image, H, target, NULL, zeta, &visible, NULL, NULL);
    return visible > 0.5;
}

/* IBVS's six features: s, beta, m and the tangent's image angle. */
static void features(const double *zeta, double *f)
{
    memcpy(f, zeta, 5 * sizeof *f);
    f[5] = atan2(zeta[6], zeta[5]);
}

void nav_se3_as_model_reads(const nav_se3_problem *p, double *zeta)
{
    double f = p->truth[0], fm = p->model[0];
    for (int i = 0; i < 7; ++i) if (!isfinite(zeta[i])) return;
    if (f == fm) return;
    double radial = hypot(zeta[0], zeta[1]), theta = atan(radial / f), beta = zeta[2];
    double near = atan(f * tan(theta - beta) / fm), far = atan(f * tan(theta + beta) / fm);
    double theta_m = (near + far) / 2, reach = fm * tan(theta_m);
    zeta[0] = radial > 0 ? zeta[0] / radial * reach : 0;
    zeta[1] = radial > 0 ? zeta[1] / radial * reach : 0;
    zeta[2] = (far - near) / 2;
}

int nav_se3_read(nav_work *work, const nav_se3_problem *p, const double *zeta, double *H)
{
    double mu[7];
    for (int i = 0; i < 7; ++i) if (!isfinite(zeta[i])) return 0;
    nav_call(work, navservo_se3_model_from_image, zeta, p->model, NULL, mu, NULL, NULL, NULL);
    nav_call(work, navservo_se3_pose_from_model, mu, p->model, NULL, H, NULL, NULL, NULL);
    for (int i = 0; i < NAV_SE3_POSE; ++i) if (!isfinite(H[i])) return 0;
    return 1;
}

/* phi of the model at pose H (NaN outside V), and its law's outputs. */
static double law_at(nav_work *work, const nav_se3_problem *p, const double *H, double *omp, double *grad, double *u)
{
    double phi, omp_, grad_[6], u_[6];
    nav_call(work, navservo_se3_law, H, p->model, p->goal_input, &phi, omp ? omp : &omp_, grad ? grad : grad_,
             u ? u : u_);
    return phi;
}

/* The twist u scaled down whole (its direction kept) to the options' vmax and wmax. */
static void limit(const nav_se3_problem *p, double *u)
{
    double v = nav_norm(u, 3), w = nav_norm(u + 3, 3), s = 1;
    if (OPT(vmax) > 0 && v > OPT(vmax)) s = OPT(vmax) / v;
    if (OPT(wmax) > 0 && w * s > OPT(wmax)) s = OPT(wmax) / w;
    if (s < 1) for (int i = 0; i < 6; ++i) u[i] *= s;
}

static int law_twist(nav_work *work, const nav_se3_problem *p, const double *H, const double *zeta, double *u);

int nav_se3_command(nav_work *work, const nav_se3_problem *p, const double *H, const double *zeta, double *u)
{
    if (!law_twist(work, p, H, zeta, u)) return 0;
    for (int i = 0; i < 6; ++i) if (!isfinite(u[i])) return 0;
    limit(p, u);
    return 1;
}

/* The law's own twist, before the limits. */
static int law_twist(nav_work *work, const nav_se3_problem *p, const double *H, const double *zeta, double *u)
{
    const double *G = p->model_goal;
    switch (OPT(law)) {
    case NAV_SE3_LAW_PBVS: {
        double E[9], R[9], Gt[9];
        nav_mat3_transpose(G, Gt);
        memcpy(R, H, sizeof R);
        nav_mat3_mul(R, Gt, E);
        for (int i = 0; i < 3; ++i) u[i] = -(H[9 + i] - G[9 + i]);
        nav_rotation_vector(E, u + 3);
        for (int i = 3; i < 6; ++i) u[i] = -u[i];
        return 1;
    }
    case NAV_SE3_LAW_NF:
    case NAV_SE3_LAW_NF_PAPER: {
        double omp, grad[6];
        law_at(work, p, H, &omp, grad, u);
        if (OPT(law) == NAV_SE3_LAW_NF_PAPER) for (int i = 0; i < 6; ++i) u[i] = -grad[i] / omp;
        for (int i = 0; i < 6; ++i) if (!isfinite(u[i])) return 0;
        return 1;
    }
    default: {                            /* IBVS: u = -L^-1 (f - f*), L at the pose, at the goal, or their mean */
        double f[6], fstar[6], e[6], L[36], Lstar[36];
        features(zeta, f);
        features(p->taught, fstar);
        for (int i = 0; i < 6; ++i) e[i] = f[i] - fstar[i];
        e[5] = remainder(e[5], 2 * M_PI);
        if (OPT(law) != NAV_SE3_LAW_IBVS_DESIRED) nav_call(work, navservo_se3_interaction, H, p->model, NULL, f, L, NULL, NULL);
        if (OPT(law) != NAV_SE3_LAW_IBVS_CURRENT)
            nav_call(work, navservo_se3_interaction, G, p->model, NULL, fstar, Lstar, NULL, NULL);
        for (int i = 0; i < 36; ++i)
            L[i] = OPT(law) == NAV_SE3_LAW_IBVS_CURRENT ? L[i] : OPT(law) == NAV_SE3_LAW_IBVS_DESIRED ? Lstar[i]
                   : (L[i] + Lstar[i]) / 2;
        for (int i = 0; i < 36; ++i) if (!isfinite(L[i])) return 0;
        if (!nav_solve_n(6, L, e, 1)) return 0;
        for (int i = 0; i < 6; ++i) u[i] = -e[i];
        return 1;
    }
    }
}

void nav_se3_certify(nav_work *work, const nav_se3_problem *p, const double *H, double period, double *u)
{
    int substeps = nav_substeps((double)OPT(substeps));
    double phi0 = law_at(work, p, H, NULL, NULL, NULL), Hs[NAV_SE3_POSE], zeta[7];
    for (int halving = 0; halving < NAV_SE3_HALVINGS; ++halving) {
        int inside = 1;
        for (int j = 1; j <= substeps && inside; ++j) {
            nav_se3_held(H, u, period * j / substeps, Hs);
            inside = sees(work, p->model, Hs, zeta);
        }
        if (inside && law_at(work, p, Hs, NULL, NULL, NULL) <= phi0) return;
        for (int i = 0; i < 6; ++i) u[i] /= 2;
    }
    memset(u, 0, 6 * sizeof *u);
}

/* The second-order law at (H, twist): the energy (NaN outside V) and, if tau, the rate. */
static double energy_at(nav_work *work, const nav_se3_problem *p, const double *goal2, const double *H,
                        const double *twist, double *tau)
{
    double y[NAV_SE3_POSE + 6], phi, energy, tau_[6];
    memcpy(y, H, NAV_SE3_POSE * sizeof *y);
    memcpy(y + NAV_SE3_POSE, twist, 6 * sizeof *y);
    nav_call(work, navservo_se3_second_order, y, p->model, goal2, &phi, &energy, tau ? tau : tau_, NULL);
    return energy;
}

/* Whether holding tau a period from (H, twist) keeps the model's body in V, ends with the energy at most e0, and
 * can brake in V from there. */
static int holds_rate(nav_work *work, const nav_se3_problem *p, const double *goal2, const double *H,
                      const double *twist, const double *tau, double period, double e0)
{
    int substeps = nav_substeps((double)OPT(substeps));
    double Hs[NAV_SE3_POSE], ws[6], Hb[NAV_SE3_POSE], zeta[7];
    for (int j = 1; j <= substeps; ++j) {
        nav_se3_held_rate(H, twist, tau, period * j / substeps, Hs, ws);
        if (!sees(work, p->model, Hs, zeta)) return 0;
    }
    if (!(energy_at(work, p, goal2, Hs, ws, NULL) <= e0)) return 0;
    for (int j = 1; j <= substeps; ++j) {           /* braking at constant deceleration: the twist's own path */
        nav_se3_held(Hs, ws, period / 2 * j / substeps, Hb);
        if (!sees(work, p->model, Hb, zeta)) return 0;
    }
    return 1;
}

int nav_se3_rate(nav_work *work, const nav_se3_problem *p, const double *goal2, const double *H, const double *twist,
                 double period, double *tau)
{
    double law[6], stop[6];
    for (int i = 0; i < 6; ++i) stop[i] = -twist[i] / period;
    double e0 = energy_at(work, p, goal2, H, twist, law);
    int defined = isfinite(e0);
    for (int i = 0; i < 6; ++i) defined &= isfinite(law[i]);
    memcpy(tau, stop, sizeof stop);
    if (!defined) return -1;
    for (int halving = 0; halving < NAV_SE3_HALVINGS; ++halving) {
        double s = ldexp(1.0, -halving), cand[6];
        for (int i = 0; i < 6; ++i) cand[i] = s * law[i] + (1 - s) * stop[i];
        if (holds_rate(work, p, goal2, H, twist, cand, period, e0)) { memcpy(tau, cand, sizeof cand); return 1; }
    }
    return 0;
}

/* What the true camera shows at H, noisy (the options' sigma), as the law's model reads it. */
static void frame(se3_ctx *c, const double *H, double *zeta)
{
    const nav_se3_problem *p = c->p;
    sees(&c->work, p->truth, H, zeta);
    double noise = OPT(noise), f = p->truth[0];
    if (noise > 0) {
        static const int at[4] = {0, 1, 3, 4};
        for (int i = 0; i < 4; ++i) zeta[at[i]] += f * noise * nav_normal(&c->rng);
        zeta[2] += noise * nav_normal(&c->rng);
        double angle = atan2(zeta[6], zeta[5]) + noise * nav_normal(&c->rng);
        zeta[5] = cos(angle), zeta[6] = sin(angle);
    }
    nav_se3_as_model_reads(p, zeta);
}

static void finish(const se3_ctx *c, double *res, int reason, double t, const double *H, double path, long steps)
{
    memset(res, 0, NAV_N_CMP_RES * sizeof *res);
    res[NAV_CMP_RES_REASON] = reason;
    res[NAV_CMP_RES_T] = t;
    res[NAV_CMP_RES_ERROR] = nav_se3_error(H, c->p->goal_q, c->p->run->scale);
    res[NAV_CMP_RES_PATH_LENGTH] = path;
    res[NAV_CMP_RES_STEPS] = (double)steps;
    for (int i = 0; i < 3; ++i) res[NAV_CMP_RES_X0 + i] = H[9 + i];           /* the end: p, then theta u */
    nav_rotation_vector(H, res + NAV_CMP_RES_X3);
}

/* d(R, p)/dt under the law's twist at the exact image (a nav_rhs_fn): left view outside V or where the model reads
 * no pose, singular where the law is not defined. */
static int rhs(void *ctx, const double *y, double *dy)
{
    se3_ctx *c = ctx;
    double zeta[7], H[NAV_SE3_POSE], u[6], K[9];
    if (!sees(&c->work, c->p->truth, y, zeta)) return NAV_END_LEFT_VIEW;
    nav_se3_as_model_reads(c->p, zeta);
    if (!nav_se3_read(&c->work, c->p, zeta, H)) return NAV_END_LEFT_VIEW;
    if (!nav_se3_command(&c->work, c->p, H, zeta, u)) return NAV_END_SINGULAR;
    nav_skew(u + 3, K);
    nav_mat3_mul(K, y, dy);
    memcpy(dy + 9, u, 3 * sizeof *u);
    return 0;
}

static int diverged(const double *H)
{
    for (int i = 0; i < NAV_SE3_POSE; ++i) if (!(fabs(H[i]) < NAV_SE3_DIVERGED_AT)) return 1;
    return 0;
}

static void run_continuous(se3_ctx *c, double *y, double *res)
{
    const nav_se3_problem *p = c->p;
    const nav_run_limits *run = p->run;
    double k[7][NAV_MAX_X] = {{0}}, yn[NAV_MAX_X], zeta[7], err, t = 0, h = run->h0, path = 0;
    long steps = 0;
    int s = rhs(c, y, k[0]), blocked = NAV_END_LEFT_VIEW;
    for (;;) {
        if (nav_se3_error(y, p->goal_q, run->scale) <= run->tol) { finish(c, res, NAV_END_CONVERGED, t, y, path, steps); return; }
        if (s) { finish(c, res, NAV_END_SINGULAR, t, y, path, steps); return; }
        if (diverged(y)) { finish(c, res, NAV_END_DIVERGED, t, y, path, steps); return; }
        if (t >= run->t_max) { finish(c, res, NAV_END_TIME_LIMIT, t, y, path, steps); return; }
        if (steps >= run->max_steps) { finish(c, res, NAV_END_STEP_LIMIT, t, y, path, steps); return; }
        h = fmin(h, run->t_max - t);
        int failed = nav_dopri5_step(rhs, c, &SE3_STATE, NAV_SE3_POSE, y, k, h, run->atol, run->rtol, run->scale, yn,
                                     &err, NULL);
        if (failed) blocked = failed, h *= 0.25;          /* a stage left V or met a singular law */
        else if (!(err <= 1)) h *= nav_shrink(err, 5);
        else {
            nav_orthonormalize(yn);
            if (sees(&c->work, p->truth, yn, zeta)) {
                double d[3] = {yn[9] - y[9], yn[10] - y[10], yn[11] - y[11]};
                path += nav_norm(d, 3);
                memcpy(y, yn, NAV_SE3_POSE * sizeof *y);
                t += h;
                ++steps;
                s = rhs(c, y, k[0]);                      /* at the orthonormal pose */
                h *= nav_grow(err, 5);
            } else blocked = NAV_END_LEFT_VIEW, h *= 0.5;    /* accurate, but it left V: shorten */
        }
        if (h < 1e-12 * fmax(1, t)) { finish(c, res, blocked, t, y, path, steps); return; }   /* what stopped it */
    }
}

/* Sampled: a frame each period reaching the servo delay periods late (its timestamp the time it was taken);
 * the servo's twist held one period, exactly, with V checked at substeps points. */
static void run_sampled(se3_ctx *c, double *H, double *res)
{
    const nav_se3_problem *p = c->p;
    const nav_run_limits *run = p->run;
    int delay = (int)OPT(delay), substeps = nav_substeps((double)OPT(substeps));
    double T = OPT(hold), t = 0, path = 0, frames[NAV_SERVO_MAX_DELAY + 1][7], Hs[NAV_SE3_POSE], zeta[7], u[6];
    long steps = 0, within = 0, need = (long)fmax(1, fmin(nearbyint(OPT(settle) / T), 1e9));
    nav_se3_servo servo;
    nav_se3_servo_setup(&servo, p->o, p->model, p->model_goal, p->goal_input, p->taught);   /* checked options */
    frame(c, H, frames[0]);
    for (int j = 1; j <= delay; ++j) memcpy(frames[j], frames[0], sizeof frames[0]);
    for (;;) {
        double error = nav_se3_error(H, p->goal_q, run->scale);
        if (error <= run->tol) {
            if (++within >= need) { finish(c, res, NAV_END_CONVERGED, t - (double)(need - 1) * T, H, path, steps); return; }
        } else within = 0;
        if (diverged(H)) { finish(c, res, NAV_END_DIVERGED, t, H, path, steps); return; }
        if (t >= run->t_max) { finish(c, res, NAV_END_TIME_LIMIT, t, H, path, steps); return; }
        if (steps >= run->max_steps) { finish(c, res, NAV_END_STEP_LIMIT, t, H, path, steps); return; }
        int finite = 1;                   /* a frame with no finite reading (nothing detected) is no frame */
        for (int i = 0; i < 7; ++i) finite = finite && isfinite(frames[0][i]);
        int s = nav_se3_servo_step(&servo, finite ? frames[0] : NULL, t - delay * T, NULL, u);
        if (s == NAV_SERVO_SINGULAR) { finish(c, res, NAV_END_SINGULAR, t, H, path, steps); return; }
        for (int j = 1; j <= substeps; ++j) {
            nav_se3_held(H, u, T * j / substeps, Hs);
            if (!sees(&c->work, p->truth, Hs, zeta)) {
                finish(c, res, NAV_END_LEFT_VIEW, t + T * j / substeps, Hs, path, steps);
                return;
            }
        }
        path += T * nav_norm(u, 3);
        nav_orthonormalize(Hs);
        memcpy(H, Hs, sizeof Hs);
        t += T;
        ++steps;
        for (int j = 0; j < delay; ++j) memcpy(frames[j], frames[j + 1], sizeof frames[j]);
        frame(c, H, frames[delay]);
    }
}

const char *nav_se3_check(const nav_se3_loop_options *o)
{
    if (!((unsigned)o->law < NAV_N_SE3_LAW)) return "law: not one of SE3_LAWS";
    if (!((unsigned)o->estimator < NAV_N_ESTIMATOR)) return "estimator: not one of ESTIMATORS";
    if (!(o->hold >= 0 && o->hold < INFINITY)) return "hold: must be 0 (continuous) or a positive period";
    if (o->delay < 0 || o->delay > NAV_SERVO_MAX_DELAY) return "delay: must be 0..NAV_SERVO_MAX_DELAY frames";
    if (o->delay > 0 && !(o->hold > 0)) return "delay: needs a camera period (hold > 0)";
    if (!(o->noise >= 0 && o->noise < INFINITY)) return "noise: must be finite and >= 0";
    if (!(o->filter_noise > 0 && o->filter_noise < INFINITY)) return "filter_noise: must be positive";
    if (!(o->motion_error > 0 && o->motion_error < INFINITY)) return "motion_error: must be positive";
    if (!(o->memory > 0 && o->memory < INFINITY)) return "memory: must be positive";
    if (o->substeps < 1 || o->substeps > NAV_MAX_SUBSTEPS) return "substeps: must be 1..NAV_MAX_SUBSTEPS";
    if (!(o->settle >= 0 && o->settle < INFINITY)) return "settle: must be finite and >= 0";
    if (!(o->vmax >= 0 && o->vmax < INFINITY)) return "vmax: must be finite and >= 0 (0: no limit)";
    if (!(o->wmax >= 0 && o->wmax < INFINITY)) return "wmax: must be finite and >= 0 (0: no limit)";
    return NULL;
}

void nav_se3_camera_loop(const nav_se3_problem *p, const double *x0, double *res)
{
    se3_ctx c = {.p = p, .rng = (unsigned long long)x0[NAV_SE3_POSE]};
    double H[NAV_MAX_X] = {0}, zeta[7];
    memcpy(H, x0, NAV_SE3_POSE * sizeof *x0);
    if (!sees(&c.work, p->truth, H, zeta)) finish(&c, res, NAV_END_LEFT_VIEW, 0, H, 0, 0);
    else if (OPT(hold) > 0) run_sampled(&c, H, res);
    else run_continuous(&c, H, res);
}

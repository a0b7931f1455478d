/* The closed-loop simulator of a navigation function: the whole trajectory runs here,
 * calling the generated function directly (no Python per step).
 *
 * Laws, metric "identity" (the paper's): u = -gain s grad phi (first order; s = 1, or
 * 1 / (1 - phi) for the barrier flow; |u| saturated at vmax), tau = -gain grad phi - K_d qdot
 * (second order; the barrier flow rescales the whole field by 1 / (1 - phi): same orbits, a
 * clock that does not crawl near dV).  Metric "image" (M = G^-1, G = L^T L + m S, L = dz/dq,
 * m the inertia, S = diag(1, 1/l^2, 1/l^2) for the body's scale l): u = -gain s G^-1 grad phi
 * (first order: nearly z' = -gain s grad_z phi), or the damped mechanical system of kinetic
 * energy q'^T G q' / 2 = |z'|^2 / 2 + m |q'|_l^2 / 2 on
 * the potential gain U, tau = -G^-1 J^T (gain s grad_z phi + curv) - K_d' q' (second order; K_d'
 * = K_d (1 + 4 T / gain) grows with the kinetic energy T, nav_image_damping),
 * whose energy gain U + q'^T G q' / 2, U = phi (exact) or -log(1 - phi) (barrier), never
 * increases; time is physical.
 * Continuous control: DOPRI5; for the first order, ROS2 with the exact Jacobian once DOPRI5
 * reports stiffness; for the second-order barrier flow, ROS2 where its damping K_d / (1 - phi)
 * is stiff.  A step is accepted only if every stage lies in V (the generated function is NaN
 * outside V) and phi (first order; judged with 1 - phi where phi is near 1) or the energy
 * phi + |qdot|^2 / 2 (second order) does not increase: every accepted state is in V.
 * Sampled control: a zero-order hold of period `hold`, integrated exactly, checked for
 * visibility at `substeps` points of each period.
 */
#include <float.h>
#include <string.h>
#include "nav.h"

typedef struct {
    const nav_navfn *fn;
    const double *geometry, *goal;
    const nav_sim_options *o;
    const nav_run_limits *run;
    const nav_plant *plant;
    nav_plant_params pp;              /* the plant's parameters (the unicycle's camera and mount) */
    const nav_dims *dims;             /* the plant's: the planar body's, with nu = 2 for the unicycle */
    nav_limits limits;
    long evals;
    double phi, omp, kin;             /* at the last state the law saw; kin: the kinetic part of the energy */
    double J[9], Jn[9];               /* first order, implicit: the field's Jacobian at x, and at the new state */
    double ros2_s;                    /* second order, stiff: 1 / (1 - phi) frozen over the step */
    double far_inertia;               /* the image law's inertia toward dV (nav_far_inertia at the goal) */
    double damping_weights[3];        /* its damping of each image velocity (nav_damping_weights) */
    int singular;                     /* the unicycle's law met a numerically singular B^T G B: the run ends */
    int hybrid;                       /* the kinematic unicycle's hybrid: its mode switches (unicycle_law) */
    nav_across across;                /* its mode (mode down alone otherwise) */
    double share;                     /* the share of the gradient the base can follow, at the last state seen */
    double rest_share;                /* > 0: the run ends (stalled) once the share is below it */
    nav_work work;
} sim_ctx;

/* phi, 1 - phi and grad phi at q (and the Hessian if hess != NULL); 0 outside V. */
static int nav_at(sim_ctx *c, const double *q, double *phi, double *omp, double *grad, double *hess)
{
    nav_call(&c->work, hess ? c->fn->evalh : c->fn->eval, q, c->geometry, c->goal, phi, omp, grad, hess);
    c->evals++;
    return !isnan(*phi);
}

static int second_order(const sim_ctx *c) { return c->o->plant == NAV_PLANT_SECOND_ORDER; }
/* The second-order base (a unicycle with mass and rotational inertia, driven by force and torque). */
static int base_dynamics(const sim_ctx *c) { return c->o->plant == NAV_PLANT_UNICYCLE_SECOND_ORDER; }
static int unicycle(const sim_ctx *c) { return c->o->plant == NAV_PLANT_UNICYCLE || base_dynamics(c); }
/* Whether the state has a velocity part: the planar body's qdot, or the base's (v, omega). */
static int has_velocity(const sim_ctx *c) { return second_order(c) || base_dynamics(c); }
/* The second-order base's dimensions (the kinematic unicycle's are NAV_UNICYCLE): its state
 * x = (q, v, omega, 0), whose forward speed is a length's rate and turn rate an angle's. */
static const nav_dims UNICYCLE_BASE = {3, 2, 2, (1u << 1) | (1u << 2) | (1u << 3)};
static int barrier(const sim_ctx *c) { return c->o->flow == NAV_FLOW_BARRIER; }
static int image_metric(const sim_ctx *c) { return c->o->metric == NAV_METRIC_IMAGE; }
/* The second-order barrier flow of the identity metric runs on its own clock (field rescaled). */
static int rescaled(const sim_ctx *c) { return second_order(c) && barrier(c) && !image_metric(c); }

static void saturate(const sim_ctx *c, double *u)
{
    nav_limit(u, c->dims->nu, c->o->vmax);
}

/* The second-order base's law: (force, torque) = -gain U'(phi) B^T grad phi - K_d (v, I omega), U = phi (exact)
 * or -log(1 - phi) (barrier): its energy E = gain U + (v^2 + I omega^2) / 2 changes at -K_d (v^2 + I omega^2)
 * <= 0, so phi stays below the level E(0) bounds (navservo verify, claim 11).  u = (force, torque, 0). */
static int control_base(sim_ctx *c, const double *x, double *u, double *phi, double *omp)
{
    double g[3], B[6], I = c->pp.inertia;
    if (!nav_at(c, x, phi, omp, g, NULL)) return 0;
    nav_unicycle_field(&c->pp, x, B);
    double s = barrier(c) ? c->o->gain / *omp : c->o->gain;
    c->kin = 0.5 * (x[3] * x[3] + I * x[4] * x[4]);
    u[0] = -s * (B[0] * g[0] + B[2] * g[1] + B[4] * g[2]) - c->o->damping * x[3];
    u[1] = -s * (B[1] * g[0] + B[3] * g[1] + B[5] * g[2]) - c->o->damping * I * x[4];
    u[2] = 0;
    return 1;
}

/* The hybrid may still set out across (it has tries left): mode down turns where phi <= its level, or where the
 * share of the gradient the base can follow is small (it nears a rest point short of the goal: also after a
 * crossing, whose bisection ends near the manifold, not on it). */
static int armed(const sim_ctx *c) { return c->hybrid && nav_across_armed(&c->across); }

/* The unicycle's law.  Mode down: the navigation function's metric gradient projected on the admissible
 * directions, u = -gain s (B^T G B)^-1 B^T grad phi (nav_admissible_direction; G the image metric, or I; s as
 * the first-order law's), so phi' = -gain s |B^T grad phi|^2 <= 0 (weighted by (B^T G B)^-1): the features
 * never leave the view, but the base stops wherever grad phi is normal to its admissible plane, not only at
 * the goal (Lopes & Koditschek 2003).  Mode across (the hybrid's): u = r (sign w - NAV_ACROSS_DESCENT d'),
 * w and d' the level set's and d's directions at unit speed (nav_level_direction), r = gain s |B d| the down
 * command's speed: phi' = -NAV_ACROSS_DESCENT r (B^T grad phi) . d / |B d| <= 0 as well.
 * u = (v, omega, 0). */
static int control_unicycle(sim_ctx *c, const double *x, double *u, double *phi, double *omp)
{
    nav_unicycle_metric m = {.image = image_metric(c), .inertia = c->o->inertia, .far_inertia = c->far_inertia,
                             .scale = c->run->scale};
    double d[2], w[6];
    int across = c->across.mode == NAV_MODE_ACROSS, directions = across || armed(c) || c->rest_share > 0;
    c->evals++;
    int st = nav_unicycle_descent(&c->work, c->fn, x, c->geometry, c->goal, &m, &c->pp, phi, omp, d,
                                  directions ? w : NULL);
    c->share = directions && st > 0 ? w[5] : 1;
    if (st < 0) {
        c->singular = 1;
        u[0] = u[1] = u[2] = NAN;
    }
    if (st <= 0) return 0;
    double s = barrier(c) ? c->o->gain / *omp : c->o->gain;
    if (across) {
        double r = s * w[4];
        u[0] = r * (c->across.sign * w[0] - NAV_ACROSS_DESCENT * w[2]);
        u[1] = r * (c->across.sign * w[1] - NAV_ACROSS_DESCENT * w[3]);
    } else {
        u[0] = -s * d[0];
        u[1] = -s * d[1];
    }
    u[2] = 0;
    saturate(c, u);
    return 1;
}

/* The image-metric law at x = (q, qdot), G = L^T L + m(q) S (nav_image_direction, nav_image_inertia):
 * u = -G^-1 (J^T (gain s grad_z phi [+ curv]) [+ plus]) [+ brake] ([]: second order; plus of
 * nav_image_drift): the mechanical system of kinetic energy q'^T G q' / 2, braked by nav_image_brake with
 * K_d' = nav_image_damping. */
static int control_image(sim_ctx *c, const double *x, double *u, double *phi, double *omp)
{
    nav_image_eval e;
    double r[3], d[3], plus[3];
    c->evals++;
    if (!nav_image_at(&c->work, c->fn, x, c->geometry, c->goal, &e)) { *phi = *omp = NAN; return 0; }
    *phi = e.phi;
    *omp = e.omp;
    double scale = barrier(c) ? c->o->gain / e.omp : c->o->gain;
    for (int i = 0; i < 3; ++i) r[i] = scale * e.grad_z[i] + (second_order(c) ? e.curv[i] : 0);
    double m = nav_image_inertia(c->o->inertia, c->far_inertia, e.phi);
    if (second_order(c)) nav_image_drift(e.L, c->far_inertia, e.phi, c->run->scale, e.grad_z, x + 3, plus);
    nav_image_direction(e.L, m, c->run->scale, r, second_order(c) ? plus : NULL, d);
    for (int i = 0; i < 3; ++i) u[i] = -d[i];
    if (second_order(c)) {
        c->kin = nav_image_kinetic(e.L, m, c->run->scale, x + 3);
        double damping = nav_image_damping(c->o->damping, c->kin, c->o->gain), brake[3];
        nav_image_brake(e.L, m, c->run->scale, damping, c->damping_weights, e.omp, x + 3, brake);
        for (int i = 0; i < 3; ++i) u[i] += brake[i];
    } else {
        saturate(c, u);
    }
    return 1;
}

/* The commanded velocity (first order) or torque (second order) at state x = (q, qdot). */
static int control(sim_ctx *c, const double *x, double *u, double *phi, double *omp)
{
    if (base_dynamics(c)) return control_base(c, x, u, phi, omp);
    if (unicycle(c)) return control_unicycle(c, x, u, phi, omp);
    if (image_metric(c)) return control_image(c, x, u, phi, omp);
    double g[3];
    c->kin = 0.5 * (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
    if (!nav_at(c, x, phi, omp, g, NULL)) return 0;
    double scale = c->o->gain;
    if (!second_order(c) && barrier(c)) scale /= *omp;          /* barrier flow: -grad phi / (1 - phi) */
    for (int i = 0; i < 3; ++i) u[i] = -scale * g[i];
    if (second_order(c)) {
        for (int i = 0; i < 3; ++i) u[i] -= c->o->damping * x[3 + i];
    } else {
        saturate(c, u);
    }
    return 1;
}

/* dx/dt of the continuous loop (a nav_rhs_fn). */
static int rhs(void *ctx, const double *x, double *dx)
{
    sim_ctx *c = ctx;
    double u[3];
    if (!control(c, x, u, &c->phi, &c->omp)) return NAV_END_LEFT_VIEW;
    c->plant->flow(c->dims, &c->pp, x, u, dx);
    if (rescaled(c)) for (int i = 0; i < 6; ++i) dx[i] *= 1.0 / c->omp;
    return 0;
}

/* The first-order field f = -gain s grad phi and its Jacobian J = -gain (s H + s^2 grad grad^T
 * [barrier]) into c->Jn (a nav_rhs_fn, the last stage of the implicit step). */
static int field_and_jacobian(void *ctx, const double *x, double *f)
{
    sim_ctx *c = ctx;
    double g[3], H[9];
    if (!nav_at(c, x, &c->phi, &c->omp, g, H)) return NAV_END_LEFT_VIEW;
    double s = barrier(c) ? 1 / c->omp : 1;
    for (int i = 0; i < 3; ++i) {
        f[i] = -c->o->gain * s * g[i];
        for (int j = 0; j < 3; ++j)
            c->Jn[3 * i + j] = -c->o->gain * (s * H[3 * i + j] + (barrier(c) ? s * s * g[i] * g[j] : 0));
    }
    if (c->o->vmax > 0) {             /* saturation scales f; J is kept as a W-matrix */
        double n = nav_norm(f, 3);
        if (n > c->o->vmax) for (int i = 0; i < 3; ++i) f[i] *= c->o->vmax / n;
    }
    return 0;
}

/* (I - gh J) k = r with the exact Jacobian J of the first-order field (a nav_solve_fn). */
static void solve_first(void *ctx, double gh, const double *r, double *k)
{
    sim_ctx *c = ctx;
    double W[9];
    for (int i = 0; i < 9; ++i) W[i] = (i % 4 == 0) - gh * c->J[i];
    nav_solve3(W, r, k);
}

/* (I - gh A) k = r for the stiff part A = s [[0, I], [0, -K_d I]] of the rescaled second-order
 * field (s = 1 / (1 - phi) frozen over the step): a 2x2 solve per axis (a nav_solve_fn). */
static void solve_second(void *ctx, double gh, const double *r, double *k)
{
    sim_ctx *c = ctx;
    for (int i = 0; i < 3; ++i) {
        k[3 + i] = r[3 + i] / (1 + gh * c->ros2_s * c->o->damping);
        k[i] = r[i] + gh * c->ros2_s * k[3 + i];
    }
}

/* Whether a step from (phi0, omp0, kinetic k0) to (phi1, omp1, k1) does not climb phi, or the
 * energy gain U + k (U = phi, or -log(1 - phi) for the image metric's barrier law). */
static int descends(const sim_ctx *c, double phi0, double omp0, double k0, double phi1, double omp1, double k1)
{
    double dphi = phi0 < 0.5 ? phi1 - phi0 : omp0 - omp1;          /* accurate where phi ~ 1 */
    if (!has_velocity(c)) return dphi <= 0;
    double u0 = phi0, du = dphi;                                   /* U = phi */
    if ((image_metric(c) || base_dynamics(c)) && barrier(c)) {    /* U = -log(1 - phi) */
        u0 = nav_log_barrier(phi0, omp0);
        du = nav_log_barrier(phi1, omp1) - u0;
    }
    double e0 = c->o->gain * u0 + k0;
    return c->o->gain * du + (k1 - k0) <= 4 * DBL_EPSILON * e0;     /* non-increasing up to rounding */
}

static void finish(const sim_ctx *c, double *res, int reason, double t, const double *x, long steps,
                   long rejected, double phi, double omp, double min_omp)
{
    res[NAV_SIM_RES_REASON] = reason;
    res[NAV_SIM_RES_T] = t;
    res[NAV_SIM_RES_ERROR] = nav_pose_error(&NAV_PLANAR, x, c->limits.goal_q, c->limits.scale);
    res[NAV_SIM_RES_STEPS] = steps;
    res[NAV_SIM_RES_REJECTED] = rejected;
    res[NAV_SIM_RES_EVALS] = c->evals;
    res[NAV_SIM_RES_PHI] = phi;
    res[NAV_SIM_RES_ONE_MINUS_PHI] = omp;
    res[NAV_SIM_RES_MIN_ONE_MINUS_PHI] = min_omp;
    for (int i = 0; i < 6; ++i) res[NAV_SIM_RES_X0 + i] = x[i];
}

/* Keep a sample (t, x, phi, 1 - phi, u) if the recorder takes it. */
static void record(sim_ctx *c, nav_record *r, double t, const double *x, double phi, double omp, int force)
{
    long k = nav_record_slot(r, t, force);
    if (k < 0) return;
    double p, o;
    memcpy(r->channel[0] + r->width[0] * k, x, r->width[0] * sizeof(double));
    r->channel[1][k] = phi;
    r->channel[2][k] = omp;
    if (!control(c, x, r->channel[3] + 3 * k, &p, &o)) for (int i = 0; i < 3; ++i) r->channel[3][3 * k + i] = NAN;
    if (r->channels > 4) r->channel[4][k] = c->across.mode;
}

static void run_continuous(sim_ctx *c, double *x, nav_record *r, double *res);

/* Where the down flow from q comes to rest (this simulator's run from q in mode down, the switching off): the
 * base's lateral offset there from its goal pose (nav_unicycle_posture), 0 if the run converges.  Its sign
 * says on which side of the goal's stable manifold (where the down flow converges) q is; 0 on it. */
static double landing(void *ctx, const double *q, int precise)
{
    sim_ctx *c = ctx;
    sim_ctx s = *c;
    nav_run_limits run = *c->run;
    if (!precise) {                       /* which side: a looser integration, stopped nearer rest (the
                                           * bisection's is the run's own, to rest) */
        run.rtol = fmax(run.rtol, NAV_ACROSS_SIDE_RTOL);
        s.run = &run;
        s.rest_share = NAV_ACROSS_SIDE_REST;
    }
    s.hybrid = 0;
    s.across.mode = NAV_MODE_DOWN;
    s.limits.tol *= precise ? 1e-3 : 1;   /* converged: so near the goal that the sign of b no longer matters */
    s.evals = 0;
    double x[NAV_MAX_X] = {q[0], q[1], q[2]}, res[NAV_N_SIM_RES], p[3];
    nav_record none = {0};
    run_continuous(&s, x, &none, res);
    c->evals += s.evals;
    if (res[NAV_SIM_RES_REASON] == NAV_END_CONVERGED) return 0;
    nav_unicycle_posture(&c->pp, x, c->limits.goal_q, p, NULL);
    return p[1];
}

/* The share and phi at the last state the law saw (nav_across_ops.seen). */
static void seen(void *ctx, double *share, double *phi)
{
    const sim_ctx *c = ctx;
    *share = c->share;
    *phi = c->phi;
}

/* The accepted step from x (k[0] its field there, phi and 1 - phi at x) cut to length h (nav_across_ops.cut). */
typedef struct {
    sim_ctx *c;
    int n;
    const double *x;
    double (*k)[NAV_MAX_X];
    double phi, omp;
} step_cut;

static int cut_step(void *ctx, double h, double *xm)
{
    step_cut *s = ctx;
    sim_ctx *c = s->c;
    double err, stiffness = 0;
    int failed = nav_dopri5_step(rhs, c, c->dims, s->n, s->x, s->k, h, c->run->atol, c->run->rtol, c->run->scale,
                                 xm, &err, &stiffness);
    return !failed && descends(c, s->phi, s->omp, 0, c->phi, c->omp, 0);
}

static double cut_landing(void *ctx, const double *q, int precise) { return landing(((step_cut *)ctx)->c, q, precise); }
static void cut_seen(void *ctx, double *share, double *phi) { seen(((step_cut *)ctx)->c, share, phi); }

static void run_continuous(sim_ctx *c, double *x, nav_record *r, double *res)
{
    const nav_dims *d = c->dims;
    int n = has_velocity(c) ? 2 * d->nq : d->nq;
    double k[7][NAV_MAX_X], xn[NAV_MAX_X], est[NAV_MAX_X], phi, omp, kin, err, stiffness = 0, t = 0, h = c->run->h0;
    long steps = 0, rejected = 0;
    int implicit = 0, stiff_steps = 0;
    memset(k, 0, sizeof k);
    rhs(c, x, k[0]);
    phi = c->phi;
    omp = c->omp;
    kin = c->kin;
    double L = c->run->scale;                        /* lengths in units of the body's scale: the same for any size */
    h = fmin(h, 1e-2 * (1 + nav_scaled_norm(d, x, n, L)) / fmax(nav_scaled_norm(d, k[0], n, L), 1e-300));  /* ~1 % */
    double min_omp = omp;
    record(c, r, t, x, phi, omp, 1);
    for (;;) {
        int end = nav_verdict(&c->limits, t, x, steps + rejected);
        if (end < 0 && c->singular) end = NAV_END_SINGULAR;
        if (end < 0 && c->share < c->rest_share) end = NAV_END_STALLED;
        if (end < 0 && h * nav_scaled_norm(d, k[0], n, L) < 1e-15 * (1 + nav_scaled_norm(d, x, n, L)))
            end = NAV_END_STALLED;                                                  /* no longer moving */
        if (end >= 0) { finish(c, res, end, t, x, steps, rejected, phi, omp, min_omp); break; }
        if (t + h > c->limits.t_max) h = c->limits.t_max - t;
        int stiff = rescaled(c) && omp < 1e-2;
        double order = stiff || implicit ? 2 : 5;
        if (stiff) c->ros2_s = 1 / omp;
        int failed = implicit ? nav_ros2_step(rhs, field_and_jacobian, solve_first, c, 3, x, k[0], h, xn, k[6], est)
                   : stiff ? nav_ros2_step(rhs, rhs, solve_second, c, 6, x, k[0], h, xn, k[6], est)
                           : nav_dopri5_step(rhs, c, d, n, x, k, h, c->run->atol, c->run->rtol, L, xn, &err, &stiffness);
        if (failed) { h *= 0.25; ++rejected; continue; }       /* a stage left V */
        if (implicit) {                     /* the error filtered by W^-1: stiff components do not limit h */
            double fe[3];
            solve_first(c, (1 + 1 / sqrt(2.0)) * h, est, fe);
            err = nav_error_norm(d, 3, x, xn, fe, c->run->atol, fmax(c->run->rtol, 1e-5), L);
        } else if (stiff) {                 /* the velocity is slaved to the slow manifold: control position */
            err = nav_error_norm(d, 3, x, xn, est, c->run->atol, fmax(c->run->rtol, 1e-5), L);
        }
        if (!(err <= 1) || !descends(c, phi, omp, kin, c->phi, c->omp, c->kin)) {
            h *= !(err <= 1) ? nav_shrink(err, order) : 0.5;
            ++rejected;
            continue;
        }
        step_cut cut = {.c = c, .n = n, .x = x, .k = k, .phi = phi, .omp = omp};
        nav_across_ops ops = {.landing = cut_landing, .seen = cut_seen, .cut = cut_step, .ctx = &cut};
        int changed = c->hybrid && nav_across_after(&c->across, &ops, &h, xn);
        t += h;
        memcpy(x, xn, sizeof xn);
        memcpy(k[0], k[6], sizeof k[0]);
        if (changed) rhs(c, x, k[0]);
        if (implicit) memcpy(c->J, c->Jn, sizeof c->J);
        phi = c->phi;
        omp = c->omp;
        kin = c->kin;
        min_omp = fmin(min_omp, omp);
        ++steps;
        record(c, r, t, x, phi, omp, changed);
        h *= nav_grow(err, order);
        /* first order, identity metric: 15 steps in a row near the stability limit mean stiffness;
         * go implicit (the image metric's flow is well conditioned at the goal) */
        if (n == 3 && !implicit && !image_metric(c) && !unicycle(c) && (stiff_steps = stiffness > 2.0 ? stiff_steps + 1 : 0) >= 15) {
            implicit = field_and_jacobian(c, x, k[0]) == 0;
            memcpy(c->J, c->Jn, sizeof c->J);
            phi = c->phi;
            omp = c->omp;
        }
    }
    record(c, r, t, x, phi, omp, 1);
}

/* Whether x is in V (a nav_inside_fn). */
static int inside(void *ctx, const double *x)
{
    double p, o, g[3];
    return nav_at(ctx, x, &p, &o, g, NULL);
}

/* The law's certificate at x (a nav_certificate_fn): -log(1 - phi), phi's order (first order), or
 * the energy gain U + kinetic energy of the held (second-order) law; 0 outside V. */
static int certificate(void *ctx, const double *x, double *value)
{
    sim_ctx *c = ctx;
    double u[3], phi, omp;
    if (!control(c, x, u, &phi, &omp)) return 0;
    double log_u = nav_log_barrier(phi, omp);
    if (!second_order(c)) *value = log_u;
    else *value = c->o->gain * (image_metric(c) && barrier(c) ? log_u : phi) + c->kin;
    return 1;
}

/* The command held for the next period: the law's, shortened if safe_hold (nav_shorten_hold). */
static void held_command(sim_ctx *c, const double *x, double *u, double *phi, double *omp)
{
    control(c, x, u, phi, omp);
    if (!c->o->safe_hold) return;
    nav_hold_check h = {.plant = c->plant, .params = &c->pp, .dims = c->dims, .certificate = certificate, .ctx = c,
                        .hold = c->o->hold, .substeps = nav_substeps(c->o->substeps),
                        .umax = second_order(c) ? 0 : c->o->vmax, .second_order = second_order(c), .robust = NULL,
                        .reach = c->o->plant == NAV_PLANT_FIRST_ORDER ? NAV_HOLD_REACH : 1};
    nav_shorten_hold(&h, x, u);
}

static void run_sampled(sim_ctx *c, double *x, nav_record *r, double *res)
{
    double u[3], xs[NAV_MAX_X], dx[NAV_MAX_X], phi, omp, t = 0, L = c->run->scale;
    long steps = 0;
    int sub = nav_substeps(c->o->substeps), n = 2 * c->dims->nq, still = 0;
    held_command(c, x, u, &phi, &omp);
    double min_omp = omp;
    record(c, r, t, x, phi, omp, 1);
    for (;;) {
        int end = nav_verdict(&c->limits, t, x, steps);
        /* the safeguard shortened the held command to (almost) nothing: the state no longer moves (the
         * unicycle where every admissible motion raises phi), so the run would only repeat this period */
        if (end < 0 && still) end = NAV_END_STALLED;
        if (end < 0 && c->singular) end = NAV_END_SINGULAR;
        if (end >= 0) { finish(c, res, end, t, x, steps, 0, phi, omp, min_omp); break; }
        if (!nav_hold_period(c->plant, &c->pp, c->dims, inside, c, x, u, c->o->hold, sub, xs, NULL)) {
            memcpy(x, xs, sizeof xs);
            finish(c, res, NAV_END_LEFT_VIEW, t + c->o->hold, x, steps, 0, NAN, NAN, min_omp);
            record(c, r, t + c->o->hold, x, NAN, NAN, 1);
            return;
        }
        for (int i = 0; i < n; ++i) dx[i] = xs[i] - x[i];
        still = nav_scaled_norm(c->dims, dx, n, L) <= 1e-15 * (1 + nav_scaled_norm(c->dims, x, n, L));
        t += c->o->hold;
        memcpy(x, xs, sizeof xs);
        ++steps;
        held_command(c, x, u, &phi, &omp);
        min_omp = fmin(min_omp, omp);
        record(c, r, t, x, phi, omp, 0);
    }
    record(c, r, t, x, phi, omp, 1);
}

/* The simulator's state for fn, the prepared geometry, goal input, goal pose, options and limits. */
static void setup(sim_ctx *c, const nav_navfn *fn, const double *geometry, const double *goal, const double *goal_q,
                  const nav_sim_options *o, const nav_run_limits *run)
{
    *c = (sim_ctx){.fn = fn, .geometry = geometry, .goal = goal, .o = o, .run = run, .evals = 0};
    c->plant = &NAV_PLANTS[o->plant];
    c->dims = base_dynamics(c) ? &UNICYCLE_BASE : unicycle(c) ? &NAV_UNICYCLE : &NAV_PLANAR;
    /* the base: unit mass, radius of gyration the body's length scale */
    c->pp = (nav_plant_params){.camera = o->camera, .mount = {o->mount_theta, o->mount_x, o->mount_y},
                               .geometry = geometry, .inertia = run->scale * run->scale};
    c->limits = (nav_limits){.dims = c->dims, .goal_q = goal_q, .tol = run->tol, .t_max = run->t_max,
                             .max_steps = (double)run->max_steps, .diverged_at = INFINITY,
                             .second_order = has_velocity(c), .scale = run->scale};
    c->far_inertia = nav_far_inertia_at(&c->work, fn, goal_q, geometry, goal, run->scale);
    double zstar[3], v, depth[3], vis, ystar[3], slope[3];
    nav_call(&c->work, navservo_sense, goal_q, geometry, NULL, zstar, &v, depth, &vis);
    nav_goal_blowup(&c->work, fn, geometry, zstar, ystar, slope);
    nav_damping_weights(goal, slope, nav_goal_k(fn, goal), c->damping_weights);
    c->hybrid = o->plant == NAV_PLANT_UNICYCLE && o->unicycle_law == NAV_UNICYCLE_LAW_HYBRID && o->hold == 0;
    nav_across_init(&c->across, NAV_ACROSS_STEPS, INFINITY);
}

long nav_simulate(const nav_navfn *fn, const double *x0, const double *geometry, const double *goal,
                  const double *goal_q, const nav_sim_options *o, const nav_run_limits *run, nav_record *r,
                  double *res)
{
    sim_ctx c;
    setup(&c, fn, geometry, goal, goal_q, o, run);
    double x[NAV_MAX_X] = {0};
    memcpy(x, x0, 6 * sizeof *x0);        /* (q, qdot) of the planar body, (q, v, omega, 0) of the base */
    if (!has_velocity(&c)) for (int i = 3; i < 6; ++i) x[i] = 0;
    if (base_dynamics(&c)) x[5] = 0;
    if (!inside(&c, x)) {
        finish(&c, res, NAV_END_LEFT_VIEW, 0, x, 0, 0, NAN, NAN, NAN);
        return 0;
    }
    if (o->hold > 0) run_sampled(&c, x, r, res);
    else run_continuous(&c, x, r, res);
    return r->count;
}

double nav_unicycle_landing(const nav_navfn *fn, const double *q, const double *geometry, const double *goal,
                            const double *goal_q, const nav_sim_options *o, const nav_run_limits *run, int precise,
                            long *evals)
{
    sim_ctx c;
    setup(&c, fn, geometry, goal, goal_q, o, run);
    double b = landing(&c, q, precise);
    *evals += c.evals;
    return b;
}

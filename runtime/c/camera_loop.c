/* The camera loop: a camera in the loop of one of several visual servo laws (the comparison).
 *
 * The plant moves with the true geometry; the law sees only what a camera gives it: the image
 * z of the true state (plus noise, possibly a frame late), a pose q^ estimated from it and an
 * interaction matrix, both with the law's own (possibly wrong) model of the camera and the edge.
 * The law (laws.c) gives an error signal e; the command is u = -gain e, minus K_d qdot on the
 * second-order plant, scaled down to norm umax if umax > 0 (same direction).
 * Continuous control is integrated by Dormand-Prince 5(4); a stage outside V is rejected, and a
 * trajectory that still leaves V as the step shrinks to nothing has left the view.  Sampled
 * control holds u for one period, integrated exactly, and checks V at `substeps` points.
 *
 * Sampled control, as a camera gives it: each period a frame (noisy, possibly d frames late) goes to
 * the image servo (servo.c), the same one navservo's ImageServo and C API run: it estimates the
 * pose, brings a late frame to the present, and shortens a certified law's command so that the
 * model predicts the body in V with the certificate not increased.
 */
#include <string.h>
#include "servo.h"

#define SERVO(name) (c->p->servo->name)
#define RUN(name) (c->p->run->name)
#define LOOP(name) (c->p->loop->name)
#define NAV_DIVERGED_AT 1e4               /* |x| beyond this is divergence */

typedef struct {
    const nav_loop_problem *p;
    nav_servo servo;                      /* the law, its estimator and its state (servo.c) */
    unsigned long long rng;               /* the noise stream */
    nav_limits limits;
    nav_plant_params truth;               /* the true plant's parameters (the unicycle's true mount) */
    double u[3];                          /* the command at the last state the law saw (continuous) */
    double v_sign;                        /* the unicycle's last direction of travel (0: none yet) */
    long reversals;                       /* how often it changed */
    nav_work work;
} nav_loop_ctx;

static int second_order(const nav_loop_ctx *c) { return SERVO(plant) == NAV_PLANT_SECOND_ORDER; }
static int unicycle(const nav_loop_ctx *c) { return SERVO(plant) == NAV_PLANT_UNICYCLE; }

/* The command the true plant runs: the unicycle's (v, omega) scaled by its speed gain (its wheels). */
static void true_command(const nav_loop_ctx *c, const double *u, double *ut)
{
    for (int i = 0; i < 3; ++i) ut[i] = unicycle(c) ? LOOP(speed_gain) * u[i] : u[i];
}

/* Count a change of the unicycle's direction of travel under the command u. */
static void count_reversal(nav_loop_ctx *c, const double *u)
{
    double sign = u[0] > 0 ? 1 : u[0] < 0 ? -1 : 0;
    if (!unicycle(c) || sign == 0) return;
    if (c->v_sign != 0 && sign != c->v_sign) c->reversals++;
    c->v_sign = sign;
}

/* The distance the unicycle's base travels from state a to state b (a chord of its path, in the world for the
 * camera on board, in the camera's frame for the fixed one); the body origin's, nav_step_length, otherwise. */
static double step_length(nav_loop_ctx *c, const double *a, const double *b)
{
    static const nav_fn BASE[NAV_N_VIEW] = {navservo_unicycle_base_onboard, navservo_unicycle_base_fixed};
    if (!unicycle(c)) return nav_step_length(c->p->dims, a, b);
    double pa[3], pb[3];
    nav_call(&c->work, BASE[c->truth.camera], a, c->p->truth, c->truth.mount, pa, NULL, NULL, NULL);
    nav_call(&c->work, BASE[c->truth.camera], b, c->p->truth, c->truth.mount, pb, NULL, NULL, NULL);
    return hypot(pb[1] - pa[1], pb[2] - pa[2]);
}

/* The true image of state q; 0 if q is outside V. */
static int camera_sees(nav_loop_ctx *c, const double *q, double *z)
{
    double v, depth[3], vis;
    nav_call(&c->work, navservo_sense, q, c->p->truth, NULL, z, &v, depth, &vis);
    return vis > 0.5;
}

static int inside(void *ctx, const double *x)
{
    double z[3];
    return camera_sees(ctx, x, z);
}

/* A standard normal deviate of the run's noise stream. */
static double normal(nav_loop_ctx *c) { return nav_normal(&c->rng); }

/* The continuous law's command from the measured image zm and the velocity qdot. */
static int command(nav_loop_ctx *c, const double *zm, const double *qdot, double *u)
{
    double qh[3];
    int s = nav_estimate_frame(&c->servo, zm, qh);
    return s == NAV_LAW_OK ? nav_servo_law(&c->servo, zm, qh, qdot, u) : s;
}

/* dx/dt of the continuous loop (a nav_rhs_fn): left view outside V or where the law cannot act. */
static int rhs(void *ctx, const double *x, double *dx)
{
    nav_loop_ctx *c = ctx;
    double z[3], u[3], ut[3];
    if (!camera_sees(c, x, z)) return NAV_END_LEFT_VIEW;
    int s = command(c, z, x + 3, u);
    if (s != NAV_LAW_OK) return s == NAV_LAW_SINGULAR ? NAV_END_SINGULAR : NAV_END_LEFT_VIEW;
    memcpy(c->u, u, sizeof c->u);
    true_command(c, u, ut);
    NAV_PLANTS[SERVO(plant)].flow(c->p->dims, &c->truth, x, ut, dx);
    return 0;
}

/* Keep a sample (t, x, u) if the recorder takes it. */
static void keep(nav_record *r, double t, const double *x, const double *u, int force)
{
    long k = nav_record_slot(r, t, force);
    if (k < 0) return;
    memcpy(r->channel[0] + r->width[0] * k, x, r->width[0] * sizeof(double));     /* the state, the command */
    memcpy(r->channel[1] + r->width[1] * k, u, r->width[1] * sizeof(double));
}

static void finish(nav_loop_ctx *c, double *res, int reason, double t, const double *x, double path, long steps)
{
    res[NAV_CMP_RES_REASON] = reason;
    res[NAV_CMP_RES_T] = t;
    res[NAV_CMP_RES_ERROR] = nav_pose_error(c->p->dims, x, c->p->goal_q, c->limits.scale);
    res[NAV_CMP_RES_PATH_LENGTH] = path;
    res[NAV_CMP_RES_STEPS] = steps;
    res[NAV_CMP_RES_EVALS] = c->servo.evals;
    for (int i = 0; i < 6; ++i) res[NAV_CMP_RES_X0 + i] = x[i];
    res[NAV_CMP_RES_REVERSALS] = (double)c->reversals;
}

/* The command part of a state derivative: u itself (first order), qddot (second order), or the unicycle's
 * (v, omega, 0) at the last state the law saw. */
static const double *applied(const nav_loop_ctx *c, const double *dx)
{
    return unicycle(c) ? c->u : second_order(c) ? dx + c->p->dims->nq : dx;
}

/* The unicycle's nf: the hybrid (across.c) switches after each accepted step from x (k[0] its field there, phi
 * and 1 - phi of the law's estimate there) of the true plant; its landings start from the estimated pose. */
typedef struct {
    nav_loop_ctx *c;
    int n;
    const double *x;
    double (*k)[NAV_MAX_X];
    double phi, omp;
} step_cut;

static int hybrid(const nav_loop_ctx *c) { return unicycle(c) && SERVO(law) == NAV_LAW_NF; }

static double landing(void *ctx, const double *x, int precise)
{
    nav_loop_ctx *c = ((step_cut *)ctx)->c;
    double z[3], qh[3];
    if (!camera_sees(c, x, z) || nav_estimate_frame(&c->servo, z, qh) != NAV_LAW_OK) return NAN;
    return nav_servo_landing(&c->servo, qh, precise);
}

static void seen(void *ctx, double *share, double *phi)
{
    const nav_servo *s = &((step_cut *)ctx)->c->servo;
    *share = s->seen_share;
    *phi = s->seen_phi;
}

/* The step cut to length h: acceptable if every stage is in V and the estimate's phi did not rise. */
static int cut_step(void *ctx, double h, double *xm)
{
    step_cut *a = ctx;
    nav_loop_ctx *c = a->c;
    double err;
    if (nav_dopri5_step(rhs, c, c->p->dims, a->n, a->x, a->k, h, RUN(atol), RUN(rtol), RUN(scale), xm, &err, NULL))
        return 0;
    return a->phi < 0.5 ? c->servo.seen_phi <= a->phi : c->servo.seen_omp >= a->omp;
}

static void run_continuous(nav_loop_ctx *c, double *x, nav_record *r, double *res)
{
    const nav_dims *d = c->p->dims;
    int n = second_order(c) ? 2 * d->nq : d->nq, blocked = NAV_END_LEFT_VIEW;
    double k[7][NAV_MAX_X], xn[NAV_MAX_X], err, t = 0, h = RUN(h0), path = 0;
    long steps = 0;
    memset(k, 0, sizeof k);
    int s = rhs(c, x, k[0]);
    double phi = c->servo.seen_phi, omp = c->servo.seen_omp;   /* the unicycle's: at the last state its law saw */
    count_reversal(c, c->u);
    keep(r, 0, x, applied(c, k[0]), 1);
    for (;;) {
        int end = s == NAV_END_SINGULAR ? NAV_END_SINGULAR : nav_verdict(&c->limits, t, x, steps);
        if (end < 0 && nav_scaled_norm(d, k[0], n, RUN(scale)) < 1e-12) end = NAV_END_STALLED;  /* at rest, not at goal */
        if (end < 0 && h < 1e-12 * (1 + t)) end = blocked;                  /* the flow crosses dV (or L) */
        if (end >= 0) { finish(c, res, end, t, x, path, steps); break; }
        if (t + h > RUN(t_max)) h = RUN(t_max) - t;
        int failed = nav_dopri5_step(rhs, c, d, n, x, k, h, RUN(atol), RUN(rtol), RUN(scale), xn, &err, NULL);
        if (failed) { blocked = failed; h *= 0.25; continue; }    /* a stage left V or met a singular L */
        if (!(err <= 1)) { h *= nav_shrink(err, 5); continue; }
        step_cut cut = {.c = c, .n = n, .x = x, .k = k, .phi = phi, .omp = omp};
        nav_across_ops ops = {.landing = landing, .seen = seen, .cut = cut_step, .ctx = &cut};
        int changed = hybrid(c) && nav_across_after(&c->servo.across, &ops, &h, xn);
        t += h;
        path += step_length(c, x, xn);
        for (int i = 0; i < n; ++i) x[i] = xn[i];
        memcpy(k[0], k[6], sizeof k[0]);
        if (changed) s = rhs(c, x, k[0]);
        count_reversal(c, c->u);          /* the last stage is at xn (first same as last) */
        phi = c->servo.seen_phi, omp = c->servo.seen_omp;
        if (nav_servo_watch(&c->servo, t)) s = rhs(c, x, k[0]);     /* the law saw xn last: its damping doubled */
        ++steps;
        keep(r, t, x, applied(c, k[0]), 0);
        h *= nav_grow(err, 5);
    }
    keep(r, t, x, applied(c, k[0]), 1);
}

/* One camera frame: the true image with noise, or 0 if the detector would not report an
 * ordered triple inside the image. */
static int frame(nav_loop_ctx *c, const double *x, double *zm)
{
    double ze = c->p->truth[0] * c->p->truth[NAV_PREPARED_TAN_ALPHA];
    if (!camera_sees(c, x, zm)) return 0;
    for (int i = 0; i < 3 && SERVO(noise) > 0; ++i) zm[i] += SERVO(noise) * normal(c);
    return -ze < zm[0] && zm[0] < zm[1] && zm[1] < zm[2] && zm[2] < ze;
}

/* How a sampled run stands beyond nav_verdict: settling within the tolerance, at rest waiting for
 * frames, making progress. */
typedef struct {
    long need, within;                    /* frames within tolerance that settle it; so many in a row so far */
    double entered;                       /* the first of those */
    double best;                          /* the least pose error so far */
    double mark, marked;                  /* best when the current progress window began (-1: not yet), when */
    double resting;                       /* since when the servo waits with the body at rest (-1: it does not) */
} nav_sampled_state;

/* The END reason of a sampled run at frame t before its command (or -1 to go on); *t_end the time it
 * reports: a converged run's the first frame of its settling window. */
static int sampled_verdict(nav_loop_ctx *c, nav_sampled_state *st, double t, const double *x, long steps,
                           double *t_end)
{
    int end = nav_verdict(&c->limits, t, x, steps);
    *t_end = t;
    if (end == NAV_END_CONVERGED) {
        if (st->within++ == 0) st->entered = t;
        if (st->within >= st->need) { *t_end = st->entered; return end; }
        end = t >= RUN(t_max) ? NAV_END_TIME_LIMIT : steps >= RUN(max_steps) ? NAV_END_STEP_LIMIT : -1;
    } else st->within = 0;
    double error = nav_pose_error(c->p->dims, x, c->p->goal_q, c->limits.scale), window = LOOP(progress_window);
    st->best = fmin(st->best, error);
    if (st->mark < 0) { st->mark = st->best; st->marked = t; }
    if (window > 0 && t - st->marked >= window) {
        /* no progress: the least error did not fall over the window, or falling on as fast (in
         * distance per second: optimistic for an exponential approach) it would reach the tolerance
         * only after the time limit */
        double fall = st->mark - st->best, need = st->best - RUN(tol);
        if (end < 0 && !(fall > 0 && (need <= 0 || t + window * need / fall <= RUN(t_max)))) end = NAV_END_NO_PROGRESS;
        st->mark = st->best;
        st->marked = t;
    }
    if (end < 0 && LOOP(stop_after) > 0 && st->resting >= 0 && t - st->resting > LOOP(stop_after)) end = NAV_END_STOPPED;
    return end;
}

/* Sampled control: a frame each period, reaching the servo d periods late (the known latency);
 * the servo's command is held one period, integrated exactly, with V checked at `substeps` points. */
static void run_sampled(nav_loop_ctx *c, double *x, nav_record *r, double *res)
{
    int delay = (int)SERVO(delay);
    const nav_dims *d = c->p->dims;
    double T = SERVO(hold), t = 0, path = 0, frames[NAV_SERVO_MAX_DELAY + 1][3] = {{0}}, xs[NAV_MAX_X], t_end;
    double u[NAV_MAX_U] = {0};
    int usable[NAV_SERVO_MAX_DELAY + 1] = {0};
    long steps = 0;
    nav_sampled_state st = {.need = 1 + (long)fmin(nearbyint(LOOP(settle) / T), 1e9), .best = INFINITY,
                            .mark = -1, .resting = -1};
    keep(r, 0, x, u, 1);
    for (;;) {
        int end = sampled_verdict(c, &st, t, x, steps, &t_end);
        if (end >= 0) { finish(c, res, end, t_end, x, path, steps); break; }
        for (int j = delay; j > 0; --j) {  /* the frame taken now (index 0) and those before it */
            memcpy(frames[j], frames[j - 1], sizeof frames[j]);
            usable[j] = steps >= j && usable[j - 1];
        }
        usable[0] = frame(c, x, frames[0]);
        int mode = nav_servo_law_mode(&c->servo);
        int s = nav_servo_step(&c->servo, usable[delay] ? frames[delay] : NULL, t - delay * T,
                               second_order(c) ? x + d->nq : NULL, u);
        if (s == NAV_SERVO_SINGULAR) { finish(c, res, NAV_END_SINGULAR, t, x, path, steps); break; }
        if (s < 0) { finish(c, res, NAV_END_DIVERGED, t, x, path, steps); break; }    /* the command overflowed */
        /* at rest: not where the unicycle's hybrid just switched (a crossing at the period's start) */
        if (s != NAV_SERVO_WAITING && s != NAV_SERVO_UNCERTAIN && mode == nav_servo_law_mode(&c->servo)
            && nav_scaled_norm(d, u, d->nu, RUN(scale)) < 1e-12
            && (!second_order(c) || nav_scaled_norm(d, x + d->nq, d->nq, RUN(scale)) < 1e-12)) {
            finish(c, res, NAV_END_STALLED, t, x, path, steps);         /* at rest away from the goal */
            break;
        }
        int waiting = (s == NAV_SERVO_WAITING || s == NAV_SERVO_UNCERTAIN)
                      && (!second_order(c) || nav_scaled_norm(d, x + d->nq, d->nq, RUN(scale)) <= RUN(tol));
        st.resting = !waiting ? -1 : st.resting < 0 ? t : st.resting;
        double ut[3];
        true_command(c, u, ut);
        count_reversal(c, u);
        if (unicycle(c)) path += fabs(ut[0]) * T;       /* the arc's length */
        int in = nav_hold_period(&NAV_PLANTS[SERVO(plant)], &c->truth, d, inside, c, x, ut, T,
                                 nav_substeps(SERVO(substeps)), xs, unicycle(c) ? NULL : &path);
        memcpy(x, xs, sizeof xs);
        ++steps;
        t += T;
        if (!in) { finish(c, res, NAV_END_LEFT_VIEW, t, x, path, steps); break; }
        keep(r, t, x, u, 0);
    }
    keep(r, t, x, u, 1);
}

long nav_camera_loop(const nav_loop_problem *p, const double *x0, nav_record *r, double *res)
{
    nav_loop_ctx c = {.p = p, .rng = (unsigned long long)x0[2 * p->dims->nq]};
    int nx = 2 * p->dims->nq;
    double x[NAV_MAX_X] = {0};
    c.limits = (nav_limits){.dims = p->dims, .goal_q = p->goal_q, .tol = p->run->tol, .t_max = p->run->t_max,
                            .max_steps = (double)p->run->max_steps, .diverged_at = NAV_DIVERGED_AT,
                            .second_order = second_order(&c), .scale = p->run->scale};
    c.truth = (nav_plant_params){.camera = p->servo->camera, .geometry = p->truth,
                                 .mount = {p->loop->true_mount_theta, p->loop->true_mount_x, p->loop->true_mount_y}};
    int err = nav_servo_setup(&c.servo, p->fn, p->model, p->goal, p->zstar, p->qstar, p->servo);
    if (err) return err;
    memcpy(x, x0, nx * sizeof *x0);       /* x0 = (q, qdot, noise seed) */
    if (!second_order(&c)) for (int i = nx / 2; i < nx; ++i) x[i] = 0;
    if (!inside(&c, x)) {
        double zero[NAV_MAX_U] = {0};
        keep(r, 0, x, zero, 1);
        finish(&c, res, NAV_END_LEFT_VIEW, 0, x, 0, 0);
    } else if (p->servo->hold > 0) run_sampled(&c, x, r, res);
    else run_continuous(&c, x, r, res);
    return r->count;
}

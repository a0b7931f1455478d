/* The image servo (servo.h): one frame in, the command to hold until the next frame out. */
#include <stdio.h>
#include <string.h>
#include "servo.h"

#define OPT(name) (s->opt.name)

static int second_order(const nav_servo *s) { return OPT(plant) == NAV_PLANT_SECOND_ORDER; }
static int unicycle(const nav_servo *s) { return OPT(plant) == NAV_PLANT_UNICYCLE; }
/* The laws that drive each plant, as bits by law (registry.LAWS' plants: NAV_LAWS_<PLANT>); the servo serves
 * the plants some law drives. */
static const unsigned long LAWS_OF[] = {NAV_LAWS_FIRST_ORDER, NAV_LAWS_SECOND_ORDER, NAV_LAWS_UNICYCLE,
                                        NAV_LAWS_UNICYCLE_SECOND_ORDER};
_Static_assert(sizeof LAWS_OF / sizeof *LAWS_OF == NAV_N_PLANT, "a plant without its NAV_LAWS_<PLANT>");
int nav_servo_serves(nav_plant_kind plant) { return (unsigned)plant < NAV_N_PLANT && LAWS_OF[plant] != 0; }
/* Whether the servo runs this law on this plant. */
static int serves_law(nav_law_kind law, nav_plant_kind plant)
{
    return nav_servo_serves(plant) && (unsigned)law < NAV_N_LAW && (LAWS_OF[plant] >> law & 1u);
}

nav_plant_params nav_servo_plant_params(const nav_servo *s)
{
    return (nav_plant_params){.camera = OPT(camera), .mount = {OPT(mount_theta), OPT(mount_x), OPT(mount_y)},
                              .geometry = s->model};
}
static const nav_dims *dims(const nav_servo *s) { return unicycle(s) ? &NAV_UNICYCLE : &NAV_PLANAR; }
/* The model base's pose after u held T seconds from q (the exact arc; q itself for a zero command). */
static void arc(const nav_servo *s, const double *q, const double *u, double T, double *out)
{
    nav_plant_params pp = nav_servo_plant_params(s);
    double x[NAV_MAX_X];
    if (u[0] != 0 || u[1] != 0) NAV_PLANTS[NAV_PLANT_UNICYCLE].hold(&NAV_UNICYCLE, &pp, q, u, T, x);
    else memcpy(x, q, 3 * sizeof *q);
    memcpy(out, x, 3 * sizeof *x);
}

int nav_servo_law(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *u)
{
    double e[3], b[3] = {0};
    s->certified = 0;
    s->damping = OPT(damping);
    s->energy = NAN;
    for (int i = 0; i < 3; ++i) s->brake[i] = -s->damping * qdot[i];
    if (unicycle(s)) {
        int st = nav_unicycle_command(s, zm, qh, u);
        if (st == NAV_LAW_OK) nav_limit(u, 2, OPT(umax));
        return st;
    }
    int st = NAV_LAWS[OPT(law)](s, zm, qh, qdot, e, b);
    if (st != NAV_LAW_OK) return st;
    if (!second_order(s)) {
        for (int i = 0; i < 3; ++i) u[i] = -OPT(gain) * e[i];
        nav_limit(u, 3, OPT(umax));
        return NAV_LAW_OK;
    }
    double drive[3], brake[3];            /* a torque limit serves the damping first: the energy must fall */
    for (int i = 0; i < 3; ++i) drive[i] = -OPT(gain) * e[i] + b[i], brake[i] = s->brake[i];
    nav_limit(brake, 3, OPT(umax));
    double room = OPT(umax) - nav_norm(brake, 3);
    if (OPT(umax) > 0 && room > 0) nav_limit(drive, 3, room);
    else if (OPT(umax) > 0) memset(drive, 0, sizeof drive);
    for (int i = 0; i < 3; ++i) u[i] = drive[i] + brake[i];
    return NAV_LAW_OK;
}

int nav_servo_watch(nav_servo *s, double t)
{
    double E = s->energy, least = s->least_energy;
    if (!(isfinite(E) && !unicycle(s))) return 0;
    int boost = second_order(s) && E > least + fmax(NAV_WATCH_RISE * least, NAV_WATCH_FLOOR * OPT(gain));  /* rose */
    least = s->least_energy = fmin(least, E);
    if (!(s->mark_t <= t)) s->mark_energy = least, s->mark_t = t;      /* the first watch (mark_t NaN) */
    if (t - s->mark_t >= NAV_WATCH_WINDOW / s->slowest_rate) {           /* a window ends */
        boost = boost || (least > NAV_WATCH_FALL * s->mark_energy && least > s->noise_floor);   /* nor halved */
        s->mark_energy = least, s->mark_t = t;
    }
    if (!second_order(s) && OPT(hold) > 0) {      /* sampled first order: a command that reverses frame after frame */
        double dot = 0, a = 0, b = 0;       /* u . u_last, |u|^2, |u_last|^2 */
        for (int i = 0; i < 3; ++i) {
            dot += s->u[i] * s->held[0][i];
            a += s->u[i] * s->u[i];
            b += s->held[0][i] * s->held[0][i];
        }
        int reversed = dot < -0.5 * sqrt(a * b) && a >= b                                  /* reversed, larger */
                       && E > s->last_energy + 2 * s->energy_jitter && E > s->noise_floor;  /* and U rose */
        s->last_energy = E;
        s->reversals = reversed ? s->reversals + 1 : 0;
        s->calm = reversed ? 0 : s->calm + 1;
        if (s->halvings > 0 && s->calm >= NAV_WATCH_CALM) s->halvings--, s->calm = 0;
        if (s->reversals >= NAV_WATCH_REVERSALS && s->halvings < NAV_WATCH_HALVINGS) {
            s->halvings++;
            s->reversals = 0;
            return 1;
        }
    }
    if (!(boost && s->boosts < NAV_WATCH_BOOSTS)) return 0;
    s->boosts++;
    s->least_energy = s->mark_energy = E;
    s->mark_t = t;
    return 1;
}

void nav_servo_idle(nav_servo *s, int boosts)
{
    s->boosts = boosts;
    s->reversals = 0;
    s->last_energy = INFINITY;
    s->least_energy = INFINITY;
    s->mark_t = NAN;
}

/* The unicycle's nf, sampled, across. */
static int across(const nav_servo *s)
{
    return unicycle(s) && OPT(law) == NAV_LAW_NF && OPT(hold) > 0 && s->across.mode == NAV_MODE_ACROSS;
}

/* The level its held commands are certified not to take phi above, or 0: not to raise phi.  Its continuous law
 * lowers phi along the level set, but a held arc leaves the curved level set, and a command certified not to
 * raise phi at all mostly goes down: told of no noise, the level it set out from (or turned back at), at most
 * NAV_ACROSS_LEVEL.  Under noise, 0: an estimate's error riding that level lost the view (docs/unicycle.md). */
static double allowed_level(const nav_servo *s)
{
    return across(s) && OPT(noise) == 0 ? fmin(s->across.entry_phi, NAV_ACROSS_LEVEL) : 0;
}

/* The certificate of a navigation-function law at the model state x = (q, qdot): U = -log(1 - phi)
 * (first order: phi's order), or the second-order energy gain U + kinetic energy; 0 outside the
 * model's V. */
static int certificate(void *ctx, const double *x, double *value)
{
    nav_servo *s = ctx;
    nav_image_eval img;
    s->evals++;
    if (!nav_image_at(&s->work, s->fn, x, s->model, s->goal, &img)) return 0;
    double U = nav_log_barrier(img.phi, img.omp), kin = 0;
    double level = allowed_level(s);
    if (level > 0) U = fmax(U, nav_log_barrier(level, 1 - level));
    if (second_order(s)) {
        if (OPT(metric) == NAV_METRIC_IMAGE)
            kin = nav_image_kinetic(img.L, nav_image_inertia(OPT(inertia), s->far_inertia, img.phi), OPT(metric_scale),
                                    x + 3);
        else kin = 0.5 * (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
    }
    *value = (second_order(s) ? OPT(gain) : 1.0) * U + kin;
    return 1;
}

/* Whether the model state x is in V: the certificate's test without its value (nav_hold_check.inside). */
static int model_sees(void *ctx, const double *x)
{
    nav_servo *s = ctx;
    double z[3], v, depth[3], vis;
    s->evals++;
    nav_call(&s->work, navservo_sense, x, s->model, NULL, z, &v, depth, &vis);
    return vis > 0.5;
}

/* Whether every sigma point of the filter's estimate about the model state x, x +- NAV_SERVO_CONFIDENCE
 * times a column of chol(P), is in V: the held command is certified for the poses the frames
 * allow, not only the estimate (an uncertain estimate waits for frames, which shrink P). */
static int robustly_inside(void *ctx, const double *x)
{
    nav_servo *s = ctx;
    const double *P = s->P;
    double C[9] = {0}, y[3], z[3], v, depth[3], vis;
    C[0] = sqrt(fmax(P[0], 0));
    C[3] = C[0] > 0 ? P[3] / C[0] : 0;
    C[6] = C[0] > 0 ? P[6] / C[0] : 0;
    C[4] = sqrt(fmax(P[4] - C[3] * C[3], 0));
    C[7] = C[4] > 0 ? (P[7] - C[6] * C[3]) / C[4] : 0;
    C[8] = sqrt(fmax(P[8] - C[6] * C[6] - C[7] * C[7], 0));
    for (int k = 0; k < 6; ++k) {
        double sign = k % 2 ? -NAV_SERVO_CONFIDENCE : NAV_SERVO_CONFIDENCE;
        for (int i = 0; i < 3; ++i) y[i] = x[i] + sign * C[3 * i + k / 2];
        s->evals++;
        nav_call(&s->work, navservo_sense, y, s->model, NULL, z, &v, depth, &vis);
        if (!(vis > 0.5)) return 0;
    }
    return 1;
}

/* Whether the first-order (or unicycle's) command u held one period from qh is a step, not a leap: at each
 * substep the body is in V, no feature's image has moved more than NAV_SERVO_STEP image half-widths, the
 * body has turned at most NAV_SERVO_STEP radians and moved at most NAV_SERVO_STEP times its depth. */
static int is_step(nav_servo *s, const double *qh, const double *u, const double *z0, double depth0)
{
    double x[NAV_MAX_X], z[3], v, depth[3], vis, ze = s->model[0] * s->model[NAV_PREPARED_TAN_ALPHA], turn, move;
    nav_plant_params pp = nav_servo_plant_params(s);
    const nav_plant *plant = &NAV_PLANTS[unicycle(s) ? NAV_PLANT_UNICYCLE : NAV_PLANT_FIRST_ORDER];
    if (unicycle(s)) {                    /* the arc's end (the planar body's: T u exactly) */
        plant->hold(dims(s), &pp, qh, u, OPT(hold), x);
        turn = fabs(x[0] - qh[0]), move = hypot(x[1] - qh[1], x[2] - qh[2]);
    } else {
        turn = fabs(OPT(hold) * u[0]), move = OPT(hold) * hypot(u[1], u[2]);
    }
    if (turn > NAV_SERVO_STEP || move > NAV_SERVO_STEP * depth0) return 0;
    int substeps = nav_substeps(OPT(substeps));
    for (int k = 1; k <= substeps; ++k) {
        plant->hold(dims(s), &pp, qh, u, OPT(hold) * k / substeps, x);
        nav_call(&s->work, navservo_sense, x, s->model, NULL, z, &v, depth, &vis);
        if (!(vis > 0.5)) return 0;
        for (int i = 0; i < 3; ++i) if (fabs(z[i] - z0[i]) > NAV_SERVO_STEP * ze) return 0;
    }
    return 1;
}

/* Halve the first-order command u at qh until it is a step (is_step): near the boundary of V the
 * barrier clock's speed is unbounded, and where the edge is nearly edge-on a leap of metres moves
 * the image by little; a leap the certificate allows is still no way to travel. */
static void bound_step(nav_servo *s, const double *qh, double *u)
{
    double z0[3], v, depth[3], vis;
    nav_call(&s->work, navservo_sense, qh, s->model, NULL, z0, &v, depth, &vis);
    double near = fmin(depth[0], fmin(depth[1], depth[2]));
    for (int j = 0; j < NAV_HOLD_HALVINGS && !is_step(s, qh, u, z0, near); ++j)
        for (int i = 0; i < 3; ++i) u[i] *= 0.5;
}

/* The unicycle's nf on a held command u from qh (nav_across_ops' ctx): the phi (and 1 - phi) its cuts may reach. */
typedef struct {
    nav_servo *s;
    const double *qh, *u;
    double phi, omp;
} held_arc;

static void seen(void *ctx, double *share, double *phi)
{
    const nav_servo *s = ((held_arc *)ctx)->s;
    *share = s->seen_share;
    *phi = s->seen_phi;
}

static double rollout(nav_servo *s, const double *q, int precise);

/* Held commands (sampled): the servo's own mode down, rolled out on the model (rollout).  Continuous (the camera
 * loop's): the model's down flow (nav_unicycle_landing) at the simulator's default integration. */
double nav_servo_landing(nav_servo *s, const double *q, int precise)
{
    if (OPT(hold) > 0) return rollout(s, q, precise);
    nav_sim_options o = {.plant = NAV_PLANT_UNICYCLE, .camera = OPT(camera), .mount_theta = OPT(mount_theta),
                         .mount_x = OPT(mount_x), .mount_y = OPT(mount_y), .unicycle_law = NAV_UNICYCLE_LAW_DOWN,
                         .flow = NAV_FLOW_BARRIER, .metric = OPT(metric), .inertia = OPT(inertia), .gain = OPT(gain),
                         .vmax = OPT(umax), .substeps = 1};
    nav_run_limits run = {.tol = NAV_ACROSS_LANDING_TOL, .t_max = INFINITY, .max_steps = NAV_ACROSS_LANDING_STEPS,
                          .rtol = NAV_ACROSS_LANDING_RTOL, .atol = NAV_ACROSS_LANDING_ATOL,
                          .h0 = NAV_ACROSS_LANDING_H0, .scale = OPT(metric_scale)};
    return nav_unicycle_landing(s->fn, q, s->model, s->goal, s->qstar, &o, &run, precise, &s->evals);
}

static double landing(void *ctx, const double *q, int precise) { return nav_servo_landing(((held_arc *)ctx)->s, q, precise); }

/* The held command cut to a fraction h (the same arc, run h as far): in the model's V at each substep (and every
 * sigma point, as the command's check: robustly_inside), phi at its end not above what its certificate allows. */
static int cut(void *ctx, double h, double *x)
{
    held_arc *a = ctx;
    nav_servo *s = a->s;
    double v[3] = {h * a->u[0], h * a->u[1], 0}, y[3], scratch[3];
    int substeps = nav_substeps(OPT(substeps)), robust = OPT(estimator) == NAV_ESTIMATOR_EKF && OPT(noise) > 0;
    for (int k = 1; k <= substeps; ++k) {
        arc(s, a->qh, v, OPT(hold) * k / substeps, y);
        if (!model_sees(s, y) || (robust && !robustly_inside(s, y))) return 0;
    }
    memset(x, 0, NAV_MAX_X * sizeof *x);
    memcpy(x, y, sizeof y);
    if (nav_unicycle_command(s, NULL, x, scratch) != NAV_LAW_OK) return 0;
    return a->phi < 0.5 ? s->seen_phi <= a->phi : s->seen_omp >= a->omp;
}

/* The law seen at the cut the bisection kept (nav_across_ops.refresh). */
static void refresh(void *ctx, const double *x)
{
    double scratch[3];
    nav_unicycle_command(((held_arc *)ctx)->s, NULL, x, scratch);
}

/* The hybrid's switches for the unicycle's nf command u held from qh (nav_across_after): decided where the model
 * base's arc ends, the next frame's pose; a crossing of the goal's stable manifold shortens u to end on it. */
static void switch_modes(nav_servo *s, const double *qh, double *u)
{
    held_arc a = {.s = s, .qh = qh, .u = u, .phi = s->seen_phi, .omp = s->seen_omp};
    if (allowed_level(s) > a.phi) a.phi = allowed_level(s), a.omp = 1 - a.phi;
    double xn[NAV_MAX_X] = {0}, h = 1, scratch[3];
    arc(s, qh, u, OPT(hold), xn);
    if (nav_unicycle_command(s, NULL, xn, scratch) != NAV_LAW_OK) return;
    nav_across_ops ops = {.landing = landing, .seen = seen, .cut = cut, .refresh = refresh, .ctx = &a};
    if (nav_across_after(&s->across, &ops, &h, xn) && h < 1) u[0] *= h, u[1] *= h;
}

/* The command u at the pose qh: the law's; a certified law's bounded (first order) and shortened
 * (nav_shorten_hold).  The unicycle's nf across, whose held arc leaves the curved level set, first takes twice
 * the down direction's share (s->across_descent, from NAV_ACROSS_DESCENT up to 1) until its command needs no
 * shortening (a halving: a speed limit's rescaling is none) and is certain; then it switches its mode
 * (switch_modes).  Its rollouts (law nf-down) never switch. */
static int command_at(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *u)
{
    int hybrid = unicycle(s) && OPT(law) == NAV_LAW_NF && OPT(hold) > 0;
    for (s->across_descent = NAV_ACROSS_DESCENT;; s->across_descent = fmin(2 * s->across_descent, 1)) {
        int st = nav_servo_law(s, zm, qh, qdot, u);
        if (st == NAV_LAW_OK && hybrid && nav_across_watch(&s->across, s->seen_phi))   /* the frame's phi rose */
            st = nav_servo_law(s, zm, qh, qdot, u);
        if (st != NAV_LAW_OK || !s->certified) return st;
        if (!second_order(s)) {
            for (int i = 0; i < 3; ++i) u[i] = ldexp(u[i], -s->halvings);
            bound_step(s, qh, u);
        }
        double x0[NAV_MAX_X] = {qh[0], qh[1], qh[2], 0, 0, 0}, bounded[3] = {u[0], u[1], u[2]};
        if (second_order(s)) for (int i = 0; i < 3; ++i) x0[3 + i] = qdot[i];
        nav_plant_params pp = nav_servo_plant_params(s);
        nav_hold_check h = {.plant = &NAV_PLANTS[OPT(plant)], .params = &pp, .dims = dims(s), .certificate = certificate,
                            .inside = model_sees, .ctx = s,
                            .hold = OPT(hold), .substeps = nav_substeps(OPT(substeps)), .umax = OPT(umax),
                            .second_order = second_order(s),
                            .robust = OPT(estimator) == NAV_ESTIMATOR_EKF && OPT(noise) > 0 ? robustly_inside : NULL,
                            .reach = OPT(plant) == NAV_PLANT_FIRST_ORDER && OPT(noise) == 0 ? NAV_HOLD_REACH : 1};
        int certain = nav_shorten_hold(&h, x0, u) || !h.robust;
        int shortened = nav_norm(u, 3) < 0.75 * nav_norm(bounded, 3);
        if (across(s) && (shortened || !certain) && s->across_descent < 1) continue;
        if (!certain) return NAV_LAW_UNCERTAIN;
        if (hybrid) switch_modes(s, qh, u);
        return NAV_LAW_OK;
    }
}

/* Where the servo's mode down (law nf-down, told of no noise), held frame after frame on the model base from q,
 * comes to rest: 0 if within NAV_ACROSS_LANDING_TOL of the goal (precise: a thousandth of it), else the base's
 * lateral offset from its goal pose where the share falls below NAV_ACROSS_SIDE_REST (precise:
 * NAV_ACROSS_HELD_REST), the body stops, or after NAV_ACROSS_LANDING_STEPS frames. */
static double rollout(nav_servo *s, const double *q, int precise)
{
    static const double rest[3] = {0, 0, 0};
    nav_servo r = *s;
    r.opt.law = NAV_LAW_NF_DOWN;
    r.opt.noise = 0;
    r.evals = 0;
    double x[3] = {q[0], q[1], q[2]}, y[3], u[3], p[3], d[3], tol = NAV_ACROSS_LANDING_TOL * (precise ? 1e-3 : 1);
    double rest_share = precise ? NAV_ACROSS_HELD_REST : NAV_ACROSS_SIDE_REST;
    for (long k = 0; k < NAV_ACROSS_LANDING_STEPS; ++k) {
        if (nav_pose_error(&NAV_PLANAR, x, s->qstar, OPT(metric_scale)) <= tol) {
            s->evals += r.evals;
            return 0;
        }
        if (command_at(&r, NULL, x, rest, u) != NAV_LAW_OK || r.seen_share < rest_share) break;
        arc(&r, x, u, OPT(hold), y);
        for (int i = 0; i < 3; ++i) d[i] = y[i] - x[i];
        if (nav_scaled_norm(&NAV_UNICYCLE, d, 3, OPT(metric_scale))
            <= 1e-15 * (1 + nav_scaled_norm(&NAV_UNICYCLE, x, 3, OPT(metric_scale))))
            break;
        memcpy(x, y, sizeof x);
    }
    s->evals += r.evals;
    nav_plant_params pp = nav_servo_plant_params(s);
    nav_unicycle_posture(&pp, x, s->qstar, p, NULL);
    return p[1];
}

/* The command that stops: zero, or the braking torque -K_d qdot (limited). */
static void stop(const nav_servo *s, const double *qdot, double *u)
{
    for (int i = 0; i < 3; ++i) u[i] = second_order(s) ? -OPT(damping) * qdot[i] : 0.0;
    nav_limit(u, 3, OPT(umax));
}

/* One period of the command held: the model plant's displacement, pushed onto the recent
 * periods, the pose estimate moved by it and its uncertainty grown; the velocity moves on. */
static void advance(nav_servo *s)
{
    double T = OPT(hold), d[3];
    for (int i = 0; i < 3; ++i) {
        d[i] = second_order(s) ? T * s->v[i] + 0.5 * T * T * s->u[i] : T * s->u[i];
        if (second_order(s)) s->v[i] += T * s->u[i];
    }
    int turning = unicycle(s) && (s->u[0] != 0 || s->u[1] != 0);
    if (unicycle(s)) {                    /* the arc from the estimate; without one (a supervisor's command,
                                           * nav_servo_hold), nav_servo_present replays it from the first frame */
        double x[3];
        if (s->have_pose) arc(s, s->q, s->u, T, x);
        for (int i = 0; i < 3; ++i) d[i] = s->have_pose ? x[i] - s->q[i] : 0;
    }
    memmove(s->moved[1], s->moved[0], NAV_SERVO_MAX_DELAY * sizeof s->moved[0]);
    memcpy(s->moved[0], d, sizeof d);
    memmove(s->held[1], s->held[0], NAV_SERVO_MAX_DELAY * sizeof s->held[0]);
    memcpy(s->held[0], s->u, sizeof s->u);
    if (d[0] != 0 || d[1] != 0 || d[2] != 0 || turning) s->still = 0;
    else if (s->still == 0) s->restart = 1;   /* at rest: the filter starts over from frames of this pose */
    if (s->have_pose) {
        for (int i = 0; i < 3; ++i) s->q[i] += d[i];
        NAV_ESTIMATORS[OPT(estimator)].predict(s);
    }
}

void nav_servo_present(nav_servo *s, const double *since, const double *q, double *qh)
{
    if (!unicycle(s)) {
        for (int i = 0; i < 3; ++i) qh[i] = q[i] + since[i];
        return;
    }
    double x[3] = {q[0], q[1], q[2]}, next[3];
    for (int j = (int)OPT(delay) - 1; j >= 0; --j) {   /* the oldest period first */
        arc(s, x, s->held[j], OPT(hold), next);
        for (int i = 0; i < 3; ++i) s->moved[j][i] = next[i] - x[i], x[i] = next[i];
    }
    memcpy(qh, x, 3 * sizeof *x);
}

/* Whether zm is an ordered triple inside the model's image. */
static int detected(const nav_servo *s, const double *zm)
{
    double ze = s->model[0] * s->model[NAV_PREPARED_TAN_ALPHA];
    return -ze < zm[0] && zm[0] < zm[1] && zm[1] < zm[2] && zm[2] < ze;
}

static int step(nav_servo *s, const double *z, double t, const double *qdot, double *u)
{
    static const double rest[3] = {0, 0, 0};
    int delay = (int)OPT(delay), status;
    if (z && !(isfinite(z[0]) && isfinite(z[1]) && isfinite(z[2]))) return NAV_SERVO_E_MEASUREMENT;
    if (!isfinite(t) || (s->frames > 0 && !(t > s->t))) return NAV_SERVO_E_TIME;
    if (second_order(s) && !(qdot && isfinite(qdot[0]) && isfinite(qdot[1]) && isfinite(qdot[2])))
        return NAV_SERVO_E_VELOCITY;
    if (!second_order(s)) qdot = rest;
    if (s->frames > 0) {                  /* every whole period since the last frame held its command */
        double periods = fmin(fmax(round((t - s->t) / OPT(hold)), 1), NAV_SERVO_MAX_PERIODS);
        for (int j = 0; j < (int)periods; ++j) advance(s);
    }
    s->t = t;
    s->frames++;
    if (z && detected(s, z)) {
        double since[3] = {0, 0, 0}, qh[3], zl[3], facing, depth[3], vis;
        for (int j = 0; j < delay; ++j) for (int i = 0; i < 3; ++i) since[i] += s->moved[j][i];
        if (NAV_ESTIMATORS[OPT(estimator)].estimate(s, z, since, qh) == NAV_LAW_OK) {
            memcpy(s->q, qh, sizeof qh);
            s->have_pose = 1;
            memcpy(zl, z, sizeof zl);     /* a law that reads the image gets the model image of the pose now */
            if (delay > 0 || OPT(estimator) != NAV_ESTIMATOR_FRAME)
                nav_call(&s->work, navservo_sense, qh, s->model, NULL, zl, &facing, depth, &vis);
            int st = command_at(s, zl, qh, qdot, s->u);
            if (st == NAV_LAW_OK && nav_servo_watch(s, t)) st = command_at(s, zl, qh, qdot, s->u);
            status = st == NAV_LAW_OK ? NAV_SERVO_OK : st == NAV_LAW_SINGULAR ? NAV_SERVO_SINGULAR : NAV_SERVO_PREDICTED;
            if (st == NAV_LAW_OK) goto done;
            if (st == NAV_LAW_UNCERTAIN) { status = NAV_SERVO_UNCERTAIN; goto done; }   /* u: the stop */
        }
    }
    if (s->have_pose) {                   /* no usable frame: act on the prediction */
        double zl[3], facing, depth[3], vis;
        nav_call(&s->work, navservo_sense, s->q, s->model, NULL, zl, &facing, depth, &vis);
        int st = vis > 0.5 ? command_at(s, zl, s->q, qdot, s->u) : NAV_LAW_UNUSABLE;
        status = st == NAV_LAW_OK ? NAV_SERVO_PREDICTED : st == NAV_LAW_SINGULAR ? NAV_SERVO_SINGULAR : NAV_SERVO_WAITING;
        if (st == NAV_LAW_OK) goto done;
        if (st == NAV_LAW_UNCERTAIN) { status = NAV_SERVO_UNCERTAIN; goto done; }
    } else {
        status = NAV_SERVO_WAITING;
    }
    stop(s, qdot, s->u);
done:
    memcpy(s->v, qdot, sizeof s->v);
    memcpy(u, s->u, sizeof s->u);
    return status;
}

int nav_servo_step(nav_servo *s, const double *z, double t, const double *qdot, double *u)
{
    nav_servo before = *s;                /* bad input changes nothing, an overflowing command included */
    double out[3];
    int status = step(s, z, t, qdot, out);
    if (status >= 0 && !(isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2]))) {
        *s = before;
        return NAV_SERVO_E_OVERFLOW;
    }
    if (status >= 0) memcpy(u, out, sizeof out);
    return status;
}

int nav_servo_boosts(const nav_servo *s) { return s->boosts; }

int nav_servo_halvings(const nav_servo *s) { return s->halvings; }

int nav_servo_law_mode(const nav_servo *s) { return unicycle(s) && OPT(law) == NAV_LAW_NF ? s->across.mode : NAV_MODE_DOWN; }

const double *nav_servo_pose(const nav_servo *s) { return s->have_pose ? s->q : NULL; }

void nav_servo_hold(nav_servo *s, const double *u) { memcpy(s->u, u, sizeof s->u); }

const double *nav_servo_covariance(const nav_servo *s)
{
    return s->have_pose && OPT(estimator) == NAV_ESTIMATOR_EKF ? s->P : NULL;
}

void nav_servo_reset(nav_servo *s)
{
    memset(s->u, 0, sizeof s->u);
    memset(s->v, 0, sizeof s->v);
    memset(s->q, 0, sizeof s->q);
    memset(s->P, 0, sizeof s->P);
    memset(s->moved, 0, sizeof s->moved);
    memset(s->held, 0, sizeof s->held);
    memset(s->zsum, 0, sizeof s->zsum);
    s->still = 0;
    s->restart = 0;
    s->t = 0;
    s->frames = 0;
    s->evals = 0;
    s->have_pose = 0;
    s->certified = 0;
    nav_servo_idle(s, 0);                 /* the watch starts over, with no boost */
    if (OPT(hold) > 0) nav_across_init(&s->across, (long)ceil(NAV_ACROSS_TIME / OPT(hold)), NAV_ACROSS_HELD_TURN);
    else nav_across_init(&s->across, NAV_ACROSS_STEPS, INFINITY);   /* the camera loop's continuous: the simulator's */
    s->across_descent = NAV_ACROSS_DESCENT;
    s->seen_share = 1, s->seen_phi = s->seen_omp = NAN;
    s->halvings = 0;
    s->calm = 0;
}

int nav_servo_setup(nav_servo *s, const nav_navfn *fn, const double *model, const double *goal,
                    const double *zstar, const double *qstar, const nav_servo_options *opt)
{
    double z[3];
    if (fn->n_geometry > NAV_SERVO_MAX_INPUT || fn->n_goal > NAV_SERVO_MAX_INPUT) return NAV_SERVO_E_BLOWUP;
    if (!serves_law(opt->law, opt->plant)) return NAV_SERVO_E_LAW;
    s->fn = fn;
    memcpy(s->model, model, fn->n_geometry * sizeof(double));
    memcpy(s->goal, goal, fn->n_goal * sizeof(double));
    memcpy(s->zstar, zstar, sizeof s->zstar);
    memcpy(s->qstar, qstar, sizeof s->qstar);
    s->opt = *opt;
    nav_call(&s->work, navservo_interaction, qstar, model, NULL, z, s->lstar, NULL, NULL);
    s->far_inertia = nav_far_inertia_at(&s->work, fn, qstar, model, goal, OPT(metric_scale));
    nav_servo_reset(s);
    if (!(isfinite(z[0]) && isfinite(z[1]) && isfinite(z[2]))) return NAV_SERVO_E_GOAL;
    double y[3], slope[3], rates[3], k = nav_goal_k(fn, goal);
    if (!nav_goal_blowup(&s->work, fn, model, zstar, y, slope)) return NAV_SERVO_E_BLOWUP;
    nav_damping_weights(goal, slope, k, s->damping_weights);
    nav_gain_rule(s->lstar, goal, slope, k, OPT(metric), OPT(inertia), OPT(metric_scale), rates);
    s->slowest_rate = OPT(gain) * rates[0];
    double root_w[3], ze = model[0] * model[NAV_PREPARED_TAN_ALPHA];  /* U = sum w_i dz_i^2 / 2 near the goal */
    double sigma = fmax(NAV_SERVO_CONFIDENCE * OPT(noise), NAV_WATCH_SETTLED * ze);
    nav_goal_root_weights(goal, slope, k, root_w);
    s->noise_floor = (second_order(s) ? OPT(gain) : 1.0) * 0.5 * sigma * sigma
                     * (root_w[0] * root_w[0] + root_w[1] * root_w[1] + root_w[2] * root_w[2]);
    return 0;
}

static int finite_all(const double *v, int n)
{
    for (int i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
    return 1;
}

/* The problem of p prepared: its navigation function, the model's prepared geometry, the goal image z and
 * its blow-up y* (the goal input, with k) and slope. */
typedef struct {
    const nav_navfn *fn;
    double model[NAV_SERVO_MAX_INPUT], goal[NAV_SERVO_MAX_INPUT], z[3], slope[3];
} problem;

/* The checks of the camera, the edge, k and the blow-up: 0 with p's navigation function in *fn, or the
 * NAV_SERVO_E_* naming the parameter that is wrong. */
static int check_problem(const nav_servo_params *p, const nav_navfn **fn)
{
    *fn = NULL;
    if (!(isfinite(p->focal_length) && p->focal_length > 0 && p->half_angle > 0 && p->half_angle < M_PI / 2
          && finite_all(p->world_in_camera, 3)))
        return NAV_SERVO_E_CAMERA;
    if (!(finite_all(p->features, 3) && finite_all(p->edge_frame, 3) && p->features[0] < p->features[1]
          && p->features[1] < p->features[2]))
        return NAV_SERVO_E_EDGE;
    if (!(isfinite(p->k) && p->k > NAV_K_MIN)) return NAV_SERVO_E_K;
    for (int i = 0; p->blowup && i < NAV_N_NAVFNS; ++i) {
        const nav_navfn *f = &NAV_NAVFNS[i];
        if (strcmp(f->blowup, p->blowup) != 0) continue;
        if (f->k == p->k) { *fn = f; break; }
        if (f->k == 0) *fn = f;
    }
    return *fn == NULL || strlen(p->blowup) > 40 ? NAV_SERVO_E_BLOWUP : 0;
}

/* The checked problem of p (check_problem's fn) prepared into pr: 0, or NAV_SERVO_E_GOAL (the goal not finite
 * or the edge not in view there), NAV_SERVO_E_BLOWUP (no such blow-up function). */
static int prepare(nav_work *work, const nav_servo_params *p, const nav_navfn *fn, problem *pr)
{
    double y[3], v, depth[3], vis;
    double raw[11] = {p->focal_length, p->half_angle, p->features[0], p->features[1], p->features[2],
                      p->world_in_camera[0], p->world_in_camera[1], p->world_in_camera[2],
                      p->edge_frame[0], p->edge_frame[1], p->edge_frame[2]};
    pr->fn = fn;
    nav_call(work, navservo_prepare, raw, NULL, NULL, pr->model, NULL, NULL, NULL);
    if (!finite_all(p->goal, 3)) return NAV_SERVO_E_GOAL;
    nav_call(work, navservo_sense, p->goal, pr->model, NULL, pr->z, &v, depth, &vis);
    if (!(vis > 0.5)) return NAV_SERVO_E_GOAL;
    if (!nav_goal_blowup(work, fn, pr->model, pr->z, y, pr->slope)) return NAV_SERVO_E_BLOWUP;
    pr->goal[0] = y[0], pr->goal[1] = y[1], pr->goal[2] = y[2], pr->goal[3] = p->k;
    return 0;
}

int nav_servo_init(nav_servo *s, const nav_servo_params *p)
{
    const nav_navfn *fn;
    problem pr;
    int err = check_problem(p, &fn);
    if (err) return err;
    if (!((unsigned)p->metric < NAV_N_METRIC && serves_law(p->law, p->plant)))
        return NAV_SERVO_E_LAW;
    if (!((unsigned)p->camera < NAV_N_VIEW && finite_all(p->mount, 3))) return NAV_SERVO_E_PLANT;
    if (!(isfinite(p->gain) && p->gain > 0 && isfinite(p->inertia) && p->inertia > 0 && isfinite(p->damping)
          && p->damping >= 0 && isfinite(p->umax) && p->umax >= 0))
        return NAV_SERVO_E_GAIN;
    if (!(isfinite(p->rate) && p->rate > 0 && p->substeps >= 1 && p->substeps <= NAV_MAX_SUBSTEPS))
        return NAV_SERVO_E_RATE;
    if (!(p->delay >= 0 && p->delay <= NAV_SERVO_MAX_DELAY)) return NAV_SERVO_E_DELAY;
    if (!((unsigned)p->estimator < NAV_N_ESTIMATOR)) return NAV_SERVO_E_ESTIMATOR;
    if (!(isfinite(p->noise) && p->noise >= 0)) return NAV_SERVO_E_NOISE;
    if ((err = prepare(&s->work, p, fn, &pr))) return err;
    nav_servo_options opt = {.law = p->law, .estimator = p->estimator, .plant = p->plant, .camera = p->camera,
                             .mount_theta = p->mount[0], .mount_x = p->mount[1], .mount_y = p->mount[2],
                             .metric = p->metric,
                             .inertia = p->inertia, .gain = p->gain, .damping = p->damping, .umax = p->umax,
                             .hold = 1.0 / p->rate, .delay = p->delay, .noise = p->noise, .substeps = p->substeps,
                             .metric_scale = p->features[2] - p->features[0]};
    return nav_servo_setup(s, pr.fn, pr.model, pr.goal, pr.z, p->goal, &opt);
}

/* p's problem prepared, with the interaction matrix L = dz/dq at the goal as the image-space function gives it
 * (EdgeController's L): 0, or the NAV_SERVO_E_* naming the parameter that is wrong. */
static int goal_interaction(nav_work *work, const nav_servo_params *p, problem *pr, double *J)
{
    const nav_navfn *fn;
    nav_image_eval star;
    int err = check_problem(p, &fn);
    if (err || (err = prepare(work, p, fn, pr))) return err;
    double x[6] = {p->goal[0], p->goal[1], p->goal[2], 0, 0, 0};
    if (!nav_image_at(work, fn, x, pr->model, pr->goal, &star)) return NAV_SERVO_E_GOAL;
    memcpy(J, star.L, sizeof star.L);
    return 0;
}

int nav_servo_inertia(const nav_servo_params *p, double *inertia)
{
    nav_work work;
    problem pr;
    double J[9];
    int err = goal_interaction(&work, p, &pr, J);
    if (err) return err;
    *inertia = nav_inertia_rule(J, p->features[2] - p->features[0]);
    return 0;
}

int nav_servo_gain(const nav_servo_params *p, double *gain)
{
    nav_work work;
    problem pr;
    double J[9], rates[3];
    int err = goal_interaction(&work, p, &pr, J);
    if (err) return err;
    if (!((unsigned)p->metric < NAV_N_METRIC)) return NAV_SERVO_E_LAW;
    if (!nav_servo_serves(p->plant)) return NAV_SERVO_E_LAW;
    if (p->metric == NAV_METRIC_IMAGE && !(isfinite(p->inertia) && p->inertia > 0)) return NAV_SERVO_E_GAIN;
    int held_velocity = p->plant == NAV_PLANT_FIRST_ORDER || p->plant == NAV_PLANT_UNICYCLE;
    if (held_velocity && !(isfinite(p->rate) && p->rate > 0)) return NAV_SERVO_E_RATE;
    double g = nav_gain_rule(J, pr.goal, pr.slope, p->k, p->metric, p->inertia, p->features[2] - p->features[0], rates);
    *gain = held_velocity ? nav_sampled_gain(g, g * rates[2], p->rate) : g;
    return 0;
}

const char *nav_servo_message(int code)
{
    switch (code) {
    case NAV_SERVO_OK: return "the command of this frame";
    case NAV_SERVO_PREDICTED: return "no usable frame: the command at the pose predicted from the last one";
    case NAV_SERVO_WAITING: return "no usable frame yet: stopped";
    case NAV_SERVO_SINGULAR: return "the law's matrix is singular here: stopped";
    case NAV_SERVO_UNCERTAIN: return "the estimate is too uncertain to certify a move: stopped, waiting for frames";
    case NAV_SERVO_E_MEASUREMENT: return "z: the measured feature coordinates must be finite";
    case NAV_SERVO_E_TIME: return "t: the timestamp must be finite and later than the last frame's";
    case NAV_SERVO_E_VELOCITY: return "qdot: the second-order plant needs the finite velocity now";
    case NAV_SERVO_E_OVERFLOW: return "qdot, gain: the command would overflow double here (too large a velocity or gain)";
    case NAV_SERVO_E_CAMERA: return "camera: need a finite focal length > 0, 0 < half-angle < pi/2 and a finite H0";
    case NAV_SERVO_E_EDGE: return "features: need finite pi1 < pi2 < pi3 and a finite edge frame";
    case NAV_SERVO_E_GOAL: return "goal: must be finite with the edge in view";
    case NAV_SERVO_E_K: return "k: must be finite and exceed 7/2";
    case NAV_SERVO_E_BLOWUP: return "blowup: no compiled navigation function has this blow-up";
    case NAV_SERVO_E_LAW:
        return "law, metric, plant: not one of the compiled ones, or a law that does not drive the plant (the "
               "servo's plants: first and second order, and the unicycle with laws nf, nf-down, ibvs-current and polar)";
    case NAV_SERVO_E_PLANT: return "camera, mount: the unicycle's camera must be onboard or fixed, its mount finite";
    case NAV_SERVO_E_GAIN: return "gain, inertia: must be finite and positive; damping, umax: finite and >= 0";
    case NAV_SERVO_E_RATE: return "rate: must be finite and positive, and substeps from 1 to NAV_MAX_SUBSTEPS";
    case NAV_SERVO_E_DELAY: return "delay: whole frames from 0 to NAV_SERVO_MAX_DELAY";
    case NAV_SERVO_E_ESTIMATOR: return "estimator: not one of the compiled ones";
    case NAV_SERVO_E_NOISE: return "noise: must be finite and >= 0 (> 0 with the filter, SE(3))";
    case NAV_SE3_SERVO_E_TARGET:
        return "target: need a finite radius > 0, unit point and tangent vectors, orthogonal to each other";
    case NAV_SE3_SERVO_E_GOAL: return "goal_image: must be finite and the image of a pose in V of the model";
    case NAV_SE3_SERVO_E_LIMIT: return "vmax, wmax: must be finite and >= 0 (0: no limit)";
    case NAV_SE3_SERVO_E_OPTIONS: return "options: nav_se3_check refuses them (a member out of its range)";
    case NAV_SE3_SERVO_E_PLANT: return "plant: first or second order; second order needs law nf, damping finite and > 0, "
                                       "and no speed limits";
    case NAV_SE3_SERVO_E_TWIST: return "twist: the second-order servo needs the finite twist now; the first-order one "
                                       "takes none";
    default: return "unknown status";
    }
}

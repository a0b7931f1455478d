/* What every loop shares: norms and the pose error, small linear algebra, the end of a run,
 * and the zero-order hold over one camera period. */
#include <float.h>
#include <string.h>
#include "nav.h"

int nav_call(nav_work *work, nav_fn f, const double *a, const double *b, const double *c,
             double *r0, double *r1, double *r2, double *r3)
{
    const casadi_real *arg[NAV_MAX_ARG] = {a, b, c};
    casadi_real *res[NAV_MAX_RES] = {r0, r1, r2, r3};
    return f(arg, res, work->iw, work->w, 0);
}

int nav_image_at(nav_work *work, const nav_navfn *fn, const double *x, const double *geometry, const double *goal,
                 nav_image_eval *out)
{
    const casadi_real *arg[NAV_MAX_ARG] = {x, geometry, goal};
    casadi_real *res[NAV_MAX_RES] = {&out->phi, &out->omp, out->grad_z, out->J, out->curv};
    fn->image(arg, res, work->iw, work->w, 0);
    return !isnan(out->phi);
}

double nav_norm(const double *v, int n)
{
    double s = 0;
    for (int i = 0; i < n; ++i) s += v[i] * v[i];
    return sqrt(s);
}

double nav_log_barrier(double phi, double one_minus_phi)
{
    return phi < 0.5 ? -log1p(-phi) : -log(one_minus_phi);
}

double nav_scaled_norm(const double *v, int n, double scale)
{
    double s = 0;
    for (int i = 0; i < n; ++i) {
        double a = i % 3 ? v[i] / scale : v[i];
        s += a * a;
    }
    return sqrt(s);
}

double nav_pose_error(const double *x, const double *goal_q, double scale)
{
    double d[3] = {remainder(x[0] - goal_q[0], 2 * M_PI), x[1] - goal_q[1], x[2] - goal_q[2]};
    return nav_scaled_norm(d, 3, scale);
}

double nav_speed(const double *x)
{
    return sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
}

double nav_det3(const double *A)
{
    return A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) + A[2] * (A[3] * A[7] - A[4] * A[6]);
}

void nav_solve3(const double *W, const double *b, double *x)
{
    double d = nav_det3(W);
    x[0] = (b[0] * (W[4] * W[8] - W[5] * W[7]) - W[1] * (b[1] * W[8] - W[5] * b[2])
            + W[2] * (b[1] * W[7] - W[4] * b[2])) / d;
    x[1] = (W[0] * (b[1] * W[8] - W[5] * b[2]) - b[0] * (W[3] * W[8] - W[5] * W[6])
            + W[2] * (W[3] * b[2] - b[1] * W[6])) / d;
    x[2] = (W[0] * (W[4] * b[2] - b[1] * W[7]) - W[1] * (W[3] * b[2] - b[1] * W[6])
            + b[0] * (W[3] * W[7] - W[4] * W[6])) / d;
}

void nav_solve_spd3(const double *A, const double *b, double *x)
{
    double l00 = sqrt(A[0]), l10 = A[3] / l00, l20 = A[6] / l00;
    double l11 = sqrt(A[4] - l10 * l10), l21 = (A[7] - l20 * l10) / l11;
    double l22 = sqrt(A[8] - l20 * l20 - l21 * l21);
    double y0 = b[0] / l00, y1 = (b[1] - l10 * y0) / l11, y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    x[2] = y2 / l22;
    x[1] = (y1 - l21 * x[2]) / l11;
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00;
}

double nav_image_kinetic(const double *J, double inertia, double scale, const double *qdot)
{
    double zdot[3] = {0}, body = nav_scaled_norm(qdot, 3, scale);
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) zdot[i] += J[3 * i + j] * qdot[j];
    return 0.5 * (zdot[0] * zdot[0] + zdot[1] * zdot[1] + zdot[2] * zdot[2] + inertia * body * body);
}

double nav_image_damping(double damping, double kinetic, double gain)
{
    return damping * (1 + NAV_KINETIC_DAMPING * kinetic / gain);
}

double nav_far_inertia(const double *Jstar, double scale)
{
    double trace = 0;
    for (int i = 0; i < 3; ++i)
        trace += Jstar[3 * i] * Jstar[3 * i]
                 + scale * scale * (Jstar[3 * i + 1] * Jstar[3 * i + 1] + Jstar[3 * i + 2] * Jstar[3 * i + 2]);
    return trace / NAV_IMAGE_CAP;
}

double nav_far_inertia_at(nav_work *work, const nav_navfn *fn, const double *goal_q, const double *geometry,
                          const double *goal, double scale)
{
    nav_image_eval star;
    double x[6] = {goal_q[0], goal_q[1], goal_q[2], 0, 0, 0};
    return nav_image_at(work, fn, x, geometry, goal, &star) ? nav_far_inertia(star.J, scale) : 0;
}

double nav_image_inertia(double inertia, double far_inertia, double phi)
{
    return inertia + phi * phi * far_inertia;
}

void nav_image_drift(const double *J, double far_inertia, double phi, double scale, const double *grad_z,
                     const double *qdot, double *plus)
{
    double phidot = 0;
    for (int i = 0; i < 3; ++i)
        phidot += grad_z[i] * (J[3 * i] * qdot[0] + J[3 * i + 1] * qdot[1] + J[3 * i + 2] * qdot[2]);
    double half = far_inertia * phi * phidot;                  /* mdot / 2 = m_far phi phi' */
    plus[0] = half * qdot[0];
    plus[1] = half * qdot[1] / (scale * scale);
    plus[2] = half * qdot[2] / (scale * scale);
}

void nav_image_direction(const double *J, double inertia, double scale, const double *r, const double *plus,
                         double *out)
{
    double G[9], v[3];
    for (int i = 0; i < 3; ++i) {
        v[i] = J[i] * r[0] + J[3 + i] * r[1] + J[6 + i] * r[2] + (plus ? plus[i] : 0);
        for (int j = 0; j < 3; ++j) G[3 * i + j] = J[i] * J[j] + J[3 + i] * J[3 + j] + J[6 + i] * J[6 + j];
        G[4 * i] += i ? inertia / (scale * scale) : inertia;
    }
    nav_solve_spd3(G, v, out);
}

int nav_verdict(const nav_limits *lim, double t, const double *x, long steps)
{
    if (nav_pose_error(x, lim->goal_q, lim->scale) <= lim->tol
        && (!lim->second_order || nav_scaled_norm(x + 3, 3, lim->scale) <= lim->tol))
        return NAV_END_CONVERGED;
    for (int i = 0; i < 6; ++i) if (!(fabs(x[i]) < lim->diverged_at)) return NAV_END_DIVERGED;
    if (t >= lim->t_max) return NAV_END_TIME_LIMIT;
    if (steps >= lim->max_steps) return NAV_END_STEP_LIMIT;
    return -1;
}

int nav_hold_period(const nav_plant *plant, nav_inside_fn inside, void *ctx, const double *x, const double *u,
                    double T, int substeps, double *xs, double *path)
{
    double prev[2] = {x[1], x[2]};
    int in = 1;
    for (int s = 1; s <= substeps && in; ++s) {
        plant->hold(x, u, T * s / substeps, xs);
        in = inside(ctx, xs);
        if (path) {
            *path += hypot(xs[1] - prev[0], xs[2] - prev[1]);
            prev[0] = xs[1];
            prev[1] = xs[2];
        }
    }
    return in;
}

void nav_limit(double *u, double umax)
{
    double size = nav_norm(u, 3);
    if (umax > 0 && size > umax) for (int i = 0; i < 3; ++i) u[i] *= umax / size;
}

/* Whether the body, braking from x (second order) at a constant torque, stops inside V: within the
 * next period, or with the largest torque umax allowed; checked at `substeps` points of the
 * straight braking path. */
static int can_stop(const nav_hold_check *h, const double *x)
{
    double speed = nav_speed(x), v, xs[6] = {0};
    if (speed == 0) return 1;
    double reach = h->umax > 0 ? fmax(speed / (2 * h->umax), h->hold / 2) : h->hold / 2;  /* distance / speed */
    for (int s = 1; s <= h->substeps; ++s) {
        for (int i = 0; i < 3; ++i) xs[i] = x[i] + x[3 + i] * reach * s / h->substeps;
        if (!h->certificate(h->ctx, xs, &v) || (h->robust && !h->robust(h->ctx, xs))) return 0;
    }
    return 1;
}

/* Whether holding u from x0 for one period stays in V at every substep and ends with the
 * certificate at most v0 and (second order) able to stop in V. */
static int holds_safely(const nav_hold_check *h, const double *x0, const double *u, double v0)
{
    double xs[6], v = 0;
    for (int s = 1; s <= h->substeps; ++s) {
        h->plant->hold(x0, u, h->hold * s / h->substeps, xs);
        if (!h->certificate(h->ctx, xs, &v) || (h->robust && !h->robust(h->ctx, xs))) return 0;
    }
    return v <= v0 && (!h->second_order || can_stop(h, xs));
}

int nav_shorten_hold(const nav_hold_check *h, const double *x0, double *u)
{
    double v0, stop[3] = {0}, cand[3] = {0};
    if (h->second_order) for (int i = 0; i < 3; ++i) stop[i] = -x0[3 + i] / h->hold;
    if (!h->certificate(h->ctx, x0, &v0)) return 1;
    for (int j = 0; j < NAV_HOLD_HALVINGS; ++j) {
        double s = ldexp(1.0, -j);
        for (int i = 0; i < 3; ++i) cand[i] = s * u[i] + (1 - s) * stop[i];
        nav_limit(cand, h->umax);
        if (holds_safely(h, x0, cand, v0)) { memcpy(u, cand, sizeof cand); return 1; }
    }
    memcpy(u, stop, sizeof stop);         /* none held safely: stop (first order: stay where it is) */
    nav_limit(u, h->umax);
    return 0;
}

/* The largest |a_i - b_i| of two triples. */
static double miss3(const double *a, const double *b)
{
    return fmax(fabs(a[0] - b[0]), fmax(fabs(a[1] - b[1]), fabs(a[2] - b[2])));
}

int nav_pose_from_image(nav_work *work, const double *geometry, const double *z, double *q)
{
    double zq[3], v, depth[3], visible, L[9], dq[3], r[3], qn[3];
    nav_call(work, navservo_pose_from_image, z, geometry, NULL, q, NULL, NULL, NULL);
    if (!(isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2]))) return 0;
    nav_call(work, navservo_sense, q, geometry, NULL, zq, &v, depth, &visible);
    if (!(v > 0)) {                               /* rounded to the mirror pose: reflect it back */
        nav_call(work, navservo_mirror_pose, q, geometry, NULL, qn, NULL, NULL, NULL);
        memcpy(q, qn, sizeof qn);
        nav_call(work, navservo_sense, q, geometry, NULL, zq, &v, depth, &visible);
    }
    double scale = fmax(fabs(z[0]), fmax(fabs(z[1]), fabs(z[2]))), miss = miss3(zq, z);
    /* Newton's method on c(q) = z while the image misses z by more than rounding: each step halved until
     * it stays in V and lowers the miss (c is ill-conditioned for crowded images), stopping when none does */
    for (int it = 0; it < NAV_POSE_NEWTON && visible > 0.5 && miss > NAV_POSE_ROUNDING * DBL_EPSILON * scale; ++it) {
        nav_call(work, navservo_interaction, q, geometry, NULL, zq, L, NULL, NULL);
        for (int i = 0; i < 3; ++i) r[i] = z[i] - zq[i];
        nav_solve3(L, r, dq);
        double zn[3], vn, dn[3], visn, step = 1, best = miss;
        for (int half = 0; half < NAV_POSE_HALVINGS && best == miss; ++half, step *= 0.5) {
            for (int i = 0; i < 3; ++i) qn[i] = q[i] + step * dq[i];
            nav_call(work, navservo_sense, qn, geometry, NULL, zn, &vn, dn, &visn);
            if (visn > 0.5 && miss3(zn, z) < miss) best = miss3(zn, z);
        }
        if (!(best < miss)) break;
        memcpy(q, qn, sizeof qn);
        miss = best;
    }
    return 1;
}

/* The image metric G = L^T L + m(q) S of the navigation-function law, its inertia m(q), kinetic energy,
 * damping and drift term, and the barrier potential its certificate is measured in. */
#include <stdio.h>
#include "nav.h"

double nav_log_barrier(double phi, double one_minus_phi)
{
    return phi < 0.5 ? -log1p(-phi) : -log(one_minus_phi);
}

double nav_image_kinetic(const double *J, double inertia, double scale, const double *qdot)
{
    double zdot[3] = {0}, body = nav_scaled_norm(&NAV_PLANAR, qdot, 3, scale);
    nav_mat3_vecadd(J, qdot, zdot);
    return 0.5 * (zdot[0] * zdot[0] + zdot[1] * zdot[1] + zdot[2] * zdot[2] + inertia * body * body);
}

double nav_image_damping(double damping, double kinetic, double gain)
{
    return damping * (1 + NAV_KINETIC_DAMPING * kinetic / gain);
}

void nav_goal_root_weights(const double *ystar, const double *slope, double k, double *root_w)
{
    double D = 1;
    for (int i = 0; i < 2; ++i) for (int j = i + 1; j < 3; ++j) D *= (ystar[i] - ystar[j]) * (ystar[i] - ystar[j]);
    for (int i = 0; i < 3; ++i) root_w[i] = fabs(slope[i]) * sqrt(2.0 / pow(D, 1.0 / k));
}

void nav_damping_weights(const double *ystar, const double *slope, double k, double *rho)
{
    double root_w[3];
    nav_goal_root_weights(ystar, slope, k, root_w);
    double least = fmin(root_w[0], fmin(root_w[1], root_w[2]));
    for (int i = 0; i < 3; ++i) rho[i] = root_w[i] / least;
}

int nav_goal_blowup(nav_work *work, const nav_navfn *fn, const double *geometry, const double *zstar, double *ystar,
                    double *slope)
{
    char name[64];
    snprintf(name, sizeof name, "navservo_blowup_%s", fn->blowup);
    nav_fn blowup = nav_function_named(name);
    for (int i = 0; i < 3; ++i) ystar[i] = slope[i] = NAN;
    if (blowup == NULL) return 0;
    nav_call(work, blowup, zstar, geometry, NULL, ystar, slope, NULL, NULL);
    return 1;
}

void nav_image_brake(const double *J, double inertia, double scale, double damping, const double *rho,
                     double one_minus_phi, const double *qdot, double *brake)
{
    double zdot[3], more[3];
    nav_mat3_vec(J, qdot, zdot);
    double fade = one_minus_phi * one_minus_phi;               /* the goal's stiffness near the goal, not at dV */
    for (int i = 0; i < 3; ++i) zdot[i] *= damping * (rho[i] - 1) * fade;
    nav_image_direction(J, inertia, scale, zdot, NULL, more);
    for (int i = 0; i < 3; ++i) brake[i] = -damping * qdot[i] - more[i];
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
    return nav_image_at(work, fn, x, geometry, goal, &star) ? nav_far_inertia(star.L, scale) : 0;
}

double nav_image_inertia(double inertia, double far_inertia, double phi)
{
    return inertia + phi * phi * far_inertia;
}

void nav_image_drift(const double *J, double far_inertia, double phi, double scale, const double *grad_z,
                     const double *qdot, double *plus)
{
    double phidot = 0, zdot[3];
    nav_mat3_vec(J, qdot, zdot);
    for (int i = 0; i < 3; ++i) phidot += grad_z[i] * zdot[i];
    double half = far_inertia * phi * phidot;                  /* mdot / 2 = m_far phi phi' */
    plus[0] = half * qdot[0];
    plus[1] = half * qdot[1] / (scale * scale);
    plus[2] = half * qdot[2] / (scale * scale);
}

void nav_image_metric(const double *J, double inertia, double scale, double *G)
{
    nav_mat3_gram(J, G);
    for (int i = 0; i < 3; ++i) G[4 * i] += i ? inertia / (scale * scale) : inertia;
}

/* A = B^T G B (symmetric 2x2: A[0], A[1], A[2]) and b = B^T g. */
static void admissible_system(const double *B, const double *G, const double *g, double *A, double *b)
{
    double GB[6] = {0};                               /* GB = G B */
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 2; ++j)
            for (int k = 0; k < 3; ++k) GB[2 * i + j] += G[3 * i + k] * B[2 * k + j];
    A[0] = A[1] = A[2] = b[0] = b[1] = 0;
    for (int k = 0; k < 3; ++k) {
        A[0] += B[2 * k] * GB[2 * k];
        A[1] += B[2 * k] * GB[2 * k + 1];
        A[2] += B[2 * k + 1] * GB[2 * k + 1];
        b[0] += B[2 * k] * g[k];
        b[1] += B[2 * k + 1] * g[k];
    }
}

/* u = A^-1 b, 0 (u NaN) where A is numerically singular. */
static int admissible_solve(const double *A, const double *b, double *u)
{
    double det = A[0] * A[2] - A[1] * A[1];
    if (!(det > NAV_ADMISSIBLE_CANCEL * A[0] * A[2] && isfinite(det))) { u[0] = u[1] = NAN; return 0; }
    u[0] = (A[2] * b[0] - A[1] * b[1]) / det;
    u[1] = (A[0] * b[1] - A[1] * b[0]) / det;
    return 1;
}

int nav_admissible_direction(const double *B, const double *G, const double *g, double *u)
{
    double A[3], b[2];
    admissible_system(B, G, g, A, b);
    return admissible_solve(A, b, u);
}

/* |B u| in the pose's scaled norm. */
static double scaled_speed(const double *B, const double *u, double scale)
{
    double v[3];
    for (int i = 0; i < 3; ++i) v[i] = B[2 * i] * u[0] + B[2 * i + 1] * u[1];
    return sqrt(v[0] * v[0] + (v[1] * v[1] + v[2] * v[2]) / (scale * scale));
}

void nav_level_direction(const double *B, const double *G, const double *g, const double *d, double scale, double *w)
{
    double b[2] = {0, 0};                                     /* b = B^T g; w along J b */
    for (int k = 0; k < 3; ++k) {
        b[0] += B[2 * k] * g[k];
        b[1] += B[2 * k + 1] * g[k];
    }
    double jb[2] = {-b[1], b[0]}, size = scaled_speed(B, jb, scale), down = scaled_speed(B, d, scale);
    w[0] = size > 0 ? jb[0] / size : 0;
    w[1] = size > 0 ? jb[1] / size : 0;
    w[2] = down > 0 ? d[0] / down : 0;
    w[3] = down > 0 ? d[1] / down : 0;
    w[4] = down;
    double Gg[3];                                             /* the admissible share of the gradient, in G */
    nav_solve3(G, g, Gg);
    double whole = g[0] * Gg[0] + g[1] * Gg[1] + g[2] * Gg[2], part = b[0] * d[0] + b[1] * d[1];
    w[5] = whole > 0 ? sqrt(fmax(part, 0) / whole) : 0;
}

void nav_image_direction(const double *J, double inertia, double scale, const double *r, const double *plus,
                         double *out)
{
    double G[9], v[3];                    /* G = J^T J + m S and v = J^T r + plus, in one pass (the law's hot path) */
    for (int i = 0; i < 3; ++i) {
        v[i] = J[i] * r[0] + J[3 + i] * r[1] + J[6 + i] * r[2] + (plus ? plus[i] : 0);
        for (int j = 0; j < 3; ++j) G[3 * i + j] = J[i] * J[j] + J[3 + i] * J[3 + j] + J[6 + i] * J[6 + j];
        G[4 * i] += i ? inertia / (scale * scale) : inertia;
    }
    nav_solve_spd3(G, v, out);
}

int nav_unicycle_descent(nav_work *work, const nav_navfn *fn, const double *q, const double *geometry,
                         const double *goal, const nav_unicycle_metric *m, const nav_plant_params *pp, double *phi,
                         double *omp, double *d, double *w)
{
    double G[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, g[3], B[6];
    if (m->image) {
        nav_image_eval e;
        double x[6] = {q[0], q[1], q[2], 0, 0, 0};
        if (!nav_image_at(work, fn, x, geometry, goal, &e)) { *phi = *omp = NAN; return 0; }
        *phi = e.phi;
        *omp = e.omp;
        nav_image_metric(e.L, nav_image_inertia(m->inertia, m->far_inertia, e.phi), m->scale, G);
        for (int i = 0; i < 3; ++i) g[i] = e.L[i] * e.grad_z[0] + e.L[3 + i] * e.grad_z[1] + e.L[6 + i] * e.grad_z[2];
    } else {
        nav_call(work, fn->eval, q, geometry, goal, phi, omp, g, NULL);
        if (isnan(*phi)) return 0;
    }
    nav_unicycle_field(pp, q, B);
    if (!nav_admissible_direction(B, G, g, d)) return -1;
    if (w != NULL) nav_level_direction(B, G, g, d, m->scale, w);
    return 1;
}

/* The gain rule and the inertia rule (servo.h): the law's gain and the image metric's inertia chosen from
 * the problem at the goal, as navservo's EdgeController chooses them (it calls these). */
#include <string.h>
#include "servo.h"

/* J S^-1/2 = J diag(1, l, l): the interaction matrix with lengths in body lengths. */
static void scaled(const double *J, double scale, double *Jl)
{
    for (int i = 0; i < 9; ++i) Jl[i] = i % 3 ? J[i] * scale : J[i];
}

double nav_inertia_rule(const double *J, double scale)
{
    double Jl[9], sq[3];                     /* the eigenvalues of S^-1/2 L^T L S^-1/2: L S^-1/2's singular values^2 */
    scaled(J, scale, Jl);
    nav_mat3_singular_squares(Jl, sq);
    return NAV_INERTIA_RULE * sq[0];
}

/* The local rates at gain 1 are the eigenvalues of M Hess phi, Hess phi = J^T W J with W = diag(w) (verify,
 * claim 6).  Identity metric: the singular values^2 of W^1/2 J.  Image metric, M = G^-1 with G = S^1/2 (Jl^T
 * Jl + m I) S^1/2, Jl = J S^-1/2 = U Sigma V^T: M Hess phi is similar to D U^T W U D, D = Sigma (Sigma^2 +
 * m)^-1/2, the Gram matrix of F = W^1/2 U D = W^1/2 (Jl V) (Sigma^2 + m)^-1/2: the singular values^2 of F.
 * Neither forms a Gram matrix, so the slowest rate keeps its relative accuracy. */
double nav_gain_rule(const double *J, const double *ystar, const double *slope, double k, int metric,
                     double inertia, double scale, double *rates)
{
    double root_w[3], F[9], sq[3];
    nav_goal_root_weights(ystar, slope, k, root_w);
    if (metric == NAV_METRIC_IDENTITY) {
        memcpy(F, J, sizeof F);
    } else {
        scaled(J, scale, F);
        nav_mat3_singular_squares(F, sq);    /* F = Jl V: orthogonal columns, of squared norms Sigma^2 */
        for (int j = 0; j < 3; ++j) sq[j] = sqrt(F[j] * F[j] + F[3 + j] * F[3 + j] + F[6 + j] * F[6 + j] + inertia);
        for (int i = 0; i < 9; ++i) F[i] /= sq[i % 3];
    }
    for (int i = 0; i < 9; ++i) F[i] *= root_w[i / 3];
    nav_mat3_singular_squares(F, rates);
    return 1 / rates[0];
}

double nav_sampled_gain(double gain, double fastest, double rate)
{
    return fmin(gain, rate * gain / fastest);
}

/* The pose inverse c^-1: the pose whose image is a measured z, backward stable. */
#include <float.h>
#include <string.h>
#include "nav.h"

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

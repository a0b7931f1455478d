/* The camera loop's units: a law and an estimator are one function each, with these signatures,
 * in tables that follow navservo/registry.py.  Internal to camera_loop.c, laws.c, estimators.c. */
#ifndef NAV_CAMERA_LOOP_H
#define NAV_CAMERA_LOOP_H

#include "nav.h"

/* What a law or estimator returns. */
enum { NAV_LAW_OK = 0, NAV_LAW_UNUSABLE = 1, NAV_LAW_SINGULAR = 2 };

typedef struct {
    const nav_loop_problem *p;
    double lstar[9];                  /* the desired interaction matrix L(q^*) of the model */
    double u[3];                      /* the command held from the last usable frame */
    unsigned long long rng;           /* the noise stream */
    int certified;                    /* the last law has a certificate (phi, or an energy) to keep */
    int filtered;                     /* the filter has a state (ekf) */
    double qf[3], Pf[9];              /* the filter's pose now and its covariance */
    long evals;
    nav_limits limits;
    nav_work work;
} nav_loop_ctx;

/* e, the law's error signal, and b, its acceleration feedforward on the second-order plant (left
 * zero by most laws), from the measured image zm, the estimated pose qh and the velocity qdot. */
typedef int (*nav_law_fn)(nav_loop_ctx *c, const double *zm, const double *qh, const double *qdot, double *e,
                          double *b);
/* A pose estimator: estimate gives qh, the pose now, from the measured image zm of a frame taken
 * when the model plant stood `moved` behind where it stands now; predict follows the model plant's
 * displacement over each period (for estimators with a state). */
typedef struct {
    int (*estimate)(nav_loop_ctx *c, const double *zm, const double *moved, double *qh);
    void (*predict)(nav_loop_ctx *c, const double *moved);
} nav_estimator;

extern const nav_law_fn NAV_LAWS[NAV_N_LAW];
extern const nav_estimator NAV_ESTIMATORS[NAV_N_ESTIMATOR];

/* The single-frame pose c^-1(zm) of the model; NAV_LAW_UNUSABLE outside I. */
int nav_estimate_frame(nav_loop_ctx *c, const double *zm, double *qh);

#endif

/* navservo's image servo: from a camera's frames to the command to hold until the next frame.
 *
 * A dependency-free C API (libm only, no allocation): fill a nav_servo_params with the camera,
 * the edge, the goal and the law, nav_servo_init() a nav_servo you own (on the stack or static),
 * then once a frame call nav_servo_step() with the frame's measured feature coordinates and its
 * timestamp; it writes the command (a velocity, or a torque on the second-order plant) to hold
 * until the next frame.  Build with the generated C:
 *
 *   cc -O2 -Igenerated -Iruntime/c your.c runtime/c/servo.c runtime/c/laws.c runtime/c/estimators.c \
 *      runtime/c/call.c runtime/c/mat3.c runtime/c/pose.c runtime/c/metric.c runtime/c/hold.c \
 *      runtime/c/rules.c runtime/c/plants.c generated/navservo_generated.c generated/navservo_batch.c \
 *      generated/navservo_module.c -lm
 *
 * The servo is what navservo's Python ImageServo and the comparison's camera loop run, bit for bit.
 * Each frame: an estimator (estimators.c) gives the pose now from the frame (a frame d periods
 * old is brought to the present with the model plant's displacement under the commands already
 * sent); a law (laws.c) gives the command; a certified law's command (the navigation function's)
 * is bounded (first order: halved until, in a period, no feature's image moves more than NAV_SERVO_STEP
 * image half-widths, and the body turns at most NAV_SERVO_STEP rad and moves at most NAV_SERVO_STEP times
 * its depth) and shortened until the model predicts, one period ahead, a state inside V at every substep
 * with the certificate (phi's order, or the second-order energy) not increased.  With an exact
 * model and no noise that keeps the body in V and the certificate decreasing from frame to frame.
 */
#ifndef NAV_SERVO_H
#define NAV_SERVO_H

#include "nav.h"

#define NAV_SERVO_MAX_DELAY 8             /* frames of latency the servo can compensate */
#define NAV_SERVO_MAX_PERIODS 10000      /* periods between two frames the prediction follows */
#define NAV_SERVO_STEP 0.25              /* a certified first-order step: image, turn and move bounds (is_step) */
#define NAV_SERVO_CONFIDENCE 3.0        /* a filtered estimate's sigma points, in standard deviations */
#define NAV_SERVO_MAX_INPUT 16            /* the largest prepared geometry or goal input it can hold */

/* What nav_servo_step returns.  Non-negative: a command was written, the statuses of
 * navservo/registry.py's SERVO_STATUSES (generated/navservo_enums.h; their names NAV_SERVO_NAMES):
 *   NAV_SERVO_OK          the command of this frame
 *   NAV_SERVO_PREDICTED   no usable frame: the command at the pose predicted from the last one
 *   NAV_SERVO_WAITING     no usable frame yet: stop (zero, or braking torque -K_d qdot)
 *   NAV_SERVO_SINGULAR    the law's matrix is singular here: stop, as WAITING
 *   NAV_SERVO_UNCERTAIN   the filter's estimate is too uncertain to certify a move: stop, as WAITING, while
 *                         frames of the body at rest shrink it
 * Negative: bad input, nothing changed (the servo's state is as before the call). */
enum {
    NAV_SERVO_E_MEASUREMENT = -1,         /* z is not finite */
    NAV_SERVO_E_TIME = -2,                /* t is not finite, or not later than the last frame's */
    NAV_SERVO_E_VELOCITY = -3,            /* the second-order plant needs a finite velocity qdot */
    NAV_SERVO_E_OVERFLOW = -4             /* the command would not be finite in double (qdot or gain too large) */
};

/* What nav_servo_init returns: 0, or which parameter is wrong (nav_servo_message says why). */
enum {
    NAV_SERVO_E_CAMERA = -10, NAV_SERVO_E_EDGE = -11, NAV_SERVO_E_GOAL = -12, NAV_SERVO_E_K = -13,
    NAV_SERVO_E_BLOWUP = -14, NAV_SERVO_E_LAW = -15, NAV_SERVO_E_GAIN = -16, NAV_SERVO_E_RATE = -17,
    NAV_SERVO_E_DELAY = -18, NAV_SERVO_E_ESTIMATOR = -19, NAV_SERVO_E_NOISE = -20
};

/* The servo's parameters, as navservo's Python API takes them (Camera, Edge, EdgeController). */
typedef struct {
    double focal_length, half_angle;      /* f > 0, 0 < alpha < pi/2: the image is (-f tan alpha, f tan alpha) */
    double world_in_camera[3];            /* H0 = (theta, x, y) of the world frame in the camera frame */
    double features[3];                   /* pi1 < pi2 < pi3 along the edge frame's x-axis */
    double edge_frame[3];                 /* the edge frame's pose in the body frame */
    double goal[3];                       /* q* = (theta, x, y), with the edge in view */
    double k;                             /* phi's exponent, > NAV_K_MIN = 7/2 (4 and 6 have specialised code) */
    const char *blowup;                   /* "rational" (navservo's default) or "tan" */
    int law;                              /* NAV_LAW_NF (navservo's), NAV_LAW_IBVS_DESIRED, ... */
    int metric;                           /* NAV_METRIC_IMAGE (default) or NAV_METRIC_IDENTITY */
    double gain, inertia, damping;        /* u = -gain e (- damping qdot + b, second order); inertia m > 0 */
    double umax;                          /* |u| limit, 0: none (second order: damping first) */
    int plant;                            /* NAV_PLANT_FIRST_ORDER (velocity) or NAV_PLANT_SECOND_ORDER (torque) */
    double rate;                          /* frames a second; the command is held 1 / rate */
    int delay;                            /* known latency, whole frames, 0..NAV_SERVO_MAX_DELAY */
    int estimator;                        /* NAV_ESTIMATOR_FRAME (one frame) or NAV_ESTIMATOR_EKF */
    double noise;                         /* the image noise sigma the filter assumes (image units); > 0 with
                                           * the filter also certifies each command for its sigma points */
    int substeps;                         /* visibility checks of a held command per period, 1..NAV_MAX_SUBSTEPS */
} nav_servo_params;

/* The servo: its problem (prepared once) and its state.  Own it; no field is for the caller.  It is
 * plain data: a copy (struct assignment, memcpy) is an independent servo in the same state. */
typedef struct {
    const nav_navfn *fn;
    double model[NAV_SERVO_MAX_INPUT], goal[NAV_SERVO_MAX_INPUT];
    double zstar[3], qstar[3], lstar[9];  /* the goal image, pose and interaction matrix of the model */
    double far_inertia;                   /* the image law's inertia toward dV (nav_far_inertia at the goal) */
    double opt[NAV_N_CMP_OPT];            /* the law's options, by NAV_CMP_OPT_* */
    double u[3], v[3];                    /* the command held and the velocity it was computed with */
    double q[3];                          /* the pose estimate now (valid if have_pose) */
    double P[9];                          /* its covariance (the filter) */
    double moved[NAV_SERVO_MAX_DELAY + 1][3];   /* the model's displacement over each recent period */
    double t;                             /* the last frame's timestamp */
    double zsum[3];                       /* the frames' sum while the body has not moved (the filter) */
    long still;                           /* how many frames that sum holds; 0 once the body moves */
    int restart;                          /* the body came to rest: the next frame starts a new sum */
    long frames, evals;
    int have_pose, certified;
    double damping;                       /* second order: the last law's damping (the nf image law's grows) */
    nav_work work;
} nav_servo;

/* Prepare the servo from parameters: 0, or a NAV_SERVO_E_* naming the parameter that is wrong. */
int nav_servo_init(nav_servo *s, const nav_servo_params *p);
/* Prepare the servo from prepared inputs (navservo's Python side): navigation function fn, the
 * model's prepared geometry, the goal input (y*, k), the goal image z* and pose q*, and the options
 * by NAV_CMP_OPT_* (law, estimator, plant, metric, inertia, gain, damping, umax, hold, delay, noise,
 * substeps).  Returns 0, or NAV_SERVO_E_GOAL if z* is not an image. */
int nav_servo_setup(nav_servo *s, const nav_navfn *fn, const double *model, const double *goal,
                    const double *zstar, const double *qstar, const double *opt);
/* Replace the command the servo holds (after a step) with the one actually sent, u: a supervisor
 * running several servos on one body tells each what the body was given, so that their
 * predictions follow the body. */
void nav_servo_hold(nav_servo *s, const double *u);
/* Start over: no frame seen, no command held. */
void nav_servo_reset(nav_servo *s);
/* One frame: z its measured image (NULL: the edge was not detected), t its timestamp (seconds;
 * later than the last frame's: each whole period since it counts as one held command), qdot the
 * velocity now (second-order plant; NULL for the first order).  A z that is not an ordered
 * triple inside the image counts as not detected.  Writes the command to hold to u; returns
 * a NAV_SERVO_* status. */
int nav_servo_step(nav_servo *s, const double *z, double t, const double *qdot, double *u);
/* The pose estimate now (after the last step), or NULL before the first usable frame. */
const double *nav_servo_pose(const nav_servo *s);
/* The filter's covariance of that estimate (3x3, row-major), or NULL (no filter, or no estimate yet). */
const double *nav_servo_covariance(const nav_servo *s);
/* A sentence for a status or error code. */
const char *nav_servo_message(int code);

/* ---- the rules (rules.c): the gain and inertia navservo's EdgeController chooses by default ---------- */

/* The inertia rule: the inertia m of the image metric G = L^T L + m S at the goal,
 *   m = NAV_INERTIA_RULE x the smallest eigenvalue of S^-1/2 L^T L S^-1/2,
 * L = dz/dq the interaction matrix at p->goal (image units per rad and per metre), S = diag(1, 1/l^2, 1/l^2),
 * l = features[2] - features[0] the edge's length scale (metres): m is in image units squared, and weighs a
 * radian and a body length alike.  It bounds G^-1 where L nearly drops rank, at the price of a fifth of the
 * image speed in the least observable direction at the goal (which the gain rule makes up).  Reads the
 * camera, the edge, the goal, k and the blow-up (not the law's fields).  Writes *inertia and returns 0, or
 * returns the NAV_SERVO_E_* naming the parameter that is wrong (as nav_servo_init: CAMERA, EDGE, K, BLOWUP,
 * GOAL) and leaves *inertia alone.  Use: nav_servo_inertia(&p, &p.inertia). */
#define NAV_INERTIA_RULE 4.0
int nav_servo_inertia(const nav_servo_params *p, double *inertia);
/* The gain rule: the gain (per second) at which the slowest local rate of the law's flow at the goal is 1,
 * as for IBVS; the local rates are the eigenvalues of gain M Hess phi at the goal, M = G^-1 with
 * p->inertia (NAV_METRIC_IMAGE) or I (NAV_METRIC_IDENTITY).  On the first-order plant, held p->rate frames
 * a second, the gain is at most p->rate / (the fastest local rate at gain 1), so that one period moves the
 * fastest mode by at most its whole error (a zero-order hold is unstable past twice that): below the
 * goal's fastest local rate (5.31 a second for navservo's default problem) it is smaller.  This is the
 * gain navservo's ImageServo holds (EdgeController.sampled_gain).  Reads what nav_servo_inertia reads, the
 * metric, the plant, (first order) the rate and (image metric) the inertia, so call it after choosing the
 * inertia.  Writes *gain and returns 0, or returns the NAV_SERVO_E_* naming what is wrong (as
 * nav_servo_inertia; NAV_SERVO_E_LAW for the metric or plant, NAV_SERVO_E_GAIN for an inertia that is not
 * finite and positive, NAV_SERVO_E_RATE for a rate that is not) and leaves *gain alone.
 * Use: nav_servo_gain(&p, &p.gain). */
int nav_servo_gain(const nav_servo_params *p, double *gain);

/* ---- internal: the laws (laws.c) and estimators (estimators.c) the servo runs ---------- */

/* What a law or an estimator returns. */
enum { NAV_LAW_OK = 0, NAV_LAW_UNUSABLE = 1, NAV_LAW_SINGULAR = 2, NAV_LAW_UNCERTAIN = 3 };

/* e, the law's error signal, and b, its acceleration feedforward on the second-order plant (left
 * zero by most laws), from the image zm, the estimated pose qh and the velocity qdot. */
typedef int (*nav_law_fn)(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *e,
                          double *b);
/* A pose estimator: estimate gives qh, the pose now, from the measured image zm of a frame taken
 * when the model plant stood `since` behind where it stands now (the servo's prior pose is s->q
 * when s->have_pose); predict adds one period's uncertainty (for estimators with a covariance). */
typedef struct {
    int (*estimate)(nav_servo *s, const double *zm, const double *since, double *qh);
    void (*predict)(nav_servo *s);
} nav_estimator;

extern const nav_law_fn NAV_LAWS[NAV_N_LAW];
extern const nav_estimator NAV_ESTIMATORS[NAV_N_ESTIMATOR];

/* The rules from the interaction matrix J = dz/dq at the goal (row-major) and the edge's scale l: the inertia
 * rule's m; the gain rule's gain, with the local rates at gain 1 (ascending) in rates, from the goal's blown-up
 * image y*, the blow-up's slope beta'(z*) there, k, the metric and its inertia m. */
double nav_inertia_rule(const double *J, double scale);
double nav_gain_rule(const double *J, const double *ystar, const double *slope, double k, int metric,
                     double inertia, double scale, double *rates);
/* The first-order gain held at rate frames a second: min(gain, rate gain / fastest), fastest the fastest local
 * rate at that gain. */
double nav_sampled_gain(double gain, double fastest, double rate);

/* The single-frame pose c^-1(zm) of the model; NAV_LAW_UNUSABLE outside I. */
int nav_estimate_frame(nav_servo *s, const double *zm, double *qh);
/* The law's command (velocity, or torque on the second-order plant) from the image zm, the pose qh
 * estimated from it and the velocity qdot, limited to umax: NAV_LAW_OK, or why there is none.
 * Sets s->certified if the law has a certificate to keep, and s->damping to its damping. */
int nav_servo_law(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *u);

#endif

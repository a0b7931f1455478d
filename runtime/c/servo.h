/* navservo's image servo: from a camera's frames to the command to hold until the next frame.
 *
 * A dependency-free C API (libm only, no allocation): fill a nav_servo_params with the camera,
 * the edge, the goal and the law, nav_servo_init() a nav_servo you own (on the stack or static),
 * then once a frame call nav_servo_step() with the frame's measured feature coordinates and its
 * timestamp; it writes the command (a velocity, a torque on the second-order plant, or a unicycle's
 * (v, omega)) to hold until the next frame.  Build and install the library libnavservo with CMake, then link it:
 *
 *   cmake -S . -B build && cmake --build build && cmake --install build --prefix P
 *   cc your.c $(pkg-config --cflags navservo) $(pkg-config --libs --static navservo)   # PKG_CONFIG_PATH=P/lib/pkgconfig
 *
 * or, in CMake, find_package(navservo) and link navservo::static or navservo::shared.  Include
 * "servo.h" (installed under P/include/navservo/ with the headers it includes).
 *
 * Units, throughout: angles in radians; lengths (features, edge frame, poses' x and y, H0) in one
 * length unit of your choice (the comparison's and the examples' metres); image coordinates z in
 * the focal length's unit (z = f x / y, the image is (-f tan alpha, f tan alpha)); times in seconds.
 * A pose q and a velocity qdot are (theta, x, y) and (theta', x', y'); a first-order command u is a
 * velocity (rad/s, length/s), a second-order command an acceleration of the unit-mass plant
 * qddot = u (rad/s^2, length/s^2), a unicycle's command (v, omega, 0): its forward speed (length/s) and turn
 * rate (rad/s).  Every array argument of three values is three doubles.
 *
 * Ownership: the caller allocates every struct and array; the library never allocates, keeps no
 * pointer to an argument past the call (a nav_servo holds copies, and a pointer to one of the library's
 * own constant tables; a pointer it returns points into it) and has no global state, so distinct
 * servos may run in distinct threads (one servo is not to be used by two threads at once).
 *
 * (a polygon: nav_polygon_servo_* below; examples/polygon_example.c)
 *
 * The servo is what navservo's Python ImageServo and the comparison's camera loop run, bit for bit.
 * Each frame: an estimator (estimators.c) gives the pose now from the frame (a frame d periods
 * old is brought to the present with the model plant's displacement under the commands already
 * sent); a law (laws.c) gives the command; a certified law's command (the navigation function's)
 * is bounded (first order and the unicycle: halved until, in a period, no feature's image moves more than NAV_SERVO_STEP
 * image half-widths, and the body turns at most NAV_SERVO_STEP rad and moves at most NAV_SERVO_STEP times
 * its depth) and shortened until the model predicts, one period ahead, a state inside V at every substep
 * with the certificate (phi's order, or the second-order energy) not increased.  With an exact
 * model and no noise that keeps the body in V at every substep and the certificate decreasing from frame to
 * frame; the unicycle's hybrid (law NAV_LAW_NF) across a level set, told of no noise, keeps phi at every frame
 * at most the level it set out from instead, and goes down for good where a frame shows phi risen above it (a
 * wrong model: nav_across_watch) (nav_servo_law_mode; docs/unicycle.md).
 */
#ifndef NAV_SERVO_H
#define NAV_SERVO_H

#include "nav.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The library's version (the project's single statement of it: CMake and pyproject.toml read it here). */
#define NAVSERVO_VERSION_MAJOR 0
#define NAVSERVO_VERSION_MINOR 1
#define NAVSERVO_VERSION_PATCH 0
#define NAVSERVO_STRINGIFY_(x) #x
#define NAVSERVO_STRINGIFY(x) NAVSERVO_STRINGIFY_(x)
/* "MAJOR.MINOR.PATCH" */
#define NAVSERVO_VERSION NAVSERVO_STRINGIFY(NAVSERVO_VERSION_MAJOR) "." NAVSERVO_STRINGIFY(NAVSERVO_VERSION_MINOR) \
    "." NAVSERVO_STRINGIFY(NAVSERVO_VERSION_PATCH)

#define NAV_SERVO_MAX_DELAY 8             /* frames of latency the servo can compensate */
#define NAV_SERVO_MAX_PERIODS 10000      /* periods between two frames the prediction follows */
#define NAV_SERVO_STEP 0.25              /* a certified first-order step: image, turn and move bounds (is_step) */
#define NAV_SERVO_CONFIDENCE 3.0        /* a filtered estimate's sigma points, in standard deviations */
/* The watch of the nf image law's certificate (nav_servo_watch): the law stiffens (second order its damping K_d
 * doubles, first order its metric's inertia), at most NAV_WATCH_BOOSTS times, where the certificate's least did
 * not fall to NAV_WATCH_FALL of itself over NAV_WATCH_WINDOW of the goal's slowest time constants (1 / the slowest
 * local rate), and second order also where the energy rose above its least since by NAV_WATCH_RISE of that least
 * and by NAV_WATCH_FLOOR gain (a barrier potential of NAV_WATCH_FLOOR). */
#define NAV_WATCH_RISE 1.0
#define NAV_WATCH_FLOOR 2.0
#define NAV_WATCH_FALL 0.5
#define NAV_WATCH_WINDOW 30.0
#define NAV_WATCH_SETTLED 1e-6          /* an image error this many image half-widths is at the goal */
#define NAV_WATCH_BOOSTS 4
/* Sampled first order, the watch also halves the command (at most NAV_WATCH_HALVINGS halvings standing) where it
 * reversed the last frame's, larger, with the measured certificate risen by more than twice what noise moves it,
 * NAV_WATCH_REVERSALS frames in a row: the loop is too fast for the model's error (a period-2 oscillation that
 * grows until the view is lost); NAV_WATCH_CALM frames without such a reversal undo one halving. */
#define NAV_WATCH_REVERSALS 3
#define NAV_WATCH_HALVINGS 6
#define NAV_WATCH_CALM 30
#define NAV_SERVO_MAX_INPUT NAV_MAX_INPUT /* the largest prepared geometry or goal input it holds (generated) */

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
/* (nav_servo_message gives a sentence for each.) */

/* What nav_servo_init returns: 0, or which parameter is wrong (nav_servo_message says why), the
 * first wrong one in this order:
 *   NAV_SERVO_E_CAMERA     focal_length not finite and > 0, half_angle not in (0, pi/2), or world_in_camera
 *                          not finite
 *   NAV_SERVO_E_EDGE       features not finite and increasing, or edge_frame not finite
 *   NAV_SERVO_E_K          k not finite and > NAV_K_MIN
 *   NAV_SERVO_E_BLOWUP     blowup NULL, or no compiled navigation function has this blow-up (for this k)
 *   NAV_SERVO_E_LAW        law, metric or plant not one of the enumeration's values, or a law that does not
 *                          drive the plant (the unicycle's: NAV_LAW_NF, NAV_LAW_NF_DOWN, NAV_LAW_IBVS_CURRENT,
 *                          NAV_LAW_POLAR; NAV_LAW_POLAR and NAV_LAW_NF_DOWN drive the unicycle only)
 *   NAV_SERVO_E_PLANT      camera not a nav_view_kind, or mount not finite (read whatever the plant)
 *   NAV_SERVO_E_GAIN       gain or inertia not finite and > 0, damping or umax not finite and >= 0 (checked
 *                          whatever the law, metric and plant)
 *   NAV_SERVO_E_RATE       rate not finite and > 0, or substeps not in 1..NAV_MAX_SUBSTEPS
 *   NAV_SERVO_E_DELAY      delay not in 0..NAV_SERVO_MAX_DELAY
 *   NAV_SERVO_E_ESTIMATOR  estimator not one of the enumeration's values
 *   NAV_SERVO_E_NOISE      noise not finite and >= 0
 *   NAV_SERVO_E_GOAL       goal not finite, or the edge not in view of the camera there */
enum {
    NAV_SERVO_E_CAMERA = -10, NAV_SERVO_E_EDGE = -11, NAV_SERVO_E_GOAL = -12, NAV_SERVO_E_K = -13,
    NAV_SERVO_E_BLOWUP = -14, NAV_SERVO_E_LAW = -15, NAV_SERVO_E_GAIN = -16, NAV_SERVO_E_RATE = -17,
    NAV_SERVO_E_DELAY = -18, NAV_SERVO_E_ESTIMATOR = -19, NAV_SERVO_E_NOISE = -20, NAV_SERVO_E_PLANT = -21
};

/* The servo's parameters, as navservo's Python API takes them (Camera, Edge, EdgeController).  C has no
 * defaults: set every field (a designated initialiser leaves the others 0, which substeps, rate, gain and
 * inertia refuse).  navservo's choices are examples/servo_example.c's; the gain and inertia its rules give
 * (nav_servo_inertia, then nav_servo_gain, below). */
typedef struct {
    double focal_length, half_angle;      /* f > 0, 0 < alpha < pi/2: the image is (-f tan alpha, f tan alpha) */
    double world_in_camera[3];            /* H0 = (theta, x, y) of the world frame in the camera frame */
    double features[3];                   /* pi1 < pi2 < pi3 along the edge frame's x-axis */
    double edge_frame[3];                 /* the edge frame's pose in the body frame */
    double goal[3];                       /* q* = (theta, x, y), with the edge in view */
    double k;                             /* phi's exponent, > NAV_K_MIN = 7/2 (4 and 6 have specialised code) */
    const char *blowup;                   /* "rational" (navservo's default) or "tan"; read during
                                           * nav_servo_init only (not kept) */
    nav_law_kind law;                     /* NAV_LAW_NF (navservo's), NAV_LAW_IBVS_DESIRED, ... */
    nav_metric_kind metric;               /* NAV_METRIC_IMAGE (default) or NAV_METRIC_IDENTITY */
    double gain, inertia, damping;        /* u = -gain e (- damping qdot + b, second order), gain > 0 in 1/s;
                                           * inertia m > 0 of the image metric (image units squared;
                                           * checked also where unused); damping K_d >= 0 in 1/s, read on
                                           * the second-order plant only */
    double umax;                          /* limit on the Euclidean norm |u| of the command's three values
                                           * (u's units, mixed as they are), 0: none (second order: damping
                                           * first) */
    nav_plant_kind plant;                 /* NAV_PLANT_FIRST_ORDER (velocity), NAV_PLANT_SECOND_ORDER (torque) or
                                           * NAV_PLANT_UNICYCLE (a differential-drive base: the command is
                                           * (v, omega, 0), forward speed along the base's +y and turn rate,
                                           * laws NAV_LAW_NF (the hybrid: nav_servo_law_mode),
                                           * NAV_LAW_NF_DOWN (its projected gradient alone),
                                           * NAV_LAW_IBVS_CURRENT and NAV_LAW_POLAR;
                                           * examples/unicycle_example.c); not
                                           * NAV_PLANT_UNICYCLE_SECOND_ORDER (the simulator's only) */
    double rate;                          /* frames a second (Hz), > 0; the command is held 1 / rate s */
    int delay;                            /* known latency, whole frames, 0..NAV_SERVO_MAX_DELAY */
    nav_estimator_kind estimator;         /* NAV_ESTIMATOR_FRAME (one frame) or NAV_ESTIMATOR_EKF */
    double noise;                         /* the image noise sigma the filter assumes (image units), >= 0
                                           * (0: none); > 0 with the filter also certifies each command for
                                           * its sigma points */
    int substeps;                         /* visibility checks of a held command per period, 1..NAV_MAX_SUBSTEPS */
    nav_view_kind camera;                 /* the unicycle's camera: NAV_VIEW_ONBOARD (riding on the base, the edge
                                           * a landmark fixed in the world) or NAV_VIEW_FIXED (the body rides
                                           * on the base) */
    double mount[3];                      /* the unicycle's mount (theta, x, y): the camera frame in the base
                                           * frame (onboard), or the body's frame in the base frame (fixed) */
} nav_servo_params;

/* The servo: its problem (prepared once) and its state.  Own it; no field is for the caller.  It is
 * plain data: a copy (struct assignment, memcpy) is an independent servo in the same state. */
typedef struct {
    const nav_navfn *fn;
    double model[NAV_SERVO_MAX_INPUT], goal[NAV_SERVO_MAX_INPUT];
    double zstar[3], qstar[3], lstar[9];  /* the goal image, pose and interaction matrix of the model */
    double far_inertia;                   /* the image law's inertia toward dV (nav_far_inertia at the goal) */
    double damping_weights[3];            /* its damping of each image velocity (nav_damping_weights) */
    nav_servo_options opt;                /* the law's options */
    double u[3], v[3];                    /* the command held and the velocity it was computed with */
    double q[3];                          /* the pose estimate now (valid if have_pose) */
    double P[9];                          /* its covariance (the filter) */
    double moved[NAV_SERVO_MAX_DELAY + 1][3];   /* the model's displacement over each recent period */
    double held[NAV_SERVO_MAX_DELAY + 1][3];    /* the command held over each recent period */
    double t;                             /* the last frame's timestamp */
    double zsum[3];                       /* the frames' sum while the body has not moved (the filter) */
    long still;                           /* how many frames that sum holds; 0 once the body moves */
    int restart;                          /* the body came to rest: the next frame starts a new sum */
    long frames, evals;
    int have_pose, certified;
    double damping;                       /* second order: the last law's damping (the nf image law's grows) */
    double brake[3];                      /* and its braking acceleration: -damping qdot, unless the law brakes
                                           * otherwise (the nf image law's nav_image_brake) */
    double energy;                        /* the nf image law's certificate at the state it last saw (else NaN):
                                           * its energy gain U + T (second order), U (first order) */
    double least_energy;                  /* the least the watch saw since the last boost (or the reset) */
    double mark_energy, mark_t;           /* that least when its window began, and when (NaN: not yet) */
    double slowest_rate;                  /* the slowest local rate at the goal (1/s: the rates at the gain) */
    double noise_floor;                   /* the certificate of an image error of NAV_SERVO_CONFIDENCE noise sigmas
                                           * (at least NAV_WATCH_SETTLED image half-widths): at the goal */
    int boosts;                           /* how often the watch stiffened the law since the reset */
    int reversals;                        /* sampled first order: frames in a row whose command reversed the last */
    int halvings;                         /* how often the watch halved the sampled first-order command */
    int calm;                             /* frames since a command last reversed so */
    double last_energy, energy_jitter;    /* the certificate at the last frame; how much noise moves it */
    nav_across across;                    /* the unicycle's nf: the hybrid's mode (across.c) */
    double across_descent;                /* across: the down direction's share in its command (servo.c) */
    double seen_share, seen_phi, seen_omp;  /* its share of grad phi the base can follow, phi and 1 - phi at the
                                             * pose the law last saw */
    nav_work work;
} nav_servo;

/* Prepare the servo s (yours; p is read during the call only) from parameters: 0, or a NAV_SERVO_E_* naming
 * the parameter that is wrong (above).  After a failure s is not a servo: init it again before stepping it.
 * s and p must not be NULL. */
int nav_servo_init(nav_servo *s, const nav_servo_params *p);
/* Prepare the servo from prepared inputs (navservo's Python side): navigation function fn (an entry of
 * NAV_NAVFNS), the model's prepared geometry (fn->n_geometry values), the goal input (y*, k; fn->n_goal
 * values), the goal image z* and pose q* (3 values each), and the options (all copied; they are not checked
 * here: nav_servo_init checks its parameters).  Returns 0, NAV_SERVO_E_BLOWUP if fn's inputs exceed
 * NAV_SERVO_MAX_INPUT or its blow-up is not compiled, NAV_SERVO_E_LAW if the servo does not serve opt->plant
 * (nav_servo_serves), or NAV_SERVO_E_GOAL if the model's image of q* is not finite.  fn is kept (not copied): it
 * must outlive s, as NAV_NAVFNS' entries do. */
int nav_servo_setup(nav_servo *s, const nav_navfn *fn, const double *model, const double *goal,
                    const double *zstar, const double *qstar, const nav_servo_options *opt);
/* Whether the servo serves this plant: the fully actuated ones and the kinematic unicycle (its law: the
 * navigation function's, projected on the admissible directions, and the comparison's baselines IBVS and the
 * polar posture law).  nav_servo_init and nav_servo_setup refuse the others, and a law that does not drive the
 * plant (NAV_SERVO_E_LAW). */
int nav_servo_serves(nav_plant_kind plant);
/* Replace the command the servo holds (after a step) with the one actually sent, u (3 values, copied; as
 * nav_servo_step's u, not checked): a supervisor running several servos on one body tells each what the body
 * was given, so that their predictions follow the body.  Call it between a step and the next. */
void nav_servo_hold(nav_servo *s, const double *u);
/* Start over: no frame seen, no command held (the parameters kept; the next frame may have any finite t). */
void nav_servo_reset(nav_servo *s);
/* One frame: z its measured image (3 values in image units; NULL: the edge was not detected), t its
 * timestamp (seconds; the first frame's any finite t, then later than the last frame's: the time since is
 * rounded to whole periods 1 / rate, at least 1 and at most NAV_SERVO_MAX_PERIODS, each counted as one period
 * of the held command), qdot the velocity now (3 values; second-order plant; ignored, and may be NULL, for
 * the first order and the unicycle).  A finite z that is not an ordered triple inside the image counts as not detected.
 * Writes the command to hold (3 values; the unicycle's (v, omega, 0)) to u and returns a NAV_SERVO_* status
 * (>= 0); or returns a NAV_SERVO_E_* (< 0: z not finite, t, qdot, overflow) and leaves u and the servo as they
 * were.  u may be
 * the same array as z or qdot. */
int nav_servo_step(nav_servo *s, const double *z, double t, const double *qdot, double *u);
/* How often the watch stiffened the nf image law since the last reset (nav_servo_watch: doubled the second-order
 * damping or the first-order metric's inertia): at most NAV_WATCH_BOOSTS; 0 on an exact model without noise,
 * whose certificate falls. */
int nav_servo_boosts(const nav_servo *s);
/* How many halvings of the sampled first-order nf image law's command stand (nav_servo_watch): 0 to
 * NAV_WATCH_HALVINGS; 0 on an exact model without noise, whose measured certificate does not rise. */
int nav_servo_halvings(const nav_servo *s);
/* The unicycle's nf law's mode for the next frame (the hybrid, across.c): NAV_MODE_DOWN (down the projected
 * gradient) or NAV_MODE_ACROSS (along a level set of phi, toward the goal's stable manifold); NAV_MODE_DOWN for
 * every other law and plant. */
int nav_servo_law_mode(const nav_servo *s);
/* The pose estimate now (after the last step; 3 values, theta, x, y), or NULL before the first usable frame.
 * It points into s: valid while s is, and updated by the next step (read-only). */
const double *nav_servo_pose(const nav_servo *s);
/* The filter's covariance of that estimate (3x3, row-major, in the pose's units squared), or NULL (no filter,
 * or no estimate yet).  It points into s, as nav_servo_pose's. */
const double *nav_servo_covariance(const nav_servo *s);
/* A sentence for a status or error code: a static string, never NULL ("unknown status" for any other code). */
const char *nav_servo_message(int code);

/* ---- the SE(3) image servo (se3_servo.c) -------------------------------------------------
 *
 * A body in space watched by a pinhole camera: the sphere target of navservo's SE3Controller (a sphere marked
 * with a point and a tangent there; nv.SphereTarget).  Fill a nav_se3_servo_params, nav_se3_servo_init() a
 * nav_se3_servo you own, then once a frame call nav_se3_servo_step() with the frame's features zeta =
 * (s_x, s_y, beta, m_x, m_y, tau_x, tau_y) (nv.sense's seven; navservo.sphere_image detects them in pixels): the
 * image of the sphere's centre direction and its angular radius, the marked point's image and the tangent's
 * unit image direction, in image units (f x / z, f y / z).  It writes the twist u = (v, w) to hold until the
 * next frame: the target's velocity in the camera frame, p' = v, R' = [w]x R for the target's pose (R, p) in
 * the camera frame (a camera moving instead: its twist is the opposite, v_c = -v - p x w, w_c = -w).
 *
 * Each frame: the pose is read from the frame (or the pose filter's, estimator NAV_ESTIMATOR_EKF), brought to
 * the present along the twists held since a frame delay periods old, and the law's twist computed there, scaled
 * down whole to the speed limits vmax, wmax; a navigation function's twist (NAV_SE3_LAW_NF, _NF_PAPER) is then
 * halved, up to NAV_SE3_HALVINGS times (then zero), until the model predicts the body in V at each of substeps
 * points of the period with phi not increased.  Second order (params plant NAV_PLANT_SECOND_ORDER) the command is
 * the twist's rate, (v, w)' (nav_se3_rate certifies the law's; nav_se3_servo_step takes the body's twist).  Each step
 * counts as one period, whatever t (frames are taken at
 * the rate).  Units: lengths in the sphere's radius's unit, angles in radians, times in seconds.  examples/
 * se3_example.c servos a simulated camera; navservo's Python ImageServo(SE3Controller, ...) is this servo. */

/* nav_se3_servo_init's codes besides nav_servo_init's NAV_SERVO_E_CAMERA (focal length, half-angle), _LAW (law),
 * _GAIN (gain), _RATE (rate, substeps), _DELAY, _ESTIMATOR and _NOISE (not finite and >= 0; > 0 with the filter). */
enum {
    NAV_SE3_SERVO_E_TARGET = -40,         /* radius not finite and > 0, point or tangent not unit, or not orthogonal */
    NAV_SE3_SERVO_E_GOAL = -41,           /* goal_image not finite, or not the image of a pose in V of the model */
    NAV_SE3_SERVO_E_LIMIT = -42,          /* vmax or wmax not finite and >= 0 */
    NAV_SE3_SERVO_E_OPTIONS = -43,        /* nav_se3_servo_setup: options nav_se3_check refuses */
    NAV_SE3_SERVO_E_PLANT = -44,          /* plant not first or second order; second order: law not NAV_SE3_LAW_NF,
                                           * damping not finite and > 0, or a speed limit set */
    NAV_SE3_SERVO_E_TWIST = -45           /* nav_se3_servo_step: second order needs the finite twist now; first
                                           * order takes none */
};

/* The SE(3) servo's parameters, as navservo's Python API takes them (PinholeCamera, SphereTarget, the goal's
 * image).  C has no defaults: set every field. */
typedef struct {
    double focal_length, half_angle;      /* the camera model: image units f (x/z, y/z); the view's half-angle */
    double radius, point[3], tangent[3];  /* the sphere target: its radius, the marked point's unit normal and
                                           * the unit tangent there, orthogonal to it (within 1e-9) */
    double goal_image[7];                 /* zeta* the camera shows at the goal pose */
    nav_se3_law_kind law;                 /* NAV_SE3_LAW_NF (navservo's), _NF_PAPER, _IBVS_CURRENT, ..., _PBVS */
    nav_estimator_kind estimator;         /* NAV_ESTIMATOR_FRAME (the pose each frame shows) or NAV_ESTIMATOR_EKF */
    double gain;                          /* nf's gain > 0 (0.5 is a unit rate at the goal); checked, and not read,
                                           * for the other laws, whose gain is 1 */
    double rate;                          /* frames a second (Hz), > 0; the twist is held 1 / rate s */
    int delay;                            /* known latency, whole frames, 0..NAV_SERVO_MAX_DELAY */
    double noise;                         /* the image noise sigma the filter assumes (normalized units: f sigma
                                           * on s and m, sigma on beta and the tangent's angle); > 0 with it */
    double vmax, wmax;                    /* speed limits |v| (length/s), |w| (rad/s); 0: none */
    int substeps;                         /* checks of a held twist per period, 1..NAV_MAX_SUBSTEPS */
    nav_plant_kind plant;                 /* NAV_PLANT_FIRST_ORDER: the command is the twist to hold;
                                           * NAV_PLANT_SECOND_ORDER: its rate (v, w)' (law nf, no speed limits) */
    double damping;                       /* second order: K_d > 0 (2 sqrt(2 gain) damps the goal critically) */
} nav_se3_servo_params;

/* The SE(3) servo: plain data (a copy is an independent servo in the same state); no field is for the caller. */
typedef struct {
    nav_se3_loop_options opt;
    double model[NAV_SE3_TARGET], model_goal[NAV_SE3_POSE], goal_input[NAV_SE3_GOAL], taught[7];
    nav_se3_filter filter;
    double pose_at_frame[NAV_SE3_POSE];   /* the estimate at the last frame's time */
    double pose[NAV_SE3_POSE];            /* and brought to the present (valid if have_pose) */
    double held[NAV_SERVO_MAX_DELAY + 1][6];    /* the twists held over the recent periods, the last first
                                                 * (second order: each period's mean twist) */
    int second_order;
    double goal2[NAV_SE3_GOAL + 1];       /* second order: navservo_se3_second_order's goal (mu*, gain, damping) */
    double t;                             /* the last frame's timestamp (the twist held is held[0]) */
    long frames;
    int have_pose;
    nav_work work;
} nav_se3_servo;

/* Prepare the servo s from parameters p (read during the call only): 0, or the NAV_SERVO_E_* / NAV_SE3_SERVO_E_*
 * code naming the first wrong parameter (nav_servo_message says why). */
int nav_se3_servo_init(nav_se3_servo *s, const nav_se3_servo_params *p);
/* Prepare it from prepared inputs (compare-se3's loop; copied): the options (0, or NAV_SE3_SERVO_E_OPTIONS where
 * nav_se3_check refuses them), the model's target vector (f, alpha, radius, point, tangent), its goal pose and
 * navservo_se3_law's goal input (mu*, gain), and the goal image as the model reads it. */
int nav_se3_servo_setup(nav_se3_servo *s, const nav_se3_loop_options *o, const double *model,
                        const double *model_goal, const double *goal_input, const double *taught);
/* Start over: no frame seen, no twist held. */
void nav_se3_servo_reset(nav_se3_servo *s);
/* One frame: zeta its features (7 values; NULL: not detected), t its timestamp (finite, later than the last
 * frame's); twist: second order, the body's twist (v, w) now (NULL first order).  Writes the command (6 values) to
 * u: first order the twist to hold; second order the twist's rate to hold, the law's certified as nav_se3_rate
 * says (its uncertified stop where no blend certifies), and where this comment says "zero", the stop -twist / period
 * instead.  Returns NAV_SERVO_OK, _PREDICTED (no usable frame: the
 * twist at the pose predicted from the last), _WAITING (none yet, or the filter forgot its estimate after frames
 * missed for long, NAV_SE3_FORGET: zero), _UNCERTAIN (the estimate, brought to the present, is outside V: zero, while frames
 * bring it back) or _SINGULAR (the law is not defined at an estimate inside V: IBVS's L singular, or a twist
 * not finite: zero); or NAV_SERVO_E_MEASUREMENT (zeta not finite) / _E_TIME / NAV_SE3_SERVO_E_TWIST, leaving u and s
 * unchanged.  Second order a pose read delay periods late is brought to the present along each period's mean twist.  IBVS's
 * error is the frame's features (delay periods old), its L at the present.  A
 * finite zeta the model cannot read (no pose of V shows it) counts as not detected. */
int nav_se3_servo_step(nav_se3_servo *s, const double *zeta, double t, const double *twist, double *u);
/* The pose estimate now (12 values, R row-major then p), or NULL before the first usable frame; points into s. */
const double *nav_se3_servo_pose(const nav_se3_servo *s);

/* ---- the polygon servo (polygon.c) ------------------------------------------------------
 *
 * A convex polygon seen by one camera: one image servo per edge (as above, each with its own goal)
 * and a supervisor that picks which edge's servo acts (navservo's HybridController; Cowan &
 * Koditschek section 2.3, sequential composition).  The goal edge's servo drives the body to the
 * goal; every other edge's servo drives it to a subgoal (HybridController.subgoals) at which that
 * edge and its neighbour toward the goal edge are both in view: edge j's controller *prepares* its
 * neighbour's, parent[j].  An edge's priority is its level in that tree (0: the goal edge).  An
 * edge's *margin* at a state is how far inside that edge's view the body is, in units of 1 - phi
 * (nav_polygon_margin); its *domain* is {margin >= threshold}.  The supervisor's rule
 * (nav_polygon_choose) runs the highest-priority edge whose domain holds the state, and switches
 * only toward the goal.  This is the one rule navservo has: Python's simulate/monte_carlo and
 * ImageServo on a HybridController call it too.
 *
 * Build: add runtime/c/polygon.c to the servo's sources (above).  No allocation: a
 * nav_polygon_servo is plain data (a copy is an independent servo in the same state), about
 * NAV_POLYGON_MAX_EDGES nav_servos large (35 KB on x86-64: make yours static, as the example does);
 * nav_polygon_servo_step keeps a copy of the n edge servos on the stack (n * sizeof(nav_servo),
 * about 2 KB an edge) to undo a refused frame.  Units are the single servo's: poses (theta in
 * radians, x and y in the camera model's length unit), images in image units, times in seconds;
 * margins and thresholds are dimensionless (units of 1 - phi). */

#define NAV_POLYGON_MAX_EDGES 16          /* the most edges a nav_polygon_servo holds (the rule itself: any n) */
#define NAV_POLYGON_MARGIN 1e-3           /* the relative margin navservo uses (HybridController's default) */

/* What nav_polygon_servo_init and nav_polygon_servo_setup return besides 0 and nav_servo_init's codes
 * (an edge's servo refused its parameters; nav_polygon_servo.bad_edge says which edge). */
enum {
    NAV_POLYGON_E_EDGES = -30,            /* n: need 3 (setup: 1) <= n <= NAV_POLYGON_MAX_EDGES edges */
    NAV_POLYGON_E_VERTICES = -31,         /* vertices: need finite, distinct, counter-clockwise and strictly convex */
    NAV_POLYGON_E_FRACTIONS = -32,        /* feature_fractions: need 0 < f1 < f2 < f3 < 1 on every edge */
    NAV_POLYGON_E_GOAL_EDGE = -33,        /* goal_edge: need 0 <= goal_edge < n */
    NAV_POLYGON_E_MARGIN = -34,           /* margin: need 0 < margin < 1 */
    NAV_POLYGON_E_SUBGOAL = -35           /* subgoal: edge bad_edge's subgoal is not in view of the edge it
                                           * prepares, or 1 - phi of that edge's servo rounds to 0 there */
};

/* The supervisor's palette graph, by backchaining around the polygon in both directions from the goal
 * edge (the level-1 edges are goal_edge - 1 and goal_edge + 1, then +-2, ...): parent[j] the edge edge
 * j's controller prepares (-1 for the goal edge), level[j] its priority (0: the goal edge; smaller
 * acts first), order[0..n) the edges in the order backchaining reaches them (the goal edge first;
 * may be NULL).  n >= 1, 0 <= goal_edge < n; arrays of n entries, owned by the caller.  Returns 0, or
 * NAV_POLYGON_E_EDGES / NAV_POLYGON_E_GOAL_EDGE. */
int nav_polygon_graph(int n, int goal_edge, int *parent, int *level, int *order);
/* The domains' thresholds: threshold[p] = margin * min over the edges j preparing p (parent[j] = p) of
 * prepared[j], where prepared[j] is edge p's margin at edge j's subgoal (1 - phi of p's servo there; its
 * value for the goal edge is not read); an edge no other prepares (a leaf) takes the least threshold
 * of the others.  margin: relative, in (0, 1) (NAV_POLYGON_MARGIN).  Returns 0, or NAV_POLYGON_E_MARGIN,
 * or NAV_POLYGON_E_SUBGOAL (a prepared[j] not > 0; *bad, if not NULL, is j). */
int nav_polygon_thresholds(int n, const int *parent, double margin, const double *prepared, double *threshold,
                           int *bad);
/* The supervisor's rule: the edge to act given each edge's margin (margin[i] NaN: edge i cannot act,
 * e.g. it is out of view), its level and its domain's threshold (arrays of n entries).
 * active >= 0 (an edge is acting and can go on): the highest-priority edge whose domain holds the
 * state (margin >= threshold; ties to the lower index) if its level is below the active edge's, else
 * the active edge: switches go only toward the goal, and only into a domain.
 * active = -1 (a start): the highest-priority edge whose domain holds the state; failing that, the
 * edge with a finite margin deepest inside its threshold (the largest log margin - log threshold);
 * -1 if no margin is finite (no edge can act). */
int nav_polygon_choose(int n, const int *level, const double *threshold, const double *margin, int active);
/* Edge servo e's margin at pose q: 1 - phi of its navigation function (qdot NULL, or the first-order
 * plant or the unicycle), or, second order with velocity qdot, how far its held law's energy E = gain U + kinetic
 * (U = -log(1 - phi), the certificate nav_servo_step keeps) lies below the bound that keeps the edge in
 * view, in units of 1 - phi: (1 - phi) exp(-kinetic / gain).  NaN outside V (or not > 0).  Uses e's work
 * arrays only; e's state is unchanged. */
double nav_polygon_margin(nav_servo *e, const double *q, const double *qdot);

/* Edge i of the polygon with n vertices (2 n values, row-major: x0, y0, x1, y1, ...; body frame,
 * counter-clockwise) and feature fractions f
 * (3 values): its features (f times its length) and its frame (theta = the direction of vertex i to
 * i + 1, origin vertex i), as navservo.Polygon makes them; what nav_polygon_servo_init gives edge i's servo
 * and what a simulated camera of the polygon senses (navservo_prepare, navservo_sense). */
void nav_polygon_edge(const double *vertices, int n, int i, const double *f, double *features, double *frame);

/* The polygon servo's parameters: what navservo's Python API takes (Camera, Polygon,
 * HybridController, ImageServo) with what it computes per edge given explicitly. */
typedef struct {
    nav_servo_params law;                 /* the camera and the law every edge's servo runs, as for one edge:
                                           * all its fields but features, edge_frame, goal, gain and inertia,
                                           * which are per edge (below) */
    int n;                                /* edges (= vertices), 3..NAV_POLYGON_MAX_EDGES */
    double vertices[NAV_POLYGON_MAX_EDGES][2];   /* body frame, counter-clockwise; edge i runs from vertex i
                                                  * to i + 1, its frame at vertex i, x along it, y inward */
    double feature_fractions[NAV_POLYGON_MAX_EDGES][3];  /* each edge's three features, as fractions of its
                                                          * length (navservo's default 0.25, 0.5, 0.75) */
    double goal[3];                       /* q* = (theta, x, y), with edge goal_edge in view */
    int goal_edge;
    double subgoal[NAV_POLYGON_MAX_EDGES][3];  /* each other edge's controller's goal, in view of it and of
                                                * the edge it prepares (HybridController.subgoals; the
                                                * goal edge's entry is not read) */
    double margin;                        /* relative domain margin in (0, 1): NAV_POLYGON_MARGIN */
    double gain[NAV_POLYGON_MAX_EDGES], inertia[NAV_POLYGON_MAX_EDGES];  /* each edge's law (the rules'
                                                * values for its goal: ImageServo holds
                                                * EdgeController.sampled_gain(rate, plant) and .inertia) */
} nav_polygon_params;

/* The polygon servo: its graph and domains, one servo per edge, and which edge acts.  Own it; no
 * field is for the caller but bad_edge (after a failed init: the edge the error is about, or -1). */
typedef struct {
    int n, goal_edge;
    int parent[NAV_POLYGON_MAX_EDGES], level[NAV_POLYGON_MAX_EDGES];
    double threshold[NAV_POLYGON_MAX_EDGES];
    nav_servo edge[NAV_POLYGON_MAX_EDGES];
    int mode;                             /* the edge acting (the goal edge before the first usable frame) */
    int bad_edge;
} nav_polygon_servo;

/* Prepare the polygon servo s (yours; p is read during the call only) from parameters: each edge's frame and features from the vertices (edge i:
 * theta = atan2 of its direction, origin vertex i, features its length times the fractions), each
 * edge's nav_servo (nav_servo_init) with the goal (goal edge) or its subgoal, the graph
 * (nav_polygon_graph) and the thresholds (nav_polygon_thresholds, from each subgoal's margin in the
 * domain it prepares).  Returns 0, a NAV_POLYGON_E_*, or the NAV_SERVO_E_* of the edge servo
 * bad_edge that refused its parameters (nav_servo_message says why). */
int nav_polygon_servo_init(nav_polygon_servo *s, const nav_polygon_params *p);
/* Prepare it from edge servos already prepared (navservo's Python side): edges[0..n) copied in (the
 * caller keeps its own), the goal edge, each edge's level and threshold (nav_polygon_graph,
 * nav_polygon_thresholds).  Returns 0, NAV_POLYGON_E_EDGES or NAV_POLYGON_E_GOAL_EDGE. */
int nav_polygon_servo_setup(nav_polygon_servo *s, int n, const nav_servo *edges, int goal_edge, const int *level,
                            const double *threshold);
/* One frame: z[i] edge i's measured image (3 values, image units), NULL if edge i was not detected (z:
 * n pointers, read during the call only); t, qdot and u as for nav_servo_step.  Every edge's servo steps on its own frame; the supervisor then
 * picks, from the pose estimated by the edges whose frame was usable (status NAV_SERVO_OK; the acting
 * edge's estimate if it is one of them, else the first's), among those edges, the edge to act
 * (nav_polygon_choose with their margins at that pose, the others NaN; active: the acting edge if its
 * frame was usable, else -1); with no usable frame, or no finite margin, the acting edge (or the
 * estimating one) goes on.  Every edge's servo is told the command sent (nav_servo_hold), so that its
 * prediction follows the body.  Writes that edge's command to u and returns its NAV_SERVO_* status;
 * the acting edge is then nav_polygon_servo_mode.  A negative return (bad input: a z[i] not finite, t
 * not later than the last frame's, no finite qdot second order, or an edge's command would overflow)
 * changes nothing. */
int nav_polygon_servo_step(nav_polygon_servo *s, const double *const z[], double t, const double *qdot, double *u);
/* The edge acting (after the last step; the goal edge before the first usable frame). */
int nav_polygon_servo_mode(const nav_polygon_servo *s);
/* Start over: every edge's servo reset (nav_servo_reset), the goal edge acting. */
void nav_polygon_servo_reset(nav_polygon_servo *s);
/* The acting edge's pose estimate (nav_servo_pose: 3 values pointing into s), or NULL before its first usable
 * frame. */
const double *nav_polygon_servo_pose(const nav_polygon_servo *s);
/* A sentence for a nav_polygon_servo_* return code (the NAV_POLYGON_E_* here, nav_servo_message's otherwise):
 * a static string, never NULL. */
const char *nav_polygon_message(int code);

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
 * p->inertia (NAV_METRIC_IMAGE) or I (NAV_METRIC_IDENTITY).  On the first-order plant and the unicycle
 * (velocity commands), held p->rate frames
 * a second, the gain is at most p->rate / (the fastest local rate at gain 1), so that one period moves the
 * fastest mode by at most its whole error (a zero-order hold is unstable past twice that): below the
 * goal's fastest local rate it is smaller.  This is the gain navservo's ImageServo holds
 * (EdgeController.sampled_gain).  Reads what nav_servo_inertia reads, the
 * metric, the plant, (first order, unicycle) the rate and (image metric) the inertia, so call it after choosing the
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

/* The rules from the interaction matrix L = dz/dq at the goal (row-major) and the edge's scale l: the inertia
 * rule's m; the gain rule's gain, with the local rates at gain 1 (ascending) in rates, from the goal's blown-up
 * image y*, the blow-up's slope beta'(z*) there, k, the metric and its inertia m. */
double nav_inertia_rule(const double *J, double scale);
double nav_gain_rule(const double *J, const double *ystar, const double *slope, double k, int metric,
                     double inertia, double scale, double *rates);
/* The first-order gain held at rate frames a second: min(gain, rate gain / fastest), fastest the fastest local
 * rate at that gain. */
double nav_sampled_gain(double gain, double fastest, double rate);

/* The unicycle's law (nf, nf-down, ibvs-current or polar, by s->opt.law) at the image zm and the pose qh
 * estimated from it: its command u = (v, omega, 0), not yet limited; NAV_LAW_OK, or why there is none.  nf runs
 * in the mode s->across holds. */
int nav_unicycle_command(nav_servo *s, const double *zm, const double *qh, double *u);
/* The hybrid's landing from the model pose q (nav_across_ops.landing): where the model base's down flow rests,
 * its lateral offset from the goal pose; 0 if it converges within NAV_ACROSS_LANDING_TOL (precise: a thousandth
 * of it). */
double nav_servo_landing(nav_servo *s, const double *q, int precise);
/* What the servo's model plant reads: the unicycle's camera and mount, the model's prepared geometry. */
nav_plant_params nav_servo_plant_params(const nav_servo *s);
/* The pose q a frame saw, `since` behind the present (the recent periods' displacements, as step sums them),
 * brought to the present in qh (may be q): q + since; on the unicycle, whose arc depends on the pose, along the
 * arcs of the commands held since, which become those periods' displacements. */
void nav_servo_present(nav_servo *s, const double *since, const double *q, double *qh);
/* The single-frame pose c^-1(zm) of the model; NAV_LAW_UNUSABLE outside I. */
int nav_estimate_frame(nav_servo *s, const double *zm, double *qh);
/* The law's command (velocity, or torque on the second-order plant) from the image zm, the pose qh
 * estimated from it and the velocity qdot, limited to umax: NAV_LAW_OK, or why there is none.
 * Sets s->certified if the law has a certificate to keep, and s->damping to its damping. */
int nav_servo_law(nav_servo *s, const double *zm, const double *qh, const double *qdot, double *u);
/* The watch, at time t (s) at a state the camera showed (each frame; each accepted step of the comparison's
 * continuous loop), after the law saw it.  On the exact model the nf image law's certificate never rises and
 * falls while the body moves: U = -log(1 - phi) first order, the energy gain U + T second order (claim 8).  A
 * wrong model's field is not a gradient (first order) and its forces are not conservative (second order), and
 * where they circulate or feed the motion, a limit cycle (in view) holds the body from the goal: the certificate
 * rises, or stops falling.  So where the certificate measured (U of the measured image; T of the velocity in the
 * model's metric) did not halve its least (NAV_WATCH_FALL) over NAV_WATCH_WINDOW slowest time constants while
 * above what an image error of NAV_SERVO_CONFIDENCE noise sigmas (the noise the servo assumes), or of
 * NAV_WATCH_SETTLED image half-widths, gives near the goal (where a noisy or rounded image's certificate stops
 * falling), or, second order, rose above its least since the
 * last boost by more than NAV_WATCH_RISE of that least and NAV_WATCH_FLOOR gain, the law stiffens from here on (at most NAV_WATCH_BOOSTS times until
 * nav_servo_reset): second order its damping K_d doubles, which brings it toward the first-order law; first
 * order its metric's inertia (m and m_far) doubles, which makes the metric weigh the pose more and the model's
 * interaction matrix less (claim 10's bound on the model error grows as the metric's condition falls; a rise is
 * not counted first order, where a stiffer metric near dV only slows the sampled servo).  Sampled first order,
 * a command reversed frame after frame with the certificate rising is a loop too fast for the model's error: the
 * watch halves the command (NAV_WATCH_REVERSALS above).  Returns 1 if it stiffened or halved (the command is then
 * to be computed again), else 0 (and for every other law and plant). */
int nav_servo_watch(nav_servo *s, double t);
/* The servo's law did not act this frame (a supervisor sent another servo's command): its watch, which judges
 * only the law that acts, starts over, with the boosts it had before the frame. */
void nav_servo_idle(nav_servo *s, int boosts);

#ifdef __cplusplus
}
#endif

#endif

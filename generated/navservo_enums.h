/* The enumerations navservo's compiled code shares with Python, and the sizes of the generated
 * functions' work arrays.
 *
 * Rendered by navservo.derive from navservo/registry.py and derive/templates/enums.h.j2;
 * do not edit.  Regenerate with `navservo generate`.
 */
#ifndef NAVSERVO_ENUMS_H
#define NAVSERVO_ENUMS_H
#include <stdbool.h>

/* END: converged, time limit, step limit, left view, stalled, singular, diverged, stopped, no progress */
typedef enum {
    NAV_END_CONVERGED = 0,
    NAV_END_TIME_LIMIT = 1,
    NAV_END_STEP_LIMIT = 2,
    NAV_END_LEFT_VIEW = 3,
    NAV_END_STALLED = 4,
    NAV_END_SINGULAR = 5,
    NAV_END_DIVERGED = 6,
    NAV_END_STOPPED = 7,
    NAV_END_NO_PROGRESS = 8,
    NAV_N_END = 9
} nav_end_kind;
/* Their names, by position: static const char *names[] = {NAV_END_NAMES}; */
#define NAV_END_NAMES "converged", "time limit", "step limit", "left view", "stalled", "singular", "diverged", "stopped", "no progress"

/* SERVO: ok, predicted, waiting, singular, uncertain */
typedef enum {
    NAV_SERVO_OK = 0,
    NAV_SERVO_PREDICTED = 1,
    NAV_SERVO_WAITING = 2,
    NAV_SERVO_SINGULAR = 3,
    NAV_SERVO_UNCERTAIN = 4,
    NAV_N_SERVO = 5
} nav_servo_kind;
/* Their names, by position: static const char *names[] = {NAV_SERVO_NAMES}; */
#define NAV_SERVO_NAMES "ok", "predicted", "waiting", "singular", "uncertain"

/* PLANT: first-order, second-order, unicycle, unicycle-second-order */
typedef enum {
    NAV_PLANT_FIRST_ORDER = 0,
    NAV_PLANT_SECOND_ORDER = 1,
    NAV_PLANT_UNICYCLE = 2,
    NAV_PLANT_UNICYCLE_SECOND_ORDER = 3,
    NAV_N_PLANT = 4
} nav_plant_kind;
/* Their names, by position: static const char *names[] = {NAV_PLANT_NAMES}; */
#define NAV_PLANT_NAMES "first-order", "second-order", "unicycle", "unicycle-second-order"
#define NAV_PLANT_LIST(X) X(first_order) X(second_order) X(unicycle) X(unicycle_second_order)

/* VIEW: onboard, fixed */
typedef enum {
    NAV_VIEW_ONBOARD = 0,
    NAV_VIEW_FIXED = 1,
    NAV_N_VIEW = 2
} nav_view_kind;
/* Their names, by position: static const char *names[] = {NAV_VIEW_NAMES}; */
#define NAV_VIEW_NAMES "onboard", "fixed"

/* UNICYCLE_LAW: hybrid, down */
typedef enum {
    NAV_UNICYCLE_LAW_HYBRID = 0,
    NAV_UNICYCLE_LAW_DOWN = 1,
    NAV_N_UNICYCLE_LAW = 2
} nav_unicycle_law_kind;
/* Their names, by position: static const char *names[] = {NAV_UNICYCLE_LAW_NAMES}; */
#define NAV_UNICYCLE_LAW_NAMES "hybrid", "down"

/* MODE: down, across */
typedef enum {
    NAV_MODE_DOWN = 0,
    NAV_MODE_ACROSS = 1,
    NAV_N_MODE = 2
} nav_mode_kind;
/* Their names, by position: static const char *names[] = {NAV_MODE_NAMES}; */
#define NAV_MODE_NAMES "down", "across"

/* FLOW: barrier, exact */
typedef enum {
    NAV_FLOW_BARRIER = 0,
    NAV_FLOW_EXACT = 1,
    NAV_N_FLOW = 2
} nav_flow_kind;
/* Their names, by position: static const char *names[] = {NAV_FLOW_NAMES}; */
#define NAV_FLOW_NAMES "barrier", "exact"

/* METRIC: identity, image */
typedef enum {
    NAV_METRIC_IDENTITY = 0,
    NAV_METRIC_IMAGE = 1,
    NAV_N_METRIC = 2
} nav_metric_kind;
/* Their names, by position: static const char *names[] = {NAV_METRIC_NAMES}; */
#define NAV_METRIC_NAMES "identity", "image"

/* LAW: nf, nf-paper, ibvs-current, ibvs-desired, ibvs-mean, pbvs, polar, nf-down */
typedef enum {
    NAV_LAW_NF = 0,
    NAV_LAW_NF_PAPER = 1,
    NAV_LAW_IBVS_CURRENT = 2,
    NAV_LAW_IBVS_DESIRED = 3,
    NAV_LAW_IBVS_MEAN = 4,
    NAV_LAW_PBVS = 5,
    NAV_LAW_POLAR = 6,
    NAV_LAW_NF_DOWN = 7,
    NAV_N_LAW = 8
} nav_law_kind;
/* Their names, by position: static const char *names[] = {NAV_LAW_NAMES}; */
#define NAV_LAW_NAMES "nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs", "polar", "nf-down"
#define NAV_LAW_LIST(X) X(nf) X(nf_paper) X(ibvs_current) X(ibvs_desired) X(ibvs_mean) X(pbvs) X(polar) X(nf_down)

/* ESTIMATOR: frame, ekf */
typedef enum {
    NAV_ESTIMATOR_FRAME = 0,
    NAV_ESTIMATOR_EKF = 1,
    NAV_N_ESTIMATOR = 2
} nav_estimator_kind;
/* Their names, by position: static const char *names[] = {NAV_ESTIMATOR_NAMES}; */
#define NAV_ESTIMATOR_NAMES "frame", "ekf"
#define NAV_ESTIMATOR_LIST(X) X(frame) X(ekf)

/* SE3_LAW: nf, nf-paper, ibvs-current, ibvs-desired, ibvs-mean, pbvs */
typedef enum {
    NAV_SE3_LAW_NF = 0,
    NAV_SE3_LAW_NF_PAPER = 1,
    NAV_SE3_LAW_IBVS_CURRENT = 2,
    NAV_SE3_LAW_IBVS_DESIRED = 3,
    NAV_SE3_LAW_IBVS_MEAN = 4,
    NAV_SE3_LAW_PBVS = 5,
    NAV_N_SE3_LAW = 6
} nav_se3_law_kind;
/* Their names, by position: static const char *names[] = {NAV_SE3_LAW_NAMES}; */
#define NAV_SE3_LAW_NAMES "nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs"

/* SIM_RES: reason, t, error, steps, rejected, evals, phi, one_minus_phi, min_one_minus_phi, x0, x1, x2, x3, x4, x5 */
typedef enum {
    NAV_SIM_RES_REASON = 0,
    NAV_SIM_RES_T = 1,
    NAV_SIM_RES_ERROR = 2,
    NAV_SIM_RES_STEPS = 3,
    NAV_SIM_RES_REJECTED = 4,
    NAV_SIM_RES_EVALS = 5,
    NAV_SIM_RES_PHI = 6,
    NAV_SIM_RES_ONE_MINUS_PHI = 7,
    NAV_SIM_RES_MIN_ONE_MINUS_PHI = 8,
    NAV_SIM_RES_X0 = 9,
    NAV_SIM_RES_X1 = 10,
    NAV_SIM_RES_X2 = 11,
    NAV_SIM_RES_X3 = 12,
    NAV_SIM_RES_X4 = 13,
    NAV_SIM_RES_X5 = 14,
    NAV_N_SIM_RES = 15
} nav_sim_res_kind;
/* Their names, by position: static const char *names[] = {NAV_SIM_RES_NAMES}; */
#define NAV_SIM_RES_NAMES "reason", "t", "error", "steps", "rejected", "evals", "phi", "one_minus_phi", "min_one_minus_phi", "x0", "x1", "x2", "x3", "x4", "x5"

/* CMP_RES: reason, t, error, path_length, steps, evals, x0, x1, x2, x3, x4, x5, reversals */
typedef enum {
    NAV_CMP_RES_REASON = 0,
    NAV_CMP_RES_T = 1,
    NAV_CMP_RES_ERROR = 2,
    NAV_CMP_RES_PATH_LENGTH = 3,
    NAV_CMP_RES_STEPS = 4,
    NAV_CMP_RES_EVALS = 5,
    NAV_CMP_RES_X0 = 6,
    NAV_CMP_RES_X1 = 7,
    NAV_CMP_RES_X2 = 8,
    NAV_CMP_RES_X3 = 9,
    NAV_CMP_RES_X4 = 10,
    NAV_CMP_RES_X5 = 11,
    NAV_CMP_RES_REVERSALS = 12,
    NAV_N_CMP_RES = 13
} nav_cmp_res_kind;
/* Their names, by position: static const char *names[] = {NAV_CMP_RES_NAMES}; */
#define NAV_CMP_RES_NAMES "reason", "t", "error", "path_length", "steps", "evals", "x0", "x1", "x2", "x3", "x4", "x5", "reversals"

/* how a run is limited and measured (the simulator's and the camera loop's): filled by name from Python (navservo.registry.nav_run_limits) */
typedef struct {
    double tol;               /* pose (and speed) tolerance of converged, lengths in units of scale */
    double t_max;             /* time limit, s (inf: none) */
    long max_steps;           /* step limit: integrator steps, or frames */
    double rtol;              /* the continuous integrator's relative local error tolerance */
    double atol;              /* its absolute tolerance, lengths in units of scale */
    double h0;                /* its largest first step, s */
    double scale;             /* the (true) body's length scale L (the edge's feature span): lengths are in it */
} nav_run_limits;
/* Its members as X(member, kind, enumeration prefix or NONE), kind DOUBLE, LONG, BOOL or ENUM. */
#define NAV_RUN_LIMITS_FIELDS(X) X(tol, DOUBLE, NONE) X(t_max, DOUBLE, NONE) X(max_steps, LONG, NONE) X(rtol, DOUBLE, NONE) X(atol, DOUBLE, NONE) X(h0, DOUBLE, NONE) X(scale, DOUBLE, NONE)

/* how the simulator runs the navigation-function law (Options): filled by name from Python (navservo.registry.nav_sim_options) */
typedef struct {
    nav_plant_kind plant;     /* the plant: velocity (first order), torque (second order), or a unicycle's (v, omega) */
    nav_view_kind camera;     /* the unicycle's camera: on the base (onboard) or fixed */
    double mount_theta;       /* the unicycle's mount (theta, x, y): the camera frame in the base frame (onboard), or the body's frame in the base frame (fixed) */
    double mount_x;           /* its x */
    double mount_y;           /* its y */
    nav_unicycle_law_kind unicycle_law; /* the kinematic unicycle's law: the hybrid (down and across) or down alone */
    nav_flow_kind flow;       /* the continuous clock: -grad phi / (1 - phi) (barrier) or -grad phi (exact) */
    nav_metric_kind metric;   /* the metric M of u = -gain M grad phi */
    double inertia;           /* the image metric's inertia m near the goal (G = L^T L + m S) */
    double gain;              /* the law's gain */
    double damping;           /* K_d of the second-order law */
    double vmax;              /* the first-order |u| limit (0: none) */
    double hold;              /* the zero-order hold's period, s (0: continuous control) */
    long substeps;            /* visibility checks of a held command per period, 1..NAV_MAX_SUBSTEPS */
    bool safe_hold;           /* shorten each held command until the period stays in V, the certificate not up */
} nav_sim_options;
/* Its members as X(member, kind, enumeration prefix or NONE), kind DOUBLE, LONG, BOOL or ENUM. */
#define NAV_SIM_OPTIONS_FIELDS(X) X(plant, ENUM, PLANT) X(camera, ENUM, VIEW) X(mount_theta, DOUBLE, NONE) X(mount_x, DOUBLE, NONE) X(mount_y, DOUBLE, NONE) X(unicycle_law, ENUM, UNICYCLE_LAW) X(flow, ENUM, FLOW) X(metric, ENUM, METRIC) X(inertia, DOUBLE, NONE) X(gain, DOUBLE, NONE) X(damping, DOUBLE, NONE) X(vmax, DOUBLE, NONE) X(hold, DOUBLE, NONE) X(substeps, LONG, NONE) X(safe_hold, BOOL, NONE)

/* the image servo's law, estimator and clock: filled by name from Python (navservo.registry.nav_servo_options) */
typedef struct {
    nav_law_kind law;         /* the law (LAWS) */
    nav_estimator_kind estimator; /* how the pose is estimated from frames (ESTIMATORS) */
    nav_plant_kind plant;     /* what the command is: a velocity (first order), a torque (second order) or a unicycle's (v, omega) */
    nav_view_kind camera;     /* the unicycle's camera: on the base (onboard) or fixed */
    double mount_theta;       /* the unicycle's mount (theta, x, y): the camera frame in the base frame (onboard), or the body's frame in the base frame (fixed) */
    double mount_x;           /* its x */
    double mount_y;           /* its y */
    nav_metric_kind metric;   /* the navigation-function law's metric */
    double inertia;           /* the image metric's inertia m near the goal */
    double gain;              /* the law's gain */
    double damping;           /* K_d of the second-order law */
    double umax;              /* the |u| limit (0: none) */
    double hold;              /* the period between frames, s: the command is held this long */
    long delay;               /* known latency, whole frames, 0..NAV_SERVO_MAX_DELAY */
    double noise;             /* the image noise sigma the filter assumes (image units) */
    long substeps;            /* visibility checks of a held command per period, 1..NAV_MAX_SUBSTEPS */
    double metric_scale;      /* the model body's length scale: l of the image metric's S = diag(1, 1/l^2, 1/l^2) */
} nav_servo_options;
/* Its members as X(member, kind, enumeration prefix or NONE), kind DOUBLE, LONG, BOOL or ENUM. */
#define NAV_SERVO_OPTIONS_FIELDS(X) X(law, ENUM, LAW) X(estimator, ENUM, ESTIMATOR) X(plant, ENUM, PLANT) X(camera, ENUM, VIEW) X(mount_theta, DOUBLE, NONE) X(mount_x, DOUBLE, NONE) X(mount_y, DOUBLE, NONE) X(metric, ENUM, METRIC) X(inertia, DOUBLE, NONE) X(gain, DOUBLE, NONE) X(damping, DOUBLE, NONE) X(umax, DOUBLE, NONE) X(hold, DOUBLE, NONE) X(delay, LONG, NONE) X(noise, DOUBLE, NONE) X(substeps, LONG, NONE) X(metric_scale, DOUBLE, NONE)

/* when a sampled camera-loop run has settled or is stopped, and the true unicycle: filled by name from Python (navservo.registry.nav_loop_options) */
typedef struct {
    double settle;            /* how long a run must stay within tol to have converged, s (0: the first frame within) */
    double stop_after;        /* "stopped": at rest waiting for frames longer than this, s (0: never) */
    double progress_window;   /* "no progress": the least pose error did not fall fast enough over windows this long, s (0: never) */
    double true_mount_theta;  /* the true unicycle's mount (theta, x, y) (the servo's options hold the model's) */
    double true_mount_x;      /* its x */
    double true_mount_y;      /* its y */
    double speed_gain;        /* the true unicycle's (v, omega) over the commanded: its wheels' radius over the model's (1: exact) */
} nav_loop_options;
/* Its members as X(member, kind, enumeration prefix or NONE), kind DOUBLE, LONG, BOOL or ENUM. */
#define NAV_LOOP_OPTIONS_FIELDS(X) X(settle, DOUBLE, NONE) X(stop_after, DOUBLE, NONE) X(progress_window, DOUBLE, NONE) X(true_mount_theta, DOUBLE, NONE) X(true_mount_x, DOUBLE, NONE) X(true_mount_y, DOUBLE, NONE) X(speed_gain, DOUBLE, NONE)

/* the SE(3) camera loop: the law, its estimator, the camera's clock and noise: filled by name from Python (navservo.registry.nav_se3_loop_options) */
typedef struct {
    nav_se3_law_kind law;     /* the law (SE3_LAWS) */
    nav_estimator_kind estimator; /* the pose each frame shows (frame), or the pose filter's over the frames (ekf) */
    double hold;              /* the period between frames, s: the twist is held this long (0: continuous control on the exact image) */
    long delay;               /* frames late, 0..NAV_SERVO_MAX_DELAY: the pose read is brought to the present along the twists held since */
    double noise;             /* the image noise sigma: f sigma on s and m, sigma on beta and the tangent's angle */
    double filter_noise;      /* the noise sigma the pose filter assumes (> 0) */
    double motion_error;      /* the pose filter's share of a held twist's motion that is its error (> 0) */
    double memory;            /* the pose filter's fading memory, in frames (> 0) */
    long substeps;            /* visibility checks of a held twist per period, 1..NAV_MAX_SUBSTEPS */
    double settle;            /* how long a sampled run must stay within tol to have converged, s */
    double vmax;              /* the body's largest speed |v|, m/s (0: none): a faster twist is scaled down whole */
    double wmax;              /* its largest turning rate |w|, rad/s (0: none) */
} nav_se3_loop_options;
/* Its members as X(member, kind, enumeration prefix or NONE), kind DOUBLE, LONG, BOOL or ENUM. */
#define NAV_SE3_LOOP_OPTIONS_FIELDS(X) X(law, ENUM, SE3_LAW) X(estimator, ENUM, ESTIMATOR) X(hold, DOUBLE, NONE) X(delay, LONG, NONE) X(noise, DOUBLE, NONE) X(filter_noise, DOUBLE, NONE) X(motion_error, DOUBLE, NONE) X(memory, DOUBLE, NONE) X(substeps, LONG, NONE) X(settle, DOUBLE, NONE) X(vmax, DOUBLE, NONE) X(wmax, DOUBLE, NONE)

/* The numbers of navservo/registry.py's constants(). */
#define NAV_K_MIN 3.5
#define NAV_POLAR_K_RHO 3.0
#define NAV_POLAR_K_ALPHA 8.0
#define NAV_POLAR_K_BETA -1.5
#define NAV_SE3_MOTION_ERROR 0.1
#define NAV_SE3_MEMORY 10.0
#define NAV_LAWS_FIRST_ORDER 63
#define NAV_LAWS_SECOND_ORDER 63
#define NAV_LAWS_UNICYCLE 197
#define NAV_LAWS_UNICYCLE_SECOND_ORDER 0

/* The lists above, as JSON (the extension's ENUMS). */
#define NAV_ENUMS_JSON "{\"END\":[\"converged\",\"time limit\",\"step limit\",\"left view\",\"stalled\",\"singular\",\"diverged\",\"stopped\",\"no progress\"],\"SERVO\":[\"ok\",\"predicted\",\"waiting\",\"singular\",\"uncertain\"],\"PLANT\":[\"first-order\",\"second-order\",\"unicycle\",\"unicycle-second-order\"],\"VIEW\":[\"onboard\",\"fixed\"],\"UNICYCLE_LAW\":[\"hybrid\",\"down\"],\"MODE\":[\"down\",\"across\"],\"FLOW\":[\"barrier\",\"exact\"],\"METRIC\":[\"identity\",\"image\"],\"LAW\":[\"nf\",\"nf-paper\",\"ibvs-current\",\"ibvs-desired\",\"ibvs-mean\",\"pbvs\",\"polar\",\"nf-down\"],\"ESTIMATOR\":[\"frame\",\"ekf\"],\"SE3_LAW\":[\"nf\",\"nf-paper\",\"ibvs-current\",\"ibvs-desired\",\"ibvs-mean\",\"pbvs\"],\"SIM_RES\":[\"reason\",\"t\",\"error\",\"steps\",\"rejected\",\"evals\",\"phi\",\"one_minus_phi\",\"min_one_minus_phi\",\"x0\",\"x1\",\"x2\",\"x3\",\"x4\",\"x5\"],\"CMP_RES\":[\"reason\",\"t\",\"error\",\"path_length\",\"steps\",\"evals\",\"x0\",\"x1\",\"x2\",\"x3\",\"x4\",\"x5\",\"reversals\"]}"

/* Work array sizes large enough for every generated function. */
#define NAV_MAX_W 274
#define NAV_MAX_IW 0
/* Argument and result pointer array sizes large enough for every generated function. */
#define NAV_MAX_ARG 3
#define NAV_MAX_RES 5
/* The size of the prepared geometry (navservo_prepare's output) and the index of tan(alpha) in it. */
#define NAV_N_PREPARED 13
#define NAV_PREPARED_TAN_ALPHA 8
/* The largest shared (not batched) input of any generated function: a prepared geometry or a goal. */
#define NAV_MAX_INPUT 13

#endif

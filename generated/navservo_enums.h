/* The enumerations navservo's compiled code shares with Python, and the sizes of the generated
 * functions' work arrays.
 *
 * Rendered by navservo.derive from navservo/registry.py and derive/templates/enums.h.j2;
 * do not edit.  Regenerate with `navservo generate`.
 */
#ifndef NAVSERVO_ENUMS_H
#define NAVSERVO_ENUMS_H

/* END: converged, time limit, step limit, left view, stalled, singular, diverged, stopped, no progress */
enum {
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
};
/* Their names, by position: static const char *names[] = {NAV_END_NAMES}; */
#define NAV_END_NAMES "converged", "time limit", "step limit", "left view", "stalled", "singular", "diverged", "stopped", "no progress"

/* SERVO: ok, predicted, waiting, singular, uncertain */
enum {
    NAV_SERVO_OK = 0,
    NAV_SERVO_PREDICTED = 1,
    NAV_SERVO_WAITING = 2,
    NAV_SERVO_SINGULAR = 3,
    NAV_SERVO_UNCERTAIN = 4,
    NAV_N_SERVO = 5
};
/* Their names, by position: static const char *names[] = {NAV_SERVO_NAMES}; */
#define NAV_SERVO_NAMES "ok", "predicted", "waiting", "singular", "uncertain"

/* PLANT: first-order, second-order */
enum {
    NAV_PLANT_FIRST_ORDER = 0,
    NAV_PLANT_SECOND_ORDER = 1,
    NAV_N_PLANT = 2
};
/* Their names, by position: static const char *names[] = {NAV_PLANT_NAMES}; */
#define NAV_PLANT_NAMES "first-order", "second-order"
#define NAV_PLANT_LIST(X) X(first_order) X(second_order)

/* FLOW: barrier, exact */
enum {
    NAV_FLOW_BARRIER = 0,
    NAV_FLOW_EXACT = 1,
    NAV_N_FLOW = 2
};
/* Their names, by position: static const char *names[] = {NAV_FLOW_NAMES}; */
#define NAV_FLOW_NAMES "barrier", "exact"

/* METRIC: identity, image */
enum {
    NAV_METRIC_IDENTITY = 0,
    NAV_METRIC_IMAGE = 1,
    NAV_N_METRIC = 2
};
/* Their names, by position: static const char *names[] = {NAV_METRIC_NAMES}; */
#define NAV_METRIC_NAMES "identity", "image"

/* LAW: nf, nf-paper, ibvs-current, ibvs-desired, ibvs-mean, pbvs */
enum {
    NAV_LAW_NF = 0,
    NAV_LAW_NF_PAPER = 1,
    NAV_LAW_IBVS_CURRENT = 2,
    NAV_LAW_IBVS_DESIRED = 3,
    NAV_LAW_IBVS_MEAN = 4,
    NAV_LAW_PBVS = 5,
    NAV_N_LAW = 6
};
/* Their names, by position: static const char *names[] = {NAV_LAW_NAMES}; */
#define NAV_LAW_NAMES "nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs"
#define NAV_LAW_LIST(X) X(nf) X(nf_paper) X(ibvs_current) X(ibvs_desired) X(ibvs_mean) X(pbvs)

/* ESTIMATOR: frame, ekf */
enum {
    NAV_ESTIMATOR_FRAME = 0,
    NAV_ESTIMATOR_EKF = 1,
    NAV_N_ESTIMATOR = 2
};
/* Their names, by position: static const char *names[] = {NAV_ESTIMATOR_NAMES}; */
#define NAV_ESTIMATOR_NAMES "frame", "ekf"
#define NAV_ESTIMATOR_LIST(X) X(frame) X(ekf)

/* SIM_OPT: plant, flow, metric, inertia, gain, damping, vmax, hold, substeps, tol, t_max, max_steps, rtol, atol, h0, safe_hold, scale */
enum {
    NAV_SIM_OPT_PLANT = 0,
    NAV_SIM_OPT_FLOW = 1,
    NAV_SIM_OPT_METRIC = 2,
    NAV_SIM_OPT_INERTIA = 3,
    NAV_SIM_OPT_GAIN = 4,
    NAV_SIM_OPT_DAMPING = 5,
    NAV_SIM_OPT_VMAX = 6,
    NAV_SIM_OPT_HOLD = 7,
    NAV_SIM_OPT_SUBSTEPS = 8,
    NAV_SIM_OPT_TOL = 9,
    NAV_SIM_OPT_T_MAX = 10,
    NAV_SIM_OPT_MAX_STEPS = 11,
    NAV_SIM_OPT_RTOL = 12,
    NAV_SIM_OPT_ATOL = 13,
    NAV_SIM_OPT_H0 = 14,
    NAV_SIM_OPT_SAFE_HOLD = 15,
    NAV_SIM_OPT_SCALE = 16,
    NAV_N_SIM_OPT = 17
};
/* Their names, by position: static const char *names[] = {NAV_SIM_OPT_NAMES}; */
#define NAV_SIM_OPT_NAMES "plant", "flow", "metric", "inertia", "gain", "damping", "vmax", "hold", "substeps", "tol", "t_max", "max_steps", "rtol", "atol", "h0", "safe_hold", "scale"

/* SIM_RES: reason, t, error, steps, rejected, evals, phi, one_minus_phi, min_one_minus_phi, x0, x1, x2, x3, x4, x5 */
enum {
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
};
/* Their names, by position: static const char *names[] = {NAV_SIM_RES_NAMES}; */
#define NAV_SIM_RES_NAMES "reason", "t", "error", "steps", "rejected", "evals", "phi", "one_minus_phi", "min_one_minus_phi", "x0", "x1", "x2", "x3", "x4", "x5"

/* CMP_OPT: law, estimator, plant, metric, inertia, gain, damping, umax, hold, delay, noise, substeps, tol, t_max, max_steps, rtol, atol, h0, scale, metric_scale, settle, stop_after, progress_window */
enum {
    NAV_CMP_OPT_LAW = 0,
    NAV_CMP_OPT_ESTIMATOR = 1,
    NAV_CMP_OPT_PLANT = 2,
    NAV_CMP_OPT_METRIC = 3,
    NAV_CMP_OPT_INERTIA = 4,
    NAV_CMP_OPT_GAIN = 5,
    NAV_CMP_OPT_DAMPING = 6,
    NAV_CMP_OPT_UMAX = 7,
    NAV_CMP_OPT_HOLD = 8,
    NAV_CMP_OPT_DELAY = 9,
    NAV_CMP_OPT_NOISE = 10,
    NAV_CMP_OPT_SUBSTEPS = 11,
    NAV_CMP_OPT_TOL = 12,
    NAV_CMP_OPT_T_MAX = 13,
    NAV_CMP_OPT_MAX_STEPS = 14,
    NAV_CMP_OPT_RTOL = 15,
    NAV_CMP_OPT_ATOL = 16,
    NAV_CMP_OPT_H0 = 17,
    NAV_CMP_OPT_SCALE = 18,
    NAV_CMP_OPT_METRIC_SCALE = 19,
    NAV_CMP_OPT_SETTLE = 20,
    NAV_CMP_OPT_STOP_AFTER = 21,
    NAV_CMP_OPT_PROGRESS_WINDOW = 22,
    NAV_N_CMP_OPT = 23
};
/* Their names, by position: static const char *names[] = {NAV_CMP_OPT_NAMES}; */
#define NAV_CMP_OPT_NAMES "law", "estimator", "plant", "metric", "inertia", "gain", "damping", "umax", "hold", "delay", "noise", "substeps", "tol", "t_max", "max_steps", "rtol", "atol", "h0", "scale", "metric_scale", "settle", "stop_after", "progress_window"

/* CMP_RES: reason, t, error, path_length, steps, evals, x0, x1, x2, x3, x4, x5 */
enum {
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
    NAV_N_CMP_RES = 12
};
/* Their names, by position: static const char *names[] = {NAV_CMP_RES_NAMES}; */
#define NAV_CMP_RES_NAMES "reason", "t", "error", "path_length", "steps", "evals", "x0", "x1", "x2", "x3", "x4", "x5"

/* The numbers of navservo/registry.py's constants(). */
#define NAV_K_MIN 3.5

/* The lists above, as JSON (the extension's ENUMS). */
#define NAV_ENUMS_JSON "{\"END\":[\"converged\",\"time limit\",\"step limit\",\"left view\",\"stalled\",\"singular\",\"diverged\",\"stopped\",\"no progress\"],\"SERVO\":[\"ok\",\"predicted\",\"waiting\",\"singular\",\"uncertain\"],\"PLANT\":[\"first-order\",\"second-order\"],\"FLOW\":[\"barrier\",\"exact\"],\"METRIC\":[\"identity\",\"image\"],\"LAW\":[\"nf\",\"nf-paper\",\"ibvs-current\",\"ibvs-desired\",\"ibvs-mean\",\"pbvs\"],\"ESTIMATOR\":[\"frame\",\"ekf\"],\"SIM_OPT\":[\"plant\",\"flow\",\"metric\",\"inertia\",\"gain\",\"damping\",\"vmax\",\"hold\",\"substeps\",\"tol\",\"t_max\",\"max_steps\",\"rtol\",\"atol\",\"h0\",\"safe_hold\",\"scale\"],\"SIM_RES\":[\"reason\",\"t\",\"error\",\"steps\",\"rejected\",\"evals\",\"phi\",\"one_minus_phi\",\"min_one_minus_phi\",\"x0\",\"x1\",\"x2\",\"x3\",\"x4\",\"x5\"],\"CMP_OPT\":[\"law\",\"estimator\",\"plant\",\"metric\",\"inertia\",\"gain\",\"damping\",\"umax\",\"hold\",\"delay\",\"noise\",\"substeps\",\"tol\",\"t_max\",\"max_steps\",\"rtol\",\"atol\",\"h0\",\"scale\",\"metric_scale\",\"settle\",\"stop_after\",\"progress_window\"],\"CMP_RES\":[\"reason\",\"t\",\"error\",\"path_length\",\"steps\",\"evals\",\"x0\",\"x1\",\"x2\",\"x3\",\"x4\",\"x5\"]}"

/* Work array sizes large enough for every generated function. */
#define NAV_MAX_W 143
#define NAV_MAX_IW 0
/* Argument and result pointer array sizes large enough for every generated function. */
#define NAV_MAX_ARG 3
#define NAV_MAX_RES 5
/* The index of tan(alpha) in the prepared geometry. */
#define NAV_PREPARED_TAN_ALPHA 8

#endif

/* The CPython extension navservo._ext: every generated function as a batch call, the
 * simulator and the camera loop, the single-state fast path (Evaluator) and the image servo
 * (ImageServo).
 *
 * Every call takes its inputs and then its outputs as C-contiguous float64 buffers, checked
 * for size before any work.  The loops run without the GIL, with their work arrays on the
 * stack, so several threads may call at once.  Nothing read from a Python object is trusted
 * across a call back into Python.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <limits.h>
#include <string.h>
#include "servo.h"

/* Whether a buffer format is a native float64: "d", or "@d", "=d" and (on a little-endian host) "<d",
 * as arrays that travelled through pickle (a Dask worker) may spell it. */
static int is_native_double(const char *format)
{
    static const union { unsigned short u; unsigned char c[2]; } probe = {1};
    if (format == NULL) return 0;
    if (*format == '@' || *format == '=' || (*format == '<' && probe.c[0] == 1)) ++format;
    return strcmp(format, "d") == 0;
}

static int get_buffer(PyObject *obj, Py_buffer *view, int writable, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a C-contiguous%s float64 array",
                     what, writable ? " writable" : "");
        return -1;
    }
    if (view->itemsize != sizeof(double) || !is_native_double(view->format)) {
        PyErr_Format(PyExc_TypeError, "%s: expected float64 data", what);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static void release_all(Py_buffer *views, int count)
{
    for (int i = 0; i < count; ++i) PyBuffer_Release(&views[i]);
}

/* Buffers for args[0..count), the ones from first_output on writable; -1 (all released) on error. */
static int get_all(const char *fn, PyObject *const *args, Py_ssize_t nargs, Py_buffer *views, int count,
                   int first_output, const char *const *names)
{
    if (nargs != count) {
        PyErr_Format(PyExc_TypeError, "%s: expected %d arguments, got %zd", fn, count, nargs);
        return -1;
    }
    for (int i = 0; i < count; ++i) {
        if (get_buffer(args[i], &views[i], i >= first_output, names[i]) < 0) {
            release_all(views, i);
            return -1;
        }
    }
    return 0;
}

static Py_ssize_t length(const Py_buffer *view) { return view->len / (Py_ssize_t)sizeof(double); }

/* Whether buffer i holds exactly `want` values; else a ValueError naming it. */
static int check_len(Py_buffer *views, int i, Py_ssize_t want, const char *const *names)
{
    if (length(&views[i]) == want) return 0;
    PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", names[i], want, length(&views[i]));
    return -1;
}

/* ---- generated functions: fn(rows, shared inputs..., outputs...) ---------------------- */

/* self: the function's index i in NAV_FUNCTIONS (its batch kernel), or -1 - i (the scalar function
 * row by row, the reference the kernel is tested against).  The first input holds n rows; the
 * other inputs are shared by every row; every output holds n rows. */
static PyObject *call_function(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    long index = PyLong_AsLong(self);
    int rowwise = index < 0;
    const nav_function *f = &NAV_FUNCTIONS[rowwise ? -1 - index : index];
    const char *names[NAV_MAX_ARG + NAV_MAX_RES];
    Py_buffer views[NAV_MAX_ARG + NAV_MAX_RES];
    int count = f->n_in + f->n_out;
    for (int i = 0; i < count; ++i) names[i] = i < f->n_in ? f->in_name[i] : f->out_name[i - f->n_in];
    if (get_all(f->name, args, nargs, views, count, f->n_in, names) < 0) return NULL;
    Py_ssize_t total = length(&views[0]), n = total / f->in_size[0];
    if (total % f->in_size[0] != 0) {
        release_all(views, count);
        return PyErr_Format(PyExc_ValueError, "%s: length %zd is not a multiple of %ld", names[0], total,
                            f->in_size[0]);
    }
    for (int i = 1; i < count; ++i) {
        Py_ssize_t want = i < f->n_in ? f->in_size[i] : n * f->out_size[i - f->n_in];
        if (length(&views[i]) != want) {
            release_all(views, count);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", names[i], want,
                                length(&views[i]));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[NAV_MAX_ARG] = {0};
    casadi_real *res[NAV_MAX_RES] = {0};
    for (int i = 1; i < f->n_in; ++i) arg[i] = (const double *)views[i].buf;
    if (!rowwise) {
        arg[0] = (const double *)views[0].buf;
        for (int j = 0; j < f->n_out; ++j) res[j] = (double *)views[f->n_in + j].buf;
        if (n > 0) f->batch((casadi_int)n, arg, res);
    } else {
        nav_work work;
        for (Py_ssize_t row = 0; row < n; ++row) {
            arg[0] = (const double *)views[0].buf + row * f->in_size[0];
            for (int j = 0; j < f->n_out; ++j) res[j] = (double *)views[f->n_in + j].buf + row * f->out_size[j];
            f->fn(arg, res, work.iw, work.w, 0);
        }
    }
    Py_END_ALLOW_THREADS
    release_all(views, count);
    Py_RETURN_NONE;
}

/* The navigation function named by args[0] (an index into NAVIGATION_FUNCTIONS). */
static const nav_navfn *navfn_arg(PyObject *arg)
{
    long i = PyLong_AsLong(arg);
    if (i == -1 && PyErr_Occurred()) return NULL;
    if (i < 0 || i >= NAV_N_NAVFNS) {
        PyErr_Format(PyExc_ValueError, "function: no navigation function %ld", i);
        return NULL;
    }
    return &NAV_NAVFNS[i];
}

/* ---- options structs, filled by name ------------------------------------------------- */

/* One member of an options struct (the generated NAV_*_FIELDS lists): how to read it from Python. */
typedef enum { KIND_DOUBLE, KIND_LONG, KIND_BOOL, KIND_ENUM } field_kind;
typedef struct {
    const char *name;
    field_kind kind;
    size_t offset;
    const char *const *names;             /* an enumeration's names (KIND_ENUM) */
    int n_names;
} field;

static const char *const NONE_NAMES[] = {NULL};
static const char *const PLANT_NAMES[] = {NAV_PLANT_NAMES}, *const FLOW_NAMES[] = {NAV_FLOW_NAMES},
                         *const METRIC_NAMES[] = {NAV_METRIC_NAMES}, *const LAW_NAMES[] = {NAV_LAW_NAMES},
                         *const ESTIMATOR_NAMES[] = {NAV_ESTIMATOR_NAMES}, *const VIEW_NAMES[] = {NAV_VIEW_NAMES},
                         *const UNICYCLE_LAW_NAMES[] = {NAV_UNICYCLE_LAW_NAMES},
                         *const SE3_LAW_NAMES[] = {NAV_SE3_LAW_NAMES};
#define N_NAMES(e) (e##_NAMES[0] == NULL ? 0 : (int)(sizeof e##_NAMES / sizeof e##_NAMES[0]))
/* An enumeration member is written as an int. */
_Static_assert(sizeof(nav_plant_kind) == sizeof(int) && sizeof(nav_flow_kind) == sizeof(int)
               && sizeof(nav_metric_kind) == sizeof(int) && sizeof(nav_law_kind) == sizeof(int)
               && sizeof(nav_estimator_kind) == sizeof(int) && sizeof(nav_view_kind) == sizeof(int)
               && sizeof(nav_unicycle_law_kind) == sizeof(int) && sizeof(nav_se3_law_kind) == sizeof(int),
               "enumerations are ints");
#define FIELD_ENTRY(type, member, kind, e) {#member, KIND_##kind, offsetof(type, member), e##_NAMES, N_NAMES(e)},
/* One table per struct: the generated X-list of its members, bound to the struct's type. */
#define FIELD_ENTRY_nav_run_limits(m, k, e) FIELD_ENTRY(nav_run_limits, m, k, e)
#define FIELD_ENTRY_nav_sim_options(m, k, e) FIELD_ENTRY(nav_sim_options, m, k, e)
#define FIELD_ENTRY_nav_servo_options(m, k, e) FIELD_ENTRY(nav_servo_options, m, k, e)
#define FIELD_ENTRY_nav_loop_options(m, k, e) FIELD_ENTRY(nav_loop_options, m, k, e)
#define FIELD_ENTRY_nav_se3_loop_options(m, k, e) FIELD_ENTRY(nav_se3_loop_options, m, k, e)
static const field RUN_LIMITS[] = {NAV_RUN_LIMITS_FIELDS(FIELD_ENTRY_nav_run_limits)};
static const field SIM_OPTIONS[] = {NAV_SIM_OPTIONS_FIELDS(FIELD_ENTRY_nav_sim_options)};
static const field SERVO_OPTIONS[] = {NAV_SERVO_OPTIONS_FIELDS(FIELD_ENTRY_nav_servo_options)};
static const field LOOP_OPTIONS[] = {NAV_LOOP_OPTIONS_FIELDS(FIELD_ENTRY_nav_loop_options)};
static const field SE3_LOOP_OPTIONS[] = {NAV_SE3_LOOP_OPTIONS_FIELDS(FIELD_ENTRY_nav_se3_loop_options)};
#define N_FIELDS(table) ((int)(sizeof table / sizeof table[0]))

typedef struct {
    const char *name;                     /* the struct's C name, as the registry's */
    const field *fields;
    int n;
} options_struct;
static const options_struct OPTION_STRUCTS[] = {
    {"nav_run_limits", RUN_LIMITS, N_FIELDS(RUN_LIMITS)}, {"nav_sim_options", SIM_OPTIONS, N_FIELDS(SIM_OPTIONS)},
    {"nav_servo_options", SERVO_OPTIONS, N_FIELDS(SERVO_OPTIONS)}, {"nav_loop_options", LOOP_OPTIONS, N_FIELDS(LOOP_OPTIONS)},
    {"nav_se3_loop_options", SE3_LOOP_OPTIONS, N_FIELDS(SE3_LOOP_OPTIONS)}};
enum { RUN_LIMITS_I, SIM_OPTIONS_I, SERVO_OPTIONS_I, LOOP_OPTIONS_I, SE3_LOOP_OPTIONS_I };

/* Fill the struct at out from a dict holding exactly its members, each of its type: a float (or int) for
 * a double, an int for a long, a bool for a bool, one of the enumeration's names for an enumeration.
 * -1 with a TypeError or ValueError naming the member otherwise. */
static int fill_options(PyObject *dict, int which, void *out)
{
    const options_struct *st = &OPTION_STRUCTS[which];
    if (!PyDict_Check(dict)) {
        PyErr_Format(PyExc_TypeError, "%s: expected a dict of its members", st->name);
        return -1;
    }
    if (PyDict_Size(dict) != st->n) {
        PyErr_Format(PyExc_TypeError, "%s: expected its %d members, got %zd entries", st->name, st->n,
                     PyDict_Size(dict));
        return -1;
    }
    for (int i = 0; i < st->n; ++i) {
        const field *f = &st->fields[i];
        PyObject *v = PyDict_GetItemString(dict, f->name);       /* borrowed */
        char *at = (char *)out + f->offset;
        if (v == NULL) {
            PyErr_Format(PyExc_TypeError, "%s: missing member %s", st->name, f->name);
            return -1;
        }
        if (f->kind == KIND_DOUBLE && (PyFloat_Check(v) || (PyLong_Check(v) && !PyBool_Check(v)))) {
            double x = PyFloat_AsDouble(v);
            if (x == -1.0 && PyErr_Occurred()) return -1;
            memcpy(at, &x, sizeof x);
        } else if (f->kind == KIND_LONG && PyLong_Check(v) && !PyBool_Check(v)) {
            long x = PyLong_AsLong(v);
            if (x == -1 && PyErr_Occurred()) return -1;
            memcpy(at, &x, sizeof x);
        } else if (f->kind == KIND_BOOL && PyBool_Check(v)) {
            bool x = v == Py_True;
            memcpy(at, &x, sizeof x);
        } else if (f->kind == KIND_ENUM && PyUnicode_Check(v)) {
            const char *name = PyUnicode_AsUTF8(v);
            if (name == NULL) return -1;
            int k = 0;
            while (k < f->n_names && strcmp(f->names[k], name) != 0) ++k;
            if (k == f->n_names) {
                PyErr_Format(PyExc_ValueError, "%s.%s: unknown %R", st->name, f->name, v);
                return -1;
            }
            memcpy(at, &k, sizeof k);     /* the enumerations are ints (NAV_N_* < 2^31) */
        } else {
            static const char *const what[] = {"a float", "an int", "a bool", "a name"};
            PyErr_Format(PyExc_TypeError, "%s.%s: expected %s, got %R", st->name, f->name, what[f->kind], v);
            return -1;
        }
    }
    return 0;
}

/* PyModule_AddObject stealing obj even on failure (PyModule_Add of Python 3.13). */
static int add_owned(PyObject *m, const char *name, PyObject *obj)
{
    if (obj == NULL) return -1;
    if (PyModule_AddObject(m, name, obj) < 0) { Py_DECREF(obj); return -1; }
    return 0;
}

/* The members of every options struct, by its name (the extension's OPTIONS: a test checks the registry's). */
static PyObject *option_members(void)
{
    PyObject *d = PyDict_New();
    for (int i = 0; d && i < (int)(sizeof OPTION_STRUCTS / sizeof OPTION_STRUCTS[0]); ++i) {
        PyObject *names = PyList_New(OPTION_STRUCTS[i].n);
        for (int j = 0; names && j < OPTION_STRUCTS[i].n; ++j)
            PyList_SET_ITEM(names, j, PyUnicode_FromString(OPTION_STRUCTS[i].fields[j].name));
        if (names == NULL || PyDict_SetItemString(d, OPTION_STRUCTS[i].name, names) < 0) {
            Py_XDECREF(names);
            Py_DECREF(d);
            return NULL;
        }
        Py_DECREF(names);
    }
    return d;
}

/* ---- the simulator -------------------------------------------------------------------- */

/* simulate(fn, options, limits, x0[6], geometry, goal, goal_q[3], t[M], x[M*6], phi[M], one_minus_phi[M],
 * u[M*3], mode[M], results): one trajectory (options and limits: dicts of nav_sim_options' and nav_run_limits'
 * members), at most M samples kept (evenly thinned), mode the unicycle law's (registry.UNICYCLE_MODES); returns
 * the count. */
static PyObject *py_simulate(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *const names[11] = {"x0", "geometry", "goal", "goal_q", "t", "x", "phi",
                                          "one_minus_phi", "u", "mode", "results"};
    Py_buffer v[11];
    nav_sim_options o;
    nav_run_limits run;
    if (nargs < 3) { PyErr_SetString(PyExc_TypeError, "simulate: expected 14 arguments"); return NULL; }
    const nav_navfn *fn = navfn_arg(args[0]);
    if (fn == NULL || fill_options(args[1], SIM_OPTIONS_I, &o) < 0 || fill_options(args[2], RUN_LIMITS_I, &run) < 0
        || get_all("simulate", args + 3, nargs - 3, v, 11, 4, names) < 0)
        return NULL;
    Py_ssize_t cap = length(&v[4]);
    if (check_len(v, 0, 6, names) || check_len(v, 1, fn->n_geometry, names) || check_len(v, 2, fn->n_goal, names)
        || check_len(v, 3, 3, names) || check_len(v, 5, 6 * cap, names) || check_len(v, 6, cap, names)
        || check_len(v, 7, cap, names) || check_len(v, 8, 3 * cap, names) || check_len(v, 9, cap, names)
        || check_len(v, 10, NAV_N_SIM_RES, names)) {
        release_all(v, 11);
        return NULL;
    }
    nav_record r = {.t = v[4].buf, .channel = {v[5].buf, v[6].buf, v[7].buf, v[8].buf, v[9].buf},
                    .width = {6, 1, 1, 3, 1}, .channels = 5, .cap = cap, .stride = 1};
    long count;
    Py_BEGIN_ALLOW_THREADS
    count = nav_simulate(fn, v[0].buf, v[1].buf, v[2].buf, v[3].buf, &o, &run, &r, v[10].buf);
    Py_END_ALLOW_THREADS
    release_all(v, 11);
    return PyLong_FromLong(count);
}

/* simulate_batch(fn, options, limits, x0[n*6], geometry, goal, goal_q[3], results[n*R]): n trajectories,
 * results only. */
static PyObject *py_simulate_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *const names[5] = {"x0", "geometry", "goal", "goal_q", "results"};
    Py_buffer v[5];
    nav_sim_options o;
    nav_run_limits run;
    if (nargs < 3) { PyErr_SetString(PyExc_TypeError, "simulate_batch: expected 8 arguments"); return NULL; }
    const nav_navfn *fn = navfn_arg(args[0]);
    if (fn == NULL || fill_options(args[1], SIM_OPTIONS_I, &o) < 0 || fill_options(args[2], RUN_LIMITS_I, &run) < 0
        || get_all("simulate_batch", args + 3, nargs - 3, v, 5, 4, names) < 0)
        return NULL;
    Py_ssize_t n = length(&v[0]) / 6;
    if (check_len(v, 0, 6 * n, names) || check_len(v, 1, fn->n_geometry, names) || check_len(v, 2, fn->n_goal, names)
        || check_len(v, 3, 3, names) || check_len(v, 4, NAV_N_SIM_RES * n, names)) {
        release_all(v, 5);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; ++i) {
        nav_record r = {0};
        nav_simulate(fn, (const double *)v[0].buf + 6 * i, v[1].buf, v[2].buf, v[3].buf, &o, &run, &r,
                     (double *)v[4].buf + NAV_N_SIM_RES * i);
    }
    Py_END_ALLOW_THREADS
    release_all(v, 5);
    Py_RETURN_NONE;
}

/* ---- the backward-stable inverse ----------------------------------------------------- */

/* pose_from_image(z[n*3], geometry, q[n*3]): nav_pose_from_image of every row (NaN outside I). */
static PyObject *py_pose_from_image(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *const names[3] = {"z", "geometry", "q"};
    Py_buffer v[3];
    if (get_all("pose_from_image", args, nargs, v, 3, 2, names) < 0) return NULL;
    Py_ssize_t n = length(&v[0]) / 3;
    if (check_len(v, 0, 3 * n, names) || check_len(v, 1, NAV_N_PREPARED, names) || check_len(v, 2, 3 * n, names)) {
        release_all(v, 3);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    nav_work work;
    for (Py_ssize_t i = 0; i < n; ++i)
        nav_pose_from_image(&work, v[1].buf, (const double *)v[0].buf + 3 * i, (double *)v[2].buf + 3 * i);
    Py_END_ALLOW_THREADS
    release_all(v, 3);
    Py_RETURN_NONE;
}

/* ---- the camera loop ------------------------------------------------------------------ */

/* camera_loop(fn, servo, limits, loop, x0[n*7], truth, model, goal, zstar[3], qstar[3], goal_q[3],
 * results[n*R], t[M], x[M*6], u[M*3]): n camera-loop trajectories from rows (q0, qdot0, noise seed)
 * (servo, limits, loop: dicts of nav_servo_options', nav_run_limits' and nav_loop_options' members);
 * with n = 1 and M >= 2, up to M samples are kept (evenly thinned) and their count is returned. */
static PyObject *py_camera_loop(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *const names[11] = {"x0", "truth", "model", "goal", "zstar", "qstar", "goal_q",
                                          "results", "t", "x", "u"};
    Py_buffer v[11];
    nav_servo_options servo;
    nav_run_limits run;
    nav_loop_options loop;
    if (nargs < 4) { PyErr_SetString(PyExc_TypeError, "camera_loop: expected 15 arguments"); return NULL; }
    const nav_navfn *fn = navfn_arg(args[0]);
    if (fn == NULL || fill_options(args[1], SERVO_OPTIONS_I, &servo) < 0
        || fill_options(args[2], RUN_LIMITS_I, &run) < 0 || fill_options(args[3], LOOP_OPTIONS_I, &loop) < 0
        || get_all("camera_loop", args + 4, nargs - 4, v, 11, 7, names) < 0)
        return NULL;
    Py_ssize_t n = length(&v[0]) / 7, cap = length(&v[8]);
    if (check_len(v, 0, 7 * n, names) || check_len(v, 1, fn->n_geometry, names)
        || check_len(v, 2, fn->n_geometry, names) || check_len(v, 3, fn->n_goal, names)
        || check_len(v, 4, 3, names) || check_len(v, 5, 3, names) || check_len(v, 6, 3, names)
        || check_len(v, 7, NAV_N_CMP_RES * n, names) || check_len(v, 9, 6 * cap, names)
        || check_len(v, 10, 3 * cap, names)) {
        release_all(v, 11);
        return NULL;
    }
    if (cap >= 2 && n != 1) {
        release_all(v, 11);
        PyErr_SetString(PyExc_ValueError, "t: samples are kept for a single trajectory only");
        return NULL;
    }
    nav_loop_problem p = {.dims = servo.plant == NAV_PLANT_UNICYCLE ? &NAV_UNICYCLE : &NAV_PLANAR, .fn = fn,
                          .truth = v[1].buf, .model = v[2].buf, .goal = v[3].buf, .zstar = v[4].buf,
                          .qstar = v[5].buf, .goal_q = v[6].buf, .servo = &servo, .run = &run, .loop = &loop};
    long count = 0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; ++i) {
        nav_record r = {.t = v[8].buf, .channel = {v[9].buf, v[10].buf}, .width = {6, 3}, .channels = 2, .cap = cap,
                        .stride = 1};
        count = nav_camera_loop(&p, (const double *)v[0].buf + 7 * i, &r, (double *)v[7].buf + NAV_N_CMP_RES * i);
        if (count < 0) break;                 /* the servo's options refused: the same for every start */
    }
    Py_END_ALLOW_THREADS
    release_all(v, 11);
    if (count < 0) {
        PyErr_Format(PyExc_ValueError, "servo: %s", nav_servo_message((int)count));
        return NULL;
    }
    return PyLong_FromLong(count);
}

/* ---- the SE(3) camera loop ------------------------------------------------------------ */

/* The problem's buffers, after (options[, limits]): truth, model, goal_q, model_goal, goal_input, taught. */
#define SE3_PROBLEM_NAMES "truth", "model", "goal_q", "model_goal", "goal_input", "taught"
static const Py_ssize_t SE3_PROBLEM_SIZES[] = {NAV_SE3_TARGET, NAV_SE3_TARGET, NAV_SE3_POSE, NAV_SE3_POSE,
                                               NAV_SE3_GOAL, 7};

/* Fill p from the options dict and the six problem buffers v[first..first+6): 0, or -1 with the error set. */
static int se3_problem(PyObject *options, nav_se3_loop_options *o, Py_buffer *v, int first, const char *const *names,
                       nav_se3_problem *p)
{
    if (fill_options(options, SE3_LOOP_OPTIONS_I, o) < 0) return -1;
    const char *bad = nav_se3_check(o);
    if (bad) {
        PyErr_Format(PyExc_ValueError, "nav_se3_loop_options.%s", bad);
        return -1;
    }
    for (int i = 0; i < 6; ++i) if (check_len(v, first + i, SE3_PROBLEM_SIZES[i], names)) return -1;
    *p = (nav_se3_problem){.o = o, .truth = v[first].buf, .model = v[first + 1].buf, .goal_q = v[first + 2].buf,
                           .model_goal = v[first + 3].buf, .goal_input = v[first + 4].buf, .taught = v[first + 5].buf};
    return 0;
}

/* se3_camera_loop(options, limits, x0[n*13], truth, model, goal_q, model_goal, goal_input, taught, results[n*R]):
 * n runs from rows (pose, noise seed) (options, limits: dicts of nav_se3_loop_options' and nav_run_limits'
 * members). */
static PyObject *py_se3_camera_loop(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *const names[8] = {"x0", SE3_PROBLEM_NAMES, "results"};
    Py_buffer v[8];
    nav_se3_loop_options o;
    nav_run_limits run;
    nav_se3_problem p;
    if (nargs < 2) { PyErr_SetString(PyExc_TypeError, "se3_camera_loop: expected 10 arguments"); return NULL; }
    if (fill_options(args[1], RUN_LIMITS_I, &run) < 0 || get_all("se3_camera_loop", args + 2, nargs - 2, v, 8, 7,
                                                                  names) < 0)
        return NULL;
    Py_ssize_t n = length(&v[0]) / (NAV_SE3_POSE + 1);
    if (se3_problem(args[0], &o, v, 1, names, &p) < 0 || check_len(v, 0, (NAV_SE3_POSE + 1) * n, names)
        || check_len(v, 7, NAV_N_CMP_RES * n, names)) {
        release_all(v, 8);
        return NULL;
    }
    const char *bad = !(run.tol > 0 && isfinite(run.tol)) ? "tol" : !(run.t_max > 0 && isfinite(run.t_max)) ? "t_max"
                      : run.max_steps < 1 ? "max_steps" : !(run.rtol > 0 && run.atol > 0 && run.h0 > 0) ? "rtol, atol, h0"
                      : !(run.scale > 0 && isfinite(run.scale)) ? "scale" : NULL;
    for (Py_ssize_t i = 0; bad == NULL && i < n; ++i) {
        const double *row = (const double *)v[0].buf + (NAV_SE3_POSE + 1) * i;
        for (int j = 0; j < NAV_SE3_POSE; ++j) if (!isfinite(row[j])) bad = "x0: a pose must be finite";
        if (!(row[NAV_SE3_POSE] >= 0 && row[NAV_SE3_POSE] < 0x1p63)) bad = "x0: a noise seed must be in [0, 2^63)";
    }
    if (bad) {
        release_all(v, 8);
        PyErr_Format(PyExc_ValueError, "se3_camera_loop: %s: out of range", bad);
        return NULL;
    }
    p.run = &run;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; ++i)
        nav_se3_camera_loop(&p, (const double *)v[0].buf + (NAV_SE3_POSE + 1) * i, (double *)v[7].buf + NAV_N_CMP_RES * i);
    Py_END_ALLOW_THREADS
    release_all(v, 8);
    Py_RETURN_NONE;
}

/* se3_command(options, truth, model, goal_q, model_goal, goal_input, taught, zeta[7], H[12], u[6]) -> bool: the pose
 * H the law's model reads from the frame zeta and the law's twist u there, certified over a period if the options
 * hold one (a navigation-function law); False (H, u NaN) where it reads no pose or the law is not defined. */
static PyObject *py_se3_command(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *const names[9] = {SE3_PROBLEM_NAMES, "zeta", "H", "u"};
    Py_buffer v[9];
    nav_se3_loop_options o;
    nav_se3_problem p;
    if (nargs < 1) { PyErr_SetString(PyExc_TypeError, "se3_command: expected 10 arguments"); return NULL; }
    if (get_all("se3_command", args + 1, nargs - 1, v, 9, 7, names) < 0) return NULL;
    if (se3_problem(args[0], &o, v, 0, names, &p) < 0 || check_len(v, 6, 7, names)
        || check_len(v, 7, NAV_SE3_POSE, names) || check_len(v, 8, 6, names)) {
        release_all(v, 9);
        return NULL;
    }
    double *H = v[7].buf, *u = v[8].buf;
    nav_work work;
    int ok = nav_se3_read(&work, &p, v[6].buf, H) && nav_se3_command(&work, &p, H, v[6].buf, u);
    if (ok && o.hold > 0 && (o.law == NAV_SE3_LAW_NF || o.law == NAV_SE3_LAW_NF_PAPER))
        nav_se3_certify(&work, &p, H, o.hold, u);
    if (!ok) for (int i = 0; i < 6; ++i) u[i] = NAN;
    if (!ok) for (int i = 0; i < NAV_SE3_POSE; ++i) H[i] = NAN;
    release_all(v, 9);
    return PyBool_FromLong(ok);
}

/* se3_reads(truth, model, zeta[n*7]): each image the true camera shows as the law's model reads it, in place
 * (nav_se3_as_model_reads). */
static PyObject *py_se3_reads(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *const names[3] = {"truth", "model", "zeta"};
    Py_buffer v[3];
    if (get_all("se3_reads", args, nargs, v, 3, 2, names) < 0) return NULL;
    Py_ssize_t n = length(&v[2]) / 7;
    if (check_len(v, 0, NAV_SE3_TARGET, names) || check_len(v, 1, NAV_SE3_TARGET, names)
        || check_len(v, 2, 7 * n, names)) {
        release_all(v, 3);
        return NULL;
    }
    nav_se3_problem p = {.truth = v[0].buf, .model = v[1].buf};
    for (Py_ssize_t i = 0; i < n; ++i) nav_se3_as_model_reads(&p, (double *)v[2].buf + 7 * i);
    release_all(v, 3);
    Py_RETURN_NONE;
}

/* The pose filter's state buffer: the estimate (12), its covariance (36), whether it has one (1). */
#define SE3_FILTER_STATE (NAV_SE3_POSE + 36 + 1)
static void filter_in(nav_se3_filter *f, const double *state)
{
    memcpy(f->H, state, sizeof f->H);
    memcpy(f->P, state + NAV_SE3_POSE, sizeof f->P);
    f->has = state[NAV_SE3_POSE + 36] != 0;
}
static void filter_out(const nav_se3_filter *f, double *state)
{
    memcpy(state, f->H, sizeof f->H);
    memcpy(state + NAV_SE3_POSE, f->P, sizeof f->P);
    state[NAV_SE3_POSE + 36] = f->has;
}

/* se3_filter_predict(state[49], u[6], dt, motion_error, memory): nav_se3_filter_predict on the state in place. */
static PyObject *py_se3_filter_predict(PyObject *self, PyObject *args)
{
    (void)self;
    static const char *const names[2] = {"state", "u"};
    PyObject *objs[2];
    Py_buffer v[2];
    nav_se3_filter f = {0};
    double dt;
    if (!PyArg_ParseTuple(args, "OOddd:se3_filter_predict", &objs[0], &objs[1], &dt, &f.motion_error, &f.memory))
        return NULL;
    if (get_buffer(objs[0], &v[0], 1, names[0]) < 0) return NULL;
    if (get_buffer(objs[1], &v[1], 0, names[1]) < 0) { release_all(v, 1); return NULL; }
    if (check_len(v, 0, SE3_FILTER_STATE, names) || check_len(v, 1, 6, names)) { release_all(v, 2); return NULL; }
    filter_in(&f, v[0].buf);
    nav_se3_filter_predict(&f, v[1].buf, dt);
    filter_out(&f, v[0].buf);
    release_all(v, 2);
    Py_RETURN_NONE;
}

/* se3_filter_update(state[49], target[9], zeta[7], noise) -> bool: nav_se3_filter_update on the state in place. */
static PyObject *py_se3_filter_update(PyObject *self, PyObject *args)
{
    (void)self;
    static const char *const names[3] = {"state", "target", "zeta"};
    PyObject *objs[3];
    Py_buffer v[3];
    nav_se3_filter f = {0};
    if (!PyArg_ParseTuple(args, "OOOd:se3_filter_update", &objs[0], &objs[1], &objs[2], &f.noise)) return NULL;
    for (int i = 0; i < 3; ++i)
        if (get_buffer(objs[i], &v[i], i == 0, names[i]) < 0) { release_all(v, i); return NULL; }
    if (check_len(v, 0, SE3_FILTER_STATE, names) || check_len(v, 1, NAV_SE3_TARGET, names) || check_len(v, 2, 7, names)) {
        release_all(v, 3);
        return NULL;
    }
    filter_in(&f, v[0].buf);
    nav_work work;
    int ok = nav_se3_filter_update(&f, &work, v[1].buf, v[2].buf);
    filter_out(&f, v[0].buf);
    release_all(v, 3);
    return PyBool_FromLong(ok);
}

/* ---- the single-state fast path ------------------------------------------------------- */

/* Evaluator(function, metric, gain, inertia, far_inertia, scale, geometry, goal): one navigation function with
 * its  grad(q), u(q) = -gain M(q) grad(q) and evaluate(q) take q as three float64 values
 * (a 1-d float64 array, or a list or tuple of three floats) and return new arrays; they return
 * None for anything else, a non-finite q or a q outside V, so the caller's validating path can
 * say why. */
typedef struct {
    PyObject_HEAD
    const nav_navfn *fn;
    int metric;
    double gain, inertia, scale, far_inertia;
    double params[2 * NAV_MAX_INPUT];  /* geometry, then goal */
} Evaluator;

static PyObject *numpy_empty, *three;
static PyTypeObject *numpy_ndarray;

/* q into x: 1 if it is three finite float64 values read without running any Python code. */
static int read_q(PyObject *q, double *x)
{
    if (PyTuple_Check(q) || PyList_Check(q)) {
        if (PySequence_Fast_GET_SIZE(q) != 3) return 0;
        for (int i = 0; i < 3; ++i) {
            PyObject *item = PySequence_Fast_GET_ITEM(q, i);
            if (!PyFloat_CheckExact(item)) return 0;      /* anything else goes the validating way */
            x[i] = PyFloat_AS_DOUBLE(item);
        }
    } else {
        Py_buffer view;                   /* an exact numpy array only: a subclass (a masked array) may mean more */
        if (Py_TYPE(q) != numpy_ndarray) return 0;
        if (PyObject_GetBuffer(q, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) { PyErr_Clear(); return 0; }
        int ok = view.ndim == 1 && view.shape[0] == 3 && is_native_double(view.format);
        if (ok) memcpy(x, view.buf, 3 * sizeof(double));
        PyBuffer_Release(&view);
        if (!ok) return 0;
    }
    return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]);
}

/* A new float64 array of the three values v. */
static PyObject *new_vector(const double *v)
{
    PyObject *out = PyObject_Vectorcall(numpy_empty, &three, 1, NULL);
    if (out == NULL) return NULL;
    Py_buffer view;
    if (PyObject_GetBuffer(out, &view, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE) < 0) { Py_DECREF(out); return NULL; }
    memcpy(view.buf, v, 3 * sizeof(double));
    PyBuffer_Release(&view);
    return out;
}

/* phi, 1 - phi and grad phi (control = 0) or the control u = -gain M grad phi (control = 1) at q,
 * as a new array; NULL with no error set: not handled here. */
static PyObject *evaluator_run(Evaluator *e, PyObject *q, int control, double *phi, double *omp)
{
    double x[6] = {0}, g[3];
    nav_work work;
    const double *geometry = e->params, *goal = e->params + e->fn->n_geometry;
    if (!read_q(q, x)) return NULL;
    if (control && e->metric == NAV_METRIC_IMAGE) {
        nav_image_eval img;
        if (!nav_image_at(&work, e->fn, x, geometry, goal, &img)) return NULL;
        *phi = img.phi;
        *omp = img.omp;
        nav_image_direction(img.L, nav_image_inertia(e->inertia, e->far_inertia, img.phi), e->scale, img.grad_z, NULL, g);
    } else {
        nav_call(&work, e->fn->eval, x, geometry, goal, phi, omp, g, NULL);
        if (isnan(*phi)) return NULL;
    }
    if (control) for (int i = 0; i < 3; ++i) g[i] *= -e->gain;
    if (!(isfinite(*omp) && isfinite(g[0]) && isfinite(g[1]) && isfinite(g[2]))) return NULL;  /* the slow path says why */
    return new_vector(g);
}

static PyObject *evaluator_vector(PyObject *self, PyObject *q, int control)
{
    double phi, omp;
    PyObject *g = evaluator_run((Evaluator *)self, q, control, &phi, &omp);
    if (g == NULL && !PyErr_Occurred()) Py_RETURN_NONE;
    return g;
}

static PyObject *evaluator_grad(PyObject *self, PyObject *q) { return evaluator_vector(self, q, 0); }

static PyObject *evaluator_u(PyObject *self, PyObject *q) { return evaluator_vector(self, q, 1); }

static PyObject *evaluator_evaluate(PyObject *self, PyObject *q)
{
    double phi, omp;
    PyObject *g = evaluator_run((Evaluator *)self, q, 0, &phi, &omp);
    if (g == NULL) {
        if (PyErr_Occurred()) return NULL;
        Py_RETURN_NONE;
    }
    return Py_BuildValue("(ddN)", phi, omp, g);
}

static int evaluator_init(PyObject *self, PyObject *args, PyObject *kw)
{
    (void)kw;
    Evaluator *e = (Evaluator *)self;
    PyObject *index;
    Py_buffer geometry, goal;
    int metric;
    double gain, inertia, far_inertia, scale;
    if (!PyArg_ParseTuple(args, "Oiddddy*y*:Evaluator", &index, &metric, &gain, &inertia, &far_inertia, &scale,
                          &geometry, &goal))
        return -1;
    const nav_navfn *fn = navfn_arg(index);
    int ok = fn != NULL && geometry.len == fn->n_geometry * (Py_ssize_t)sizeof(double)
             && goal.len == fn->n_goal * (Py_ssize_t)sizeof(double) && fn->n_geometry <= NAV_MAX_INPUT
             && fn->n_goal <= NAV_MAX_INPUT
             && metric >= 0 && metric < NAV_N_METRIC && isfinite(gain) && inertia > 0 && isfinite(inertia)
             && far_inertia >= 0 && isfinite(far_inertia)
             && scale > 0 && isfinite(scale);
    if (ok) {
        e->fn = fn;
        e->metric = metric;
        e->gain = gain;
        e->inertia = inertia;
        e->scale = scale;
        memcpy(e->params, geometry.buf, geometry.len);
        memcpy(e->params + fn->n_geometry, goal.buf, goal.len);
        e->far_inertia = far_inertia;
    }
    PyBuffer_Release(&geometry);
    PyBuffer_Release(&goal);
    if (!ok && !PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "Evaluator: parameters of the wrong size or range");
    return ok ? 0 : -1;
}

static PyMethodDef evaluator_methods[] = {
    {"grad", evaluator_grad, METH_O, "grad(q) -> grad phi as a new array, or None"},
    {"u", evaluator_u, METH_O, "u(q) -> -gain M(q) grad phi as a new array, or None"},
    {"evaluate", evaluator_evaluate, METH_O, "evaluate(q) -> (phi, 1 - phi, grad phi), or None"},
    {NULL, NULL, 0, NULL}
};

static PyTypeObject EvaluatorType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "navservo._ext.Evaluator",
    .tp_basicsize = sizeof(Evaluator),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Evaluator(function, metric, gain, inertia, scale, geometry, goal): the single-state fast path of a navigation function",
    .tp_methods = evaluator_methods,
    .tp_init = evaluator_init,
    .tp_new = PyType_GenericNew,
};

/* ---- the image servo ------------------------------------------------------------------ */

/* ImageServo(function, model, goal, zstar, qstar, options): the C image servo (servo.c) with its
 * problem copied in.  step(z, t, qdot, u) takes z and qdot as 3 float64 values or None, writes the
 * command into u (3 float64) and returns the servo's status code; reset(); pose(out) -> bool. */
typedef struct {
    PyObject_HEAD
    nav_servo servo;
    int ready;
} ImageServo;

/* Three float64 values of obj copied into v (1), None (0), or -1 with an error naming it. */
static int read_three(PyObject *obj, double *v, int writable, const char *what)
{
    Py_buffer view;
    if (obj == Py_None && !writable) return 0;
    if (get_buffer(obj, &view, writable, what) < 0) return -1;
    if (view.len != 3 * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "%s: expected 3 values, got %zd", what, length(&view));
        PyBuffer_Release(&view);
        return -1;
    }
    if (!writable) memcpy(v, view.buf, 3 * sizeof(double));
    PyBuffer_Release(&view);
    return 1;
}

static PyObject *servo_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    ImageServo *s = (ImageServo *)self;
    double z[3], qdot[3], u[3], t;
    if (nargs != 4) { PyErr_SetString(PyExc_TypeError, "step: expected (z, t, qdot, u)"); return NULL; }
    int has_z = read_three(args[0], z, 0, "z");
    if (has_z < 0) return NULL;
    t = PyFloat_AsDouble(args[1]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    int has_qdot = read_three(args[2], qdot, 0, "qdot");
    if (has_qdot < 0 || read_three(args[3], u, 1, "u") < 0) return NULL;
    if (!s->ready) { PyErr_SetString(PyExc_RuntimeError, "ImageServo: not initialised"); return NULL; }
    int status = nav_servo_step(&s->servo, has_z ? z : NULL, t, has_qdot ? qdot : NULL, u);
    if (status >= 0) {                    /* u is read again only now: nothing ran between */
        Py_buffer out;
        if (get_buffer(args[3], &out, 1, "u") < 0) return NULL;
        if (out.len == 3 * (Py_ssize_t)sizeof(double)) memcpy(out.buf, u, sizeof u);
        PyBuffer_Release(&out);
    }
    return PyLong_FromLong(status);
}

static PyObject *servo_hold(PyObject *self, PyObject *arg)
{
    ImageServo *s = (ImageServo *)self;
    double u[3];
    int got = read_three(arg, u, 0, "u");
    if (got != 1) {
        if (got == 0) PyErr_SetString(PyExc_TypeError, "u: expected 3 float64 values, got None");
        return NULL;
    }
    if (!(isfinite(u[0]) && isfinite(u[1]) && isfinite(u[2]))) {
        PyErr_SetString(PyExc_ValueError, "u: must be finite");
        return NULL;
    }
    if (s->ready) nav_servo_hold(&s->servo, u);
    Py_RETURN_NONE;
}

static PyObject *servo_reset(PyObject *self, PyObject *unused)
{
    (void)unused;
    ImageServo *s = (ImageServo *)self;
    if (s->ready) nav_servo_reset(&s->servo);
    Py_RETURN_NONE;
}

/* Copy n values of v (if not NULL) into the writable buffer out: whether it did. */
static PyObject *copy_out(const double *v, Py_ssize_t n, PyObject *out)
{
    Py_buffer view;
    if (get_buffer(out, &view, 1, "out") < 0) return NULL;
    int ok = v != NULL && view.len == n * (Py_ssize_t)sizeof(double);
    if (ok) memcpy(view.buf, v, n * sizeof(double));
    PyBuffer_Release(&view);
    return PyBool_FromLong(ok);
}

static PyObject *servo_pose(PyObject *self, PyObject *out)
{
    ImageServo *s = (ImageServo *)self;
    return copy_out(s->ready ? nav_servo_pose(&s->servo) : NULL, 3, out);
}

static PyObject *servo_covariance(PyObject *self, PyObject *out)
{
    ImageServo *s = (ImageServo *)self;
    return copy_out(s->ready ? nav_servo_covariance(&s->servo) : NULL, 9, out);
}

/* copy() -> ImageServo: an independent servo in the same state (nav_servo is plain data). */
static PyObject *servo_copy(PyObject *self, PyObject *unused)
{
    (void)unused;
    ImageServo *copy = PyObject_New(ImageServo, Py_TYPE(self));
    if (copy == NULL) return NULL;
    copy->servo = ((ImageServo *)self)->servo;
    copy->ready = ((ImageServo *)self)->ready;
    return (PyObject *)copy;
}

/* assign(other): this servo's state becomes other's (a copy of it; the same problem or not). */
static PyObject *servo_assign(PyObject *self, PyObject *other)
{
    if (!PyObject_TypeCheck(other, Py_TYPE(self))) {
        PyErr_SetString(PyExc_TypeError, "assign: expected an ImageServo");
        return NULL;
    }
    ((ImageServo *)self)->servo = ((ImageServo *)other)->servo;
    ((ImageServo *)self)->ready = ((ImageServo *)other)->ready;
    Py_RETURN_NONE;
}

static PyObject *servo_frames(PyObject *self, void *closure)
{
    (void)closure;
    return PyLong_FromLong(((ImageServo *)self)->servo.frames);
}

/* ImageServo(fn, options, model, goal, zstar, qstar): options a dict of nav_servo_options' members. */
static int servo_init(PyObject *self, PyObject *args, PyObject *kw)
{
    (void)kw;
    ImageServo *s = (ImageServo *)self;
    PyObject *index, *options;
    Py_buffer b[4];
    nav_servo_options opt;
    static const char *const names[4] = {"model", "goal", "zstar", "qstar"};
    if (!PyArg_ParseTuple(args, "OO!y*y*y*y*:ImageServo", &index, &PyDict_Type, &options, &b[0], &b[1], &b[2], &b[3]))
        return -1;
    const nav_navfn *fn = navfn_arg(index);
    Py_ssize_t want[4] = {fn ? fn->n_geometry : 0, fn ? fn->n_goal : 0, 3, 3};
    int ok = fn != NULL && fill_options(options, SERVO_OPTIONS_I, &opt) == 0;
    for (int i = 0; ok && i < 4; ++i) {
        if (b[i].len != want[i] * (Py_ssize_t)sizeof(double)) {
            PyErr_Format(PyExc_ValueError, "ImageServo: %s: expected %zd float64 values", names[i], want[i]);
            ok = 0;
        }
    }
    if (ok && !(opt.hold > 0 && opt.substeps >= 1 && opt.substeps <= NAV_MAX_SUBSTEPS && opt.delay >= 0
                && opt.delay <= NAV_SERVO_MAX_DELAY)) {
        PyErr_SetString(PyExc_ValueError, "ImageServo: options out of range");
        ok = 0;
    }
    int err = ok ? nav_servo_setup(&s->servo, fn, b[0].buf, b[1].buf, b[2].buf, b[3].buf, &opt) : 0;
    if (err) {
        PyErr_Format(PyExc_ValueError, "ImageServo: %s", nav_servo_message(err));
        ok = 0;
    }
    for (int i = 0; i < 4; ++i) PyBuffer_Release(&b[i]);
    s->ready = ok;
    return ok ? 0 : -1;
}

static PyMethodDef servo_methods[] = {
    {"step", (PyCFunction)(void (*)(void))servo_step, METH_FASTCALL,
     "step(z, t, qdot, u) -> status: one frame (z, qdot: 3 float64 values or None); the command into u"},
    {"reset", servo_reset, METH_NOARGS, "reset(): start over"},
    {"hold", servo_hold, METH_O, "hold(u): the command actually sent this frame (3 float64 values)"},
    {"pose", servo_pose, METH_O, "pose(out) -> bool: the pose estimate now into out, if there is one"},
    {"covariance", servo_covariance, METH_O, "covariance(out) -> bool: the filter's covariance (9) into out"},
    {"copy", servo_copy, METH_NOARGS, "copy() -> ImageServo: an independent servo in the same state"},
    {"__copy__", servo_copy, METH_NOARGS, "the same as copy()"},
    {"assign", servo_assign, METH_O, "assign(other): this servo's state becomes a copy of other's"},
    {NULL, NULL, 0, NULL}
};

static PyGetSetDef servo_getset[] = {
    {"frames", servo_frames, NULL, "frames stepped since the last reset", NULL},
    {NULL, NULL, NULL, NULL, NULL}
};

static PyTypeObject ImageServoType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "navservo._ext.ImageServo",
    .tp_basicsize = sizeof(ImageServo),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "ImageServo(function, options, model, goal, zstar, qstar): the C image servo (servo.h)",
    .tp_methods = servo_methods,
    .tp_getset = servo_getset,
    .tp_init = servo_init,
    .tp_new = PyType_GenericNew,
};

/* ---- the SE(3) image servo (se3_servo.c) --------------------------------------------------- */

/* SE3Servo(target[9], goal_image[7], law, estimator, gain, rate, delay, noise, vmax, wmax, substeps, plant,
 * damping): the C SE(3) servo, initialised by nav_se3_servo_init (target: the model's (f, alpha, radius, point,
 * tangent); law, estimator and plant by name).  step(zeta, t, twist, u) takes zeta as 7 float64 values or None, the
 * twist as 6 float64 values (second order) or None, writes the command into u (6 float64) and returns the status
 * code; reset(); pose(out[12]) -> bool; copy(). */
typedef struct {
    PyObject_HEAD
    nav_se3_servo servo;
    int ready;
} SE3Servo;

/* The index of name among n names, or -1 with a ValueError naming what. */
static int name_index(const char *name, const char *const *names, int n, const char *what)
{
    for (int i = 0; i < n; ++i) if (strcmp(names[i], name) == 0) return i;
    PyErr_Format(PyExc_ValueError, "SE3Servo: %s: unknown %s", what, name);
    return -1;
}

static int se3_servo_init(PyObject *self, PyObject *args, PyObject *kw)
{
    (void)kw;
    SE3Servo *s = (SE3Servo *)self;
    Py_buffer target, goal;
    PyObject *target_obj, *goal_obj;
    const char *law, *estimator, *plant;
    nav_se3_servo_params p;
    s->ready = 0;
    if (!PyArg_ParseTuple(args, "OOssddidddisd:SE3Servo", &target_obj, &goal_obj, &law, &estimator, &p.gain, &p.rate,
                          &p.delay, &p.noise, &p.vmax, &p.wmax, &p.substeps, &plant, &p.damping))
        return -1;
    if (get_buffer(target_obj, &target, 0, "target") < 0) return -1;
    if (get_buffer(goal_obj, &goal, 0, "goal_image") < 0) { PyBuffer_Release(&target); return -1; }
    int ok = 1;
    if (target.len != NAV_SE3_TARGET * (Py_ssize_t)sizeof(double) || goal.len != 7 * (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "SE3Servo: target: expected 9 float64 values, goal_image 7");
        ok = 0;
    }
    int li = ok ? name_index(law, SE3_LAW_NAMES, NAV_N_SE3_LAW, "law") : -1;
    int ei = li >= 0 ? name_index(estimator, ESTIMATOR_NAMES, NAV_N_ESTIMATOR, "estimator") : -1;
    int pi = ei >= 0 ? name_index(plant, PLANT_NAMES, NAV_N_PLANT, "plant") : -1;
    if (pi >= 0) {
        const double *t = target.buf;
        p.focal_length = t[0], p.half_angle = t[1], p.radius = t[2];
        memcpy(p.point, t + 3, sizeof p.point);
        memcpy(p.tangent, t + 6, sizeof p.tangent);
        memcpy(p.goal_image, goal.buf, sizeof p.goal_image);
        p.law = (nav_se3_law_kind)li, p.estimator = (nav_estimator_kind)ei, p.plant = (nav_plant_kind)pi;
        int err = nav_se3_servo_init(&s->servo, &p);
        if (err) PyErr_Format(PyExc_ValueError, "SE3Servo: %s", nav_servo_message(err));
        s->ready = err == 0;
    }
    PyBuffer_Release(&target);
    PyBuffer_Release(&goal);
    return s->ready ? 0 : -1;
}

/* n float64 values of obj copied into v (1), None (0, if allowed), or -1 with an error naming it. */
static int read_values(PyObject *obj, double *v, Py_ssize_t n, const char *what)
{
    Py_buffer view;
    if (obj == Py_None) return 0;
    if (get_buffer(obj, &view, 0, what) < 0) return -1;
    int ok = view.len == n * (Py_ssize_t)sizeof(double);
    if (ok) memcpy(v, view.buf, n * sizeof(double));
    else PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", what, n, length(&view));
    PyBuffer_Release(&view);
    return ok ? 1 : -1;
}

static PyObject *se3_servo_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    SE3Servo *s = (SE3Servo *)self;
    double zeta[7], twist[6], u[6];
    if (nargs != 4) { PyErr_SetString(PyExc_TypeError, "step: expected (zeta, t, twist, u)"); return NULL; }
    int has = read_values(args[0], zeta, 7, "zeta");
    if (has < 0) return NULL;
    double t = PyFloat_AsDouble(args[1]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    int moving = read_values(args[2], twist, 6, "twist");
    if (moving < 0) return NULL;
    Py_buffer out;
    if (get_buffer(args[3], &out, 1, "u") < 0) return NULL;
    if (!s->ready) {                      /* checked after the buffer (which may run Python), just before the step */
        PyBuffer_Release(&out);
        PyErr_SetString(PyExc_RuntimeError, "SE3Servo: not initialised");
        return NULL;
    }
    if (out.len != 6 * (Py_ssize_t)sizeof(double)) {
        PyBuffer_Release(&out);
        PyErr_SetString(PyExc_ValueError, "u: expected 6 float64 values");
        return NULL;
    }
    int status = nav_se3_servo_step(&s->servo, has ? zeta : NULL, t, moving ? twist : NULL, u);
    if (status >= 0) memcpy(out.buf, u, sizeof u);
    PyBuffer_Release(&out);
    return PyLong_FromLong(status);
}

static PyObject *se3_servo_reset(PyObject *self, PyObject *unused)
{
    (void)unused;
    SE3Servo *s = (SE3Servo *)self;
    if (s->ready) nav_se3_servo_reset(&s->servo);
    Py_RETURN_NONE;
}

static PyObject *se3_servo_pose(PyObject *self, PyObject *out)
{
    SE3Servo *s = (SE3Servo *)self;
    return copy_out(s->ready ? nav_se3_servo_pose(&s->servo) : NULL, NAV_SE3_POSE, out);
}

static PyObject *se3_servo_copy(PyObject *self, PyObject *unused)
{
    (void)unused;
    SE3Servo *copy = PyObject_New(SE3Servo, Py_TYPE(self));
    if (copy == NULL) return NULL;
    copy->servo = ((SE3Servo *)self)->servo;
    copy->ready = ((SE3Servo *)self)->ready;
    return (PyObject *)copy;
}

static PyObject *se3_servo_frames(PyObject *self, void *closure)
{
    (void)closure;
    return PyLong_FromLong(((SE3Servo *)self)->servo.frames);
}

static PyMethodDef se3_servo_methods[] = {
    {"step", (PyCFunction)(void (*)(void))se3_servo_step, METH_FASTCALL,
     "step(zeta, t, u) -> status: one frame (zeta: 7 float64 values or None); the twist into u (6 float64)"},
    {"reset", se3_servo_reset, METH_NOARGS, "reset(): start over"},
    {"pose", se3_servo_pose, METH_O, "pose(out) -> bool: the pose estimate now (12 values) into out, if any"},
    {"copy", se3_servo_copy, METH_NOARGS, "copy() -> SE3Servo: an independent servo in the same state"},
    {NULL, NULL, 0, NULL}
};

static PyGetSetDef se3_servo_getset[] = {
    {"frames", se3_servo_frames, NULL, "frames stepped since the last reset", NULL},
    {NULL, NULL, NULL, NULL, NULL}
};

static PyTypeObject SE3ServoType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "navservo._ext.SE3Servo",
    .tp_basicsize = sizeof(SE3Servo),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "SE3Servo(target, goal_image, law, estimator, gain, rate, delay, noise, vmax, wmax, substeps): "
              "the C SE(3) image servo (servo.h)",
    .tp_methods = se3_servo_methods,
    .tp_getset = se3_servo_getset,
    .tp_init = se3_servo_init,
    .tp_new = PyType_GenericNew,
};

/* ---- the polygon servo and its supervisor (polygon.c) ----------------------------------- */

/* PolygonServo(servos, goal_edge, level, thresholds): the C polygon servo (nav_polygon_servo) with a
 * copy of each ImageServo's state (servos: a sequence of n ImageServos), the goal edge, each edge's
 * level (n ints) and threshold (n float64).  step(z, t, qdot, u) takes z as a sequence of n entries
 * (None, or 3 float64 values each) and qdot as for ImageServo; mode, frames; pose(out) -> bool. */
typedef struct {
    PyObject_HEAD
    nav_polygon_servo servo;
    int ready;
} PolygonServo;

/* n ints from a sequence into out (at most max); -1 with an error naming it. */
static int read_ints(PyObject *obj, int *out, Py_ssize_t n, const char *what)
{
    PyObject *seq = PySequence_Fast(obj, what);
    if (seq == NULL) return -1;
    int ok = PySequence_Fast_GET_SIZE(seq) == n;
    for (Py_ssize_t i = 0; ok && i < n; ++i) {
        long v = PyLong_AsLong(PySequence_Fast_GET_ITEM(seq, i));
        ok = !(v == -1 && PyErr_Occurred()) && v >= INT_MIN && v <= INT_MAX;
        out[i] = (int)v;
    }
    Py_DECREF(seq);
    if (!ok && !PyErr_Occurred()) PyErr_Format(PyExc_ValueError, "%s: expected %zd whole numbers", what, n);
    return ok ? 0 : -1;
}

static int polygon_init(PyObject *self, PyObject *args, PyObject *kw)
{
    (void)kw;
    PolygonServo *s = (PolygonServo *)self;
    PyObject *servos, *levels;
    int goal_edge, level[NAV_POLYGON_MAX_EDGES];
    Py_buffer thresholds;
    static nav_servo edges[NAV_POLYGON_MAX_EDGES];    /* not on the stack: a copy, under the GIL */
    s->ready = 0;
    if (!PyArg_ParseTuple(args, "OiOy*:PolygonServo", &servos, &goal_edge, &levels, &thresholds)) return -1;
    PyObject *seq = PySequence_Fast(servos, "servos: expected a sequence of ImageServos");
    int ok = seq != NULL;
    Py_ssize_t n = ok ? PySequence_Fast_GET_SIZE(seq) : 0;
    if (ok && !(n >= 1 && n <= NAV_POLYGON_MAX_EDGES)) {
        PyErr_Format(PyExc_ValueError, "servos: expected 1 to %d edge servos, got %zd", NAV_POLYGON_MAX_EDGES, n);
        ok = 0;
    }
    for (Py_ssize_t i = 0; ok && i < n; ++i) {
        PyObject *e = PySequence_Fast_GET_ITEM(seq, i);
        ok = PyObject_TypeCheck(e, &ImageServoType) && ((ImageServo *)e)->ready;
        if (!ok) PyErr_SetString(PyExc_TypeError, "servos: expected initialised ImageServos");
        else edges[i] = ((ImageServo *)e)->servo;
    }
    if (ok && thresholds.len != n * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "thresholds: expected %zd float64 values", n);
        ok = 0;
    }
    ok = ok && read_ints(levels, level, n, "level") == 0;
    if (ok && nav_polygon_servo_setup(&s->servo, (int)n, edges, goal_edge, level, thresholds.buf) != 0) {
        PyErr_SetString(PyExc_ValueError, "goal_edge: not an edge index");
        ok = 0;
    }
    Py_XDECREF(seq);
    PyBuffer_Release(&thresholds);
    s->ready = ok;
    return ok ? 0 : -1;
}

static PyObject *polygon_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    PolygonServo *s = (PolygonServo *)self;
    double z[NAV_POLYGON_MAX_EDGES][3], qdot[3], u[3], t;
    const double *frames[NAV_POLYGON_MAX_EDGES];
    if (nargs != 4) { PyErr_SetString(PyExc_TypeError, "step: expected (z, t, qdot, u)"); return NULL; }
    if (!s->ready) { PyErr_SetString(PyExc_RuntimeError, "PolygonServo: not initialised"); return NULL; }
    PyObject *seq = PySequence_Fast(args[0], "z: expected a sequence, one entry per edge");
    if (seq == NULL) return NULL;
    int n = s->servo.n, ok = PySequence_Fast_GET_SIZE(seq) == n;
    if (!ok) PyErr_Format(PyExc_ValueError, "z: expected %d entries (one per edge, None if not detected)", n);
    for (int i = 0; ok && i < n; ++i) {
        int has = read_three(PySequence_Fast_GET_ITEM(seq, i), z[i], 0, "z[i]");
        ok = has >= 0;
        frames[i] = has == 1 ? z[i] : NULL;
    }
    Py_DECREF(seq);
    if (!ok) return NULL;
    t = PyFloat_AsDouble(args[1]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    int has_qdot = read_three(args[2], qdot, 0, "qdot");
    if (has_qdot < 0 || read_three(args[3], u, 1, "u") < 0) return NULL;
    int status = nav_polygon_servo_step(&s->servo, frames, t, has_qdot ? qdot : NULL, u);
    if (status >= 0) {                    /* u is read again only now: nothing ran between */
        Py_buffer out;
        if (get_buffer(args[3], &out, 1, "u") < 0) return NULL;
        if (out.len == 3 * (Py_ssize_t)sizeof(double)) memcpy(out.buf, u, sizeof u);
        PyBuffer_Release(&out);
    }
    return PyLong_FromLong(status);
}

static PyObject *polygon_reset(PyObject *self, PyObject *unused)
{
    (void)unused;
    PolygonServo *s = (PolygonServo *)self;
    if (s->ready) nav_polygon_servo_reset(&s->servo);
    Py_RETURN_NONE;
}

static PyObject *polygon_pose(PyObject *self, PyObject *out)
{
    PolygonServo *s = (PolygonServo *)self;
    return copy_out(s->ready ? nav_polygon_servo_pose(&s->servo) : NULL, 3, out);
}

static PyObject *polygon_covariance(PyObject *self, PyObject *out)
{
    PolygonServo *s = (PolygonServo *)self;
    return copy_out(s->ready ? nav_servo_covariance(&s->servo.edge[s->servo.mode]) : NULL, 9, out);
}

/* copy() -> PolygonServo: an independent servo in the same state (nav_polygon_servo is plain data). */
static PyObject *polygon_copy(PyObject *self, PyObject *unused)
{
    (void)unused;
    PolygonServo *copy = PyObject_New(PolygonServo, Py_TYPE(self));
    if (copy == NULL) return NULL;
    copy->servo = ((PolygonServo *)self)->servo;
    copy->ready = ((PolygonServo *)self)->ready;
    return (PyObject *)copy;
}

static PyObject *polygon_mode(PyObject *self, void *closure)
{
    (void)closure;
    return PyLong_FromLong(nav_polygon_servo_mode(&((PolygonServo *)self)->servo));
}

static PyObject *polygon_frames(PyObject *self, void *closure)
{
    (void)closure;
    return PyLong_FromLong(((PolygonServo *)self)->servo.edge[0].frames);
}

static PyMethodDef polygon_methods[] = {
    {"step", (PyCFunction)(void (*)(void))polygon_step, METH_FASTCALL,
     "step(z, t, qdot, u) -> status: one frame (z: one entry per edge, None or 3 float64 values); the command into u"},
    {"reset", polygon_reset, METH_NOARGS, "reset(): start over"},
    {"pose", polygon_pose, METH_O, "pose(out) -> bool: the acting edge's pose estimate into out, if there is one"},
    {"covariance", polygon_covariance, METH_O, "covariance(out) -> bool: the acting edge's filter covariance (9)"},
    {"copy", polygon_copy, METH_NOARGS, "copy() -> PolygonServo: an independent servo in the same state"},
    {"__copy__", polygon_copy, METH_NOARGS, "the same as copy()"},
    {NULL, NULL, 0, NULL}
};

/* A count of every edge's servo, summed. */
static PyObject *edge_sum(PyObject *self, int (*count)(const nav_servo *))
{
    const nav_polygon_servo *s = &((PolygonServo *)self)->servo;
    long sum = 0;
    for (int i = 0; i < s->n; ++i) sum += count(&s->edge[i]);
    return PyLong_FromLong(sum);
}

static PyObject *polygon_boosts(PyObject *self, void *closure)
{
    (void)closure;
    return edge_sum(self, nav_servo_boosts);
}

static PyObject *polygon_halvings(PyObject *self, void *closure)
{
    (void)closure;
    return edge_sum(self, nav_servo_halvings);
}

static PyObject *polygon_law_mode(PyObject *self, void *closure)
{
    (void)closure;
    const nav_polygon_servo *s = &((PolygonServo *)self)->servo;
    return PyLong_FromLong(nav_servo_law_mode(&s->edge[nav_polygon_servo_mode(s)]));
}

static PyGetSetDef polygon_getset[] = {
    {"mode", polygon_mode, NULL, "the edge acting", NULL},
    {"frames", polygon_frames, NULL, "frames stepped since the last reset", NULL},
    {"boosts", polygon_boosts, NULL, "how often the watch stiffened an edge's law since the reset", NULL},
    {"law_mode", polygon_law_mode, NULL, "the acting edge's unicycle nf mode for the next frame (UNICYCLE_MODES)",
     NULL},
    {"halvings", polygon_halvings, NULL, "how many halvings of an edge's sampled first-order command stand", NULL},
    {NULL, NULL, NULL, NULL, NULL}
};

static PyTypeObject PolygonServoType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "navservo._ext.PolygonServo",
    .tp_basicsize = sizeof(PolygonServo),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "PolygonServo(servos, goal_edge, level, thresholds): the C polygon servo (servo.h)",
    .tp_methods = polygon_methods,
    .tp_getset = polygon_getset,
    .tp_init = polygon_init,
    .tp_new = PyType_GenericNew,
};

/* polygon_choose(margins, level, thresholds, active) -> list: nav_polygon_choose on each row of
 * margins (N x n float64, C order) with the edges' levels (n ints) and thresholds (n float64). */
static PyObject *py_polygon_choose(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *levels, *out = NULL;
    Py_buffer margins, thresholds;
    int active;
    if (!PyArg_ParseTuple(args, "y*Oy*i:polygon_choose", &margins, &levels, &thresholds, &active)) return NULL;
    Py_ssize_t n = thresholds.len / (Py_ssize_t)sizeof(double), rows = n > 0 ? margins.len / (n * sizeof(double)) : 0;
    int *level = n > 0 ? PyMem_Malloc(n * sizeof(int)) : NULL;
    if (n == 0 || rows * n * (Py_ssize_t)sizeof(double) != margins.len || !(active >= -1 && active < n))
        PyErr_SetString(PyExc_ValueError, "polygon_choose: margins must hold rows of n values, active -1 or an edge");
    else if (level == NULL) PyErr_NoMemory();
    else if (read_ints(levels, level, n, "level") == 0 && (out = PyList_New(rows)) != NULL) {
        const double *M = margins.buf;
        for (Py_ssize_t r = 0; r < rows; ++r)
            PyList_SET_ITEM(out, r, PyLong_FromLong(nav_polygon_choose((int)n, level, thresholds.buf, M + r * n,
                                                                       active)));
    }
    PyMem_Free(level);
    PyBuffer_Release(&margins);
    PyBuffer_Release(&thresholds);
    return out;
}

/* polygon_graph(n, goal_edge) -> (parent, level, order): nav_polygon_graph as three lists. */
static PyObject *py_polygon_graph(PyObject *self, PyObject *args)
{
    (void)self;
    int n, goal_edge;
    if (!PyArg_ParseTuple(args, "ii:polygon_graph", &n, &goal_edge)) return NULL;
    if (!(n >= 1 && n <= 1 << 20)) { PyErr_SetString(PyExc_ValueError, "n: expected 1 to 2^20 edges"); return NULL; }
    int *a = PyMem_Malloc(3 * (size_t)n * sizeof(int));
    if (a == NULL) return PyErr_NoMemory();
    PyObject *out = NULL;
    if (nav_polygon_graph(n, goal_edge, a, a + n, a + 2 * n) != 0) {
        PyErr_SetString(PyExc_ValueError, "goal_edge: not an edge index");
    } else if ((out = PyTuple_New(3)) != NULL) {
        for (int k = 0; k < 3; ++k) {
            PyObject *list = PyList_New(n);
            for (int i = 0; list && i < n; ++i) PyList_SET_ITEM(list, i, PyLong_FromLong(a[k * n + i]));
            if (list == NULL) { Py_CLEAR(out); break; }
            PyTuple_SET_ITEM(out, k, list);
        }
    }
    PyMem_Free(a);
    return out;
}

/* polygon_thresholds(parent, margin, prepared, thresholds): nav_polygon_thresholds into thresholds (n
 * float64); returns -1, or the edge whose prepared margin is not > 0. */
static PyObject *py_polygon_thresholds(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *parents;
    double margin;
    Py_buffer prepared, thresholds;
    if (!PyArg_ParseTuple(args, "Ody*w*:polygon_thresholds", &parents, &margin, &prepared, &thresholds)) return NULL;
    Py_ssize_t n = prepared.len / (Py_ssize_t)sizeof(double);
    int *parent = n > 0 ? PyMem_Malloc(n * sizeof(int)) : NULL, bad = -1, err = 0;
    PyObject *out = NULL;
    if (n == 0 || thresholds.len != prepared.len)
        PyErr_SetString(PyExc_ValueError, "polygon_thresholds: prepared and thresholds must hold n float64 values");
    else if (parent == NULL) PyErr_NoMemory();
    else if (read_ints(parents, parent, n, "parent") == 0) {
        err = nav_polygon_thresholds((int)n, parent, margin, prepared.buf, thresholds.buf, &bad);
        if (err == NAV_POLYGON_E_MARGIN) PyErr_SetString(PyExc_ValueError, "margin: must lie in (0, 1)");
        else out = PyLong_FromLong(err ? bad : -1);
    }
    PyMem_Free(parent);
    PyBuffer_Release(&prepared);
    PyBuffer_Release(&thresholds);
    return out;
}

/* ---- the module ----------------------------------------------------------------------- */

/* far_inertia(J, scale): nav_far_inertia of a row-major 3x3 L = dz/dq at the goal (9 float64). */
static PyObject *py_far_inertia(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer J;
    double scale;
    if (!PyArg_ParseTuple(args, "y*d:far_inertia", &J, &scale)) return NULL;
    int ok = J.len == 9 * (Py_ssize_t)sizeof(double) && scale > 0 && isfinite(scale);
    double far = ok ? nav_far_inertia(J.buf, scale) : 0;
    PyBuffer_Release(&J);
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "far_inertia: J must be 9 float64 values and scale positive");
        return NULL;
    }
    return PyFloat_FromDouble(far);
}

/* inertia_rule(J, scale): nav_inertia_rule of a row-major 3x3 L = dz/dq at the goal (9 float64). */
static PyObject *py_inertia_rule(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer J;
    double scale;
    if (!PyArg_ParseTuple(args, "y*d:inertia_rule", &J, &scale)) return NULL;
    int ok = J.len == 9 * (Py_ssize_t)sizeof(double) && scale > 0 && isfinite(scale);
    double m = ok ? nav_inertia_rule(J.buf, scale) : 0;
    PyBuffer_Release(&J);
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "inertia_rule: J must be 9 float64 values and scale positive");
        return NULL;
    }
    return PyFloat_FromDouble(m);
}

/* gain_rule(J, ystar, slope, k, metric, inertia, scale) -> (gain, rates): nav_gain_rule, rates at gain 1. */
static PyObject *py_gain_rule(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer J, ystar, slope;
    double k, inertia, scale, rates[3];
    int metric;
    if (!PyArg_ParseTuple(args, "y*y*y*didd:gain_rule", &J, &ystar, &slope, &k, &metric, &inertia, &scale))
        return NULL;
    int ok = J.len == 9 * (Py_ssize_t)sizeof(double) && ystar.len == 3 * (Py_ssize_t)sizeof(double)
             && slope.len == 3 * (Py_ssize_t)sizeof(double) && metric >= 0 && metric < NAV_N_METRIC
             && scale > 0 && isfinite(scale) && k > NAV_K_MIN;
    double gain = ok ? nav_gain_rule(J.buf, ystar.buf, slope.buf, k, metric, inertia, scale, rates) : 0;
    PyBuffer_Release(&J);
    PyBuffer_Release(&ystar);
    PyBuffer_Release(&slope);
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "gain_rule: J must be 9 float64 values, ystar and slope 3, a compiled "
                                          "metric, k > 7/2 and scale positive");
        return NULL;
    }
    return Py_BuildValue("d(ddd)", gain, rates[0], rates[1], rates[2]);
}

/* damping_weights(ystar, slope, k) -> (rho1, rho2, rho3): nav_damping_weights. */
static PyObject *py_damping_weights(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer ystar, slope;
    double k, rho[3];
    if (!PyArg_ParseTuple(args, "y*y*d:damping_weights", &ystar, &slope, &k)) return NULL;
    int ok = ystar.len == 3 * (Py_ssize_t)sizeof(double) && slope.len == 3 * (Py_ssize_t)sizeof(double)
             && k > NAV_K_MIN;
    if (ok) nav_damping_weights(ystar.buf, slope.buf, k, rho);
    PyBuffer_Release(&ystar);
    PyBuffer_Release(&slope);
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "damping_weights: ystar and slope must be 3 float64 values, k > 7/2");
        return NULL;
    }
    return Py_BuildValue("(ddd)", rho[0], rho[1], rho[2]);
}

/* sampled_gain(gain, fastest, rate): nav_sampled_gain. */
static PyObject *py_sampled_gain(PyObject *self, PyObject *args)
{
    (void)self;
    double gain, fastest, rate;
    if (!PyArg_ParseTuple(args, "ddd:sampled_gain", &gain, &fastest, &rate)) return NULL;
    return PyFloat_FromDouble(nav_sampled_gain(gain, fastest, rate));
}

static PyMethodDef methods[] = {
    {"far_inertia", py_far_inertia, METH_VARARGS, "far_inertia(J, scale): the image law's inertia toward dV"},
    {"polygon_choose", py_polygon_choose, METH_VARARGS,
     "polygon_choose(margins, level, thresholds, active) -> list: the supervisor's rule on each row (polygon.c)"},
    {"polygon_graph", py_polygon_graph, METH_VARARGS,
     "polygon_graph(n, goal_edge) -> (parent, level, order): the palette's prepares graph (polygon.c)"},
    {"polygon_thresholds", py_polygon_thresholds, METH_VARARGS,
     "polygon_thresholds(parent, margin, prepared, thresholds) -> bad edge or -1: the domains (polygon.c)"},
    {"inertia_rule", py_inertia_rule, METH_VARARGS, "inertia_rule(J, scale): the image metric's inertia rule"},
    {"gain_rule", py_gain_rule, METH_VARARGS,
     "gain_rule(J, ystar, slope, k, metric, inertia, scale) -> (gain, rates): the gain rule and the local rates"},
    {"sampled_gain", py_sampled_gain, METH_VARARGS, "sampled_gain(gain, fastest, rate): a held first-order gain"},
    {"damping_weights", py_damping_weights, METH_VARARGS,
     "damping_weights(ystar, slope, k) -> rho: the second-order image law's damping of each image velocity"},
    {"simulate", (PyCFunction)(void (*)(void))py_simulate, METH_FASTCALL,
     "simulate(function, x0, geometry, goal, goal_q, options, t, x, phi, one_minus_phi, u, results) -> samples"},
    {"simulate_batch", (PyCFunction)(void (*)(void))py_simulate_batch, METH_FASTCALL,
     "simulate_batch(function, x0, geometry, goal, goal_q, options, results)"},
    {"pose_from_image", (PyCFunction)(void (*)(void))py_pose_from_image, METH_FASTCALL,
     "pose_from_image(z, geometry, q): the backward-stable c^-1 of every row of z into q"},
    {"camera_loop", (PyCFunction)(void (*)(void))py_camera_loop, METH_FASTCALL,
     "camera_loop(function, x0, truth, model, goal, zstar, qstar, goal_q, options, results, t, x, u) -> samples"},
    {"se3_camera_loop", (PyCFunction)(void (*)(void))py_se3_camera_loop, METH_FASTCALL,
     "se3_camera_loop(options, limits, x0, truth, model, goal_q, model_goal, goal_input, taught, results)"},
    {"se3_command", (PyCFunction)(void (*)(void))py_se3_command, METH_FASTCALL,
     "se3_command(options, truth, model, goal_q, model_goal, goal_input, taught, zeta, H, u) -> bool"},
    {"se3_reads", (PyCFunction)(void (*)(void))py_se3_reads, METH_FASTCALL,
     "se3_reads(truth, model, zeta): images as a model with another focal length reads them, in place"},
    {"se3_filter_predict", py_se3_filter_predict, METH_VARARGS,
     "se3_filter_predict(state, u, dt, motion_error, memory): the pose filter moved along a held twist"},
    {"se3_filter_update", py_se3_filter_update, METH_VARARGS,
     "se3_filter_update(state, target, zeta, noise) -> bool: the pose filter corrected by a frame"},
    {NULL, NULL, 0, NULL}
};

#ifdef NAVSERVO_LIBMVEC
#define BUILT_WITH_LIBMVEC 1
#else
#define BUILT_WITH_LIBMVEC 0
#endif

#define NAV_MAX_FUNCTIONS 64
static PyMethodDef function_defs[2 * NAV_MAX_FUNCTIONS];
static char rowwise_names[NAV_MAX_FUNCTIONS][80];

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ext",
    "Compiled navservo functions (generated/ and runtime/c/; see navservo.derive).", -1, methods,
    NULL, NULL, NULL, NULL,
};

/* Each generated function as a callable fn(rows, shared inputs..., outputs...) running its batch
 * kernel, and as fn_rowwise(...) calling the scalar function on each row. */
static int add_functions(PyObject *m)
{
    if (NAV_N_FUNCTIONS > NAV_MAX_FUNCTIONS) {
        PyErr_SetString(PyExc_ImportError, "_ext: more generated functions than NAV_MAX_FUNCTIONS");
        return -1;
    }
    for (int i = 0; i < 2 * NAV_N_FUNCTIONS; ++i) {
        int k = i % NAV_N_FUNCTIONS, rowwise = i >= NAV_N_FUNCTIONS;
        const char *name = NAV_FUNCTIONS[k].name;
        if (rowwise) {
            snprintf(rowwise_names[k], sizeof rowwise_names[k], "%s_rowwise", name);
            name = rowwise_names[k];
        }
        function_defs[i] = (PyMethodDef){name, (PyCFunction)(void (*)(void))call_function, METH_FASTCALL,
                                         rowwise ? "the scalar function on each row (the batch kernel's reference)"
                                                 : NAV_FUNCTIONS[k].doc};
        PyObject *index = PyLong_FromLong(rowwise ? -1 - k : k);
        PyObject *f = index ? PyCFunction_NewEx(&function_defs[i], index, NULL) : NULL;
        Py_XDECREF(index);
        if (f == NULL || PyModule_AddObject(m, name, f) < 0) { Py_XDECREF(f); return -1; }
    }
    PyObject *navfns = PyTuple_New(NAV_N_NAVFNS);
    for (int i = 0; navfns && i < NAV_N_NAVFNS; ++i) {
        PyObject *entry = Py_BuildValue("(ssds)", NAV_NAVFNS[i].name, NAV_NAVFNS[i].blowup, NAV_NAVFNS[i].k,
                                        NAV_NAVFNS[i].image_name);
        if (entry == NULL) { Py_CLEAR(navfns); break; }
        PyTuple_SET_ITEM(navfns, i, entry);
    }
    if (navfns == NULL || PyModule_AddObject(m, "NAVIGATION_FUNCTIONS", navfns) < 0) { Py_XDECREF(navfns); return -1; }
    return 0;
}

PyMODINIT_FUNC PyInit__ext(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    PyObject *numpy = PyImport_ImportModule("numpy");
    if (numpy == NULL) { Py_DECREF(m); return NULL; }
    numpy_empty = PyObject_GetAttrString(numpy, "empty");
    numpy_ndarray = (PyTypeObject *)PyObject_GetAttrString(numpy, "ndarray");
    Py_DECREF(numpy);
    three = PyLong_FromLong(3);
    PyObject *cap = PyFloat_FromDouble(NAV_IMAGE_CAP), *rule = PyFloat_FromDouble(NAV_INERTIA_RULE);
    if (numpy_empty == NULL || numpy_ndarray == NULL || three == NULL || cap == NULL || rule == NULL
        || PyType_Ready(&EvaluatorType) < 0
        || PyModule_AddObjectRef(m, "Evaluator", (PyObject *)&EvaluatorType) < 0
        || PyType_Ready(&ImageServoType) < 0
        || PyModule_AddObjectRef(m, "ImageServo", (PyObject *)&ImageServoType) < 0 || add_functions(m) < 0
        || PyModule_AddStringConstant(m, "VERSION", NAVSERVO_VERSION) < 0      /* the library's, servo.h */
        || add_owned(m, "OPTIONS", option_members()) < 0                       /* every options struct's members */
        || PyType_Ready(&SE3ServoType) < 0
        || PyModule_AddObjectRef(m, "SE3Servo", (PyObject *)&SE3ServoType) < 0
        || PyType_Ready(&PolygonServoType) < 0
        || PyModule_AddObjectRef(m, "PolygonServo", (PyObject *)&PolygonServoType) < 0
        || PyModule_AddIntConstant(m, "SERVO_MAX_DELAY", NAV_SERVO_MAX_DELAY) < 0
        || PyModule_AddIntConstant(m, "POLYGON_MAX_EDGES", NAV_POLYGON_MAX_EDGES) < 0
        || PyModule_AddIntConstant(m, "MAX_SUBSTEPS", NAV_MAX_SUBSTEPS) < 0
        || PyModule_AddObjectRef(m, "IMAGE_CAP", cap) < 0
        || PyModule_AddObjectRef(m, "INERTIA_RULE", rule) < 0
        || PyModule_AddIntConstant(m, "LIBMVEC", BUILT_WITH_LIBMVEC) < 0      /* batch kernels on libmvec: not bit-identical */
        || PyModule_AddStringConstant(m, "SIGNATURES", NAV_SIGNATURES) < 0     /* every function's inputs and outputs, JSON */
        || PyModule_AddStringConstant(m, "ENUMS", NAV_ENUMS_JSON) < 0) {      /* the enumerations compiled in, JSON */
        Py_XDECREF(cap);
        Py_XDECREF(rule);
        Py_DECREF(m);
        return NULL;
    }
    Py_DECREF(cap);
    Py_DECREF(rule);
    return m;
}

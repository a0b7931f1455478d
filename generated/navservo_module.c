/* The CPython extension navservo._ext: batch wrappers around the CasADi-generated
 * functions of navservo_generated.h.
 *
 * Rendered by navservo.derive from derive/templates/module.c.j2; do not edit.
 * Regenerate with `navservo generate`.
 *
 * Every wrapper takes its inputs and then its outputs as C-contiguous float64 buffers.
 * The first input holds one row per state (n rows); the other inputs are shared by all
 * rows; every output holds n rows.  The loop runs without the GIL, with its work arrays
 * on the stack, so several threads may call a wrapper at once.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include "navservo_generated.h"

static int get_buffer(PyObject *obj, Py_buffer *view, int writable, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a C-contiguous%s float64 array",
                     what, writable ? " writable" : "");
        return -1;
    }
    if (view->itemsize != sizeof(double) || view->format == NULL || strcmp(view->format, "d") != 0) {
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

/* navservo_sense(q[3], geometry[11]) -> (z[3], v[1], depth[3], visible[1]) */
static PyObject *py_navservo_sense(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "z", "v", "depth", "visible"
    };
    static const Py_ssize_t sizes[6] = {
        3, 11, 3, 1, 3, 1
    };
    Py_buffer views[6];
    int held = 0;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "navservo_sense: expected 2 inputs and 4 outputs");
        return NULL;
    }
    for (; held < 6; ++held) {
        if (get_buffer(args[held], &views[held], held >= 2, names[held]) < 0) {
            release_all(views, held);
            return NULL;
        }
    }
    Py_ssize_t total = views[0].len / (Py_ssize_t)sizeof(double);
    if (total % sizes[0] != 0) {
        release_all(views, held);
        return PyErr_Format(PyExc_ValueError, "%s: length %zd is not a multiple of %zd", names[0], total, sizes[0]);
    }
    Py_ssize_t n = total / sizes[0];
    for (int i = 1; i < held; ++i) {
        Py_ssize_t want = i < 2 ? sizes[i] : n * sizes[i];
        if (views[i].len / (Py_ssize_t)sizeof(double) != want) {
            release_all(views, held);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                                names[i], want, views[i].len / (Py_ssize_t)sizeof(double));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[2] = {0};
    casadi_real *res[4] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[16 + 1];
    arg[1] = (const double *)views[1].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[2].buf + row * 3;
        res[1] = (double *)views[3].buf + row * 1;
        res[2] = (double *)views[4].buf + row * 3;
        res[3] = (double *)views[5].buf + row * 1;
        navservo_sense(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_pose_from_image(z[3], geometry[11]) -> (q[3]) */
static PyObject *py_navservo_pose_from_image(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[3] = {
        "z", "geometry", "q"
    };
    static const Py_ssize_t sizes[3] = {
        3, 11, 3
    };
    Py_buffer views[3];
    int held = 0;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "navservo_pose_from_image: expected 2 inputs and 1 outputs");
        return NULL;
    }
    for (; held < 3; ++held) {
        if (get_buffer(args[held], &views[held], held >= 2, names[held]) < 0) {
            release_all(views, held);
            return NULL;
        }
    }
    Py_ssize_t total = views[0].len / (Py_ssize_t)sizeof(double);
    if (total % sizes[0] != 0) {
        release_all(views, held);
        return PyErr_Format(PyExc_ValueError, "%s: length %zd is not a multiple of %zd", names[0], total, sizes[0]);
    }
    Py_ssize_t n = total / sizes[0];
    for (int i = 1; i < held; ++i) {
        Py_ssize_t want = i < 2 ? sizes[i] : n * sizes[i];
        if (views[i].len / (Py_ssize_t)sizeof(double) != want) {
            release_all(views, held);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                                names[i], want, views[i].len / (Py_ssize_t)sizeof(double));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[2] = {0};
    casadi_real *res[1] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[27 + 1];
    arg[1] = (const double *)views[1].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[2].buf + row * 3;
        navservo_pose_from_image(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_blowup_rational(z[3], geometry[11]) -> (y[3]) */
static PyObject *py_navservo_blowup_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[3] = {
        "z", "geometry", "y"
    };
    static const Py_ssize_t sizes[3] = {
        3, 11, 3
    };
    Py_buffer views[3];
    int held = 0;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "navservo_blowup_rational: expected 2 inputs and 1 outputs");
        return NULL;
    }
    for (; held < 3; ++held) {
        if (get_buffer(args[held], &views[held], held >= 2, names[held]) < 0) {
            release_all(views, held);
            return NULL;
        }
    }
    Py_ssize_t total = views[0].len / (Py_ssize_t)sizeof(double);
    if (total % sizes[0] != 0) {
        release_all(views, held);
        return PyErr_Format(PyExc_ValueError, "%s: length %zd is not a multiple of %zd", names[0], total, sizes[0]);
    }
    Py_ssize_t n = total / sizes[0];
    for (int i = 1; i < held; ++i) {
        Py_ssize_t want = i < 2 ? sizes[i] : n * sizes[i];
        if (views[i].len / (Py_ssize_t)sizeof(double) != want) {
            release_all(views, held);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                                names[i], want, views[i].len / (Py_ssize_t)sizeof(double));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[2] = {0};
    casadi_real *res[1] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[7 + 1];
    arg[1] = (const double *)views[1].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[2].buf + row * 3;
        navservo_blowup_rational(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_eval_rational(q[3], geometry[11], goal[4]) -> (phi[1], one_minus_phi[1], grad[3]) */
static PyObject *py_navservo_eval_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad"
    };
    static const Py_ssize_t sizes[6] = {
        3, 11, 4, 1, 1, 3
    };
    Py_buffer views[6];
    int held = 0;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "navservo_eval_rational: expected 3 inputs and 3 outputs");
        return NULL;
    }
    for (; held < 6; ++held) {
        if (get_buffer(args[held], &views[held], held >= 3, names[held]) < 0) {
            release_all(views, held);
            return NULL;
        }
    }
    Py_ssize_t total = views[0].len / (Py_ssize_t)sizeof(double);
    if (total % sizes[0] != 0) {
        release_all(views, held);
        return PyErr_Format(PyExc_ValueError, "%s: length %zd is not a multiple of %zd", names[0], total, sizes[0]);
    }
    Py_ssize_t n = total / sizes[0];
    for (int i = 1; i < held; ++i) {
        Py_ssize_t want = i < 3 ? sizes[i] : n * sizes[i];
        if (views[i].len / (Py_ssize_t)sizeof(double) != want) {
            release_all(views, held);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                                names[i], want, views[i].len / (Py_ssize_t)sizeof(double));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[3] = {0};
    casadi_real *res[3] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[86 + 1];
    arg[1] = (const double *)views[1].buf;
    arg[2] = (const double *)views[2].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[3].buf + row * 1;
        res[1] = (double *)views[4].buf + row * 1;
        res[2] = (double *)views[5].buf + row * 3;
        navservo_eval_rational(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_blowup_tan(z[3], geometry[11]) -> (y[3]) */
static PyObject *py_navservo_blowup_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[3] = {
        "z", "geometry", "y"
    };
    static const Py_ssize_t sizes[3] = {
        3, 11, 3
    };
    Py_buffer views[3];
    int held = 0;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "navservo_blowup_tan: expected 2 inputs and 1 outputs");
        return NULL;
    }
    for (; held < 3; ++held) {
        if (get_buffer(args[held], &views[held], held >= 2, names[held]) < 0) {
            release_all(views, held);
            return NULL;
        }
    }
    Py_ssize_t total = views[0].len / (Py_ssize_t)sizeof(double);
    if (total % sizes[0] != 0) {
        release_all(views, held);
        return PyErr_Format(PyExc_ValueError, "%s: length %zd is not a multiple of %zd", names[0], total, sizes[0]);
    }
    Py_ssize_t n = total / sizes[0];
    for (int i = 1; i < held; ++i) {
        Py_ssize_t want = i < 2 ? sizes[i] : n * sizes[i];
        if (views[i].len / (Py_ssize_t)sizeof(double) != want) {
            release_all(views, held);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                                names[i], want, views[i].len / (Py_ssize_t)sizeof(double));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[2] = {0};
    casadi_real *res[1] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[8 + 1];
    arg[1] = (const double *)views[1].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[2].buf + row * 3;
        navservo_blowup_tan(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_eval_tan(q[3], geometry[11], goal[4]) -> (phi[1], one_minus_phi[1], grad[3]) */
static PyObject *py_navservo_eval_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad"
    };
    static const Py_ssize_t sizes[6] = {
        3, 11, 4, 1, 1, 3
    };
    Py_buffer views[6];
    int held = 0;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "navservo_eval_tan: expected 3 inputs and 3 outputs");
        return NULL;
    }
    for (; held < 6; ++held) {
        if (get_buffer(args[held], &views[held], held >= 3, names[held]) < 0) {
            release_all(views, held);
            return NULL;
        }
    }
    Py_ssize_t total = views[0].len / (Py_ssize_t)sizeof(double);
    if (total % sizes[0] != 0) {
        release_all(views, held);
        return PyErr_Format(PyExc_ValueError, "%s: length %zd is not a multiple of %zd", names[0], total, sizes[0]);
    }
    Py_ssize_t n = total / sizes[0];
    for (int i = 1; i < held; ++i) {
        Py_ssize_t want = i < 3 ? sizes[i] : n * sizes[i];
        if (views[i].len / (Py_ssize_t)sizeof(double) != want) {
            release_all(views, held);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                                names[i], want, views[i].len / (Py_ssize_t)sizeof(double));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[3] = {0};
    casadi_real *res[3] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[68 + 1];
    arg[1] = (const double *)views[1].buf;
    arg[2] = (const double *)views[2].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[3].buf + row * 1;
        res[1] = (double *)views[4].buf + row * 1;
        res[2] = (double *)views[5].buf + row * 3;
        navservo_eval_tan(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"navservo_sense", (PyCFunction)(void (*)(void))py_navservo_sense, METH_FASTCALL,
     "navservo_sense(q, geometry, z, v, depth, visible): image z = c(psi(q)), facing v, feature depths and visibility (1 or 0), unmasked"},
    {"navservo_pose_from_image", (PyCFunction)(void (*)(void))py_navservo_pose_from_image, METH_FASTCALL,
     "navservo_pose_from_image(z, geometry, q): closed-form c^-1: the configuration q whose edge has image z; NaN outside I"},
    {"navservo_blowup_rational", (PyCFunction)(void (*)(void))py_navservo_blowup_rational, METH_FASTCALL,
     "navservo_blowup_rational(z, geometry, y): blow-up y = b(z), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside (-zE, zE)"},
    {"navservo_eval_rational", (PyCFunction)(void (*)(void))py_navservo_eval_rational, METH_FASTCALL,
     "navservo_eval_rational(q, geometry, goal, phi, one_minus_phi, grad): phi, 1 - phi and grad phi (stable forms), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside V"},
    {"navservo_blowup_tan", (PyCFunction)(void (*)(void))py_navservo_blowup_tan, METH_FASTCALL,
     "navservo_blowup_tan(z, geometry, y): blow-up y = b(z), beta = tan(pi z / (2 zE)); NaN outside (-zE, zE)"},
    {"navservo_eval_tan", (PyCFunction)(void (*)(void))py_navservo_eval_tan, METH_FASTCALL,
     "navservo_eval_tan(q, geometry, goal, phi, one_minus_phi, grad): phi, 1 - phi and grad phi (stable forms), beta = tan(pi z / (2 zE)); NaN outside V"},
    {NULL, NULL, 0, NULL}
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ext",
    "Compiled navservo functions (generated; see navservo.derive).", -1, methods,
};

PyMODINIT_FUNC PyInit__ext(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    /* Names, sizes and fields of every function's inputs and outputs, as JSON. */
    if (PyModule_AddStringConstant(m, "SIGNATURES", "{\"navservo_sense\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]}],\"outputs\":[{\"name\":\"z\",\"size\":3},{\"name\":\"v\",\"size\":1},{\"name\":\"depth\",\"size\":3},{\"name\":\"visible\",\"size\":1}]},\"navservo_pose_from_image\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]}],\"outputs\":[{\"name\":\"q\",\"size\":3}]},\"navservo_blowup_rational\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]}],\"outputs\":[{\"name\":\"y\",\"size\":3}]},\"navservo_eval_rational\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_blowup_tan\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]}],\"outputs\":[{\"name\":\"y\",\"size\":3}]},\"navservo_eval_tan\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]}}") < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}

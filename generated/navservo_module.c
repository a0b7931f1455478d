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

/* navservo_prepare(geometry[11]) -> (prepared[13]) */
static PyObject *py_navservo_prepare(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[2] = {
        "geometry", "prepared"
    };
    static const Py_ssize_t sizes[2] = {
        11, 13
    };
    Py_buffer views[2];
    int held = 0;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "navservo_prepare: expected 1 inputs and 1 outputs");
        return NULL;
    }
    for (; held < 2; ++held) {
        if (get_buffer(args[held], &views[held], held >= 1, names[held]) < 0) {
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
        Py_ssize_t want = i < 1 ? sizes[i] : n * sizes[i];
        if (views[i].len / (Py_ssize_t)sizeof(double) != want) {
            release_all(views, held);
            return PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                                names[i], want, views[i].len / (Py_ssize_t)sizeof(double));
        }
    }
    Py_BEGIN_ALLOW_THREADS
    const casadi_real *arg[1] = {0};
    casadi_real *res[1] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[2 + 1];
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 11;
        res[0] = (double *)views[1].buf + row * 13;
        navservo_prepare(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_sense(q[3], geometry[13]) -> (z[3], v[1], depth[3], visible[1]) */
static PyObject *py_navservo_sense(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "z", "v", "depth", "visible"
    };
    static const Py_ssize_t sizes[6] = {
        3, 13, 3, 1, 3, 1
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

/* navservo_interaction(q[3], geometry[13]) -> (z[3], L[9]) */
static PyObject *py_navservo_interaction(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[4] = {
        "q", "geometry", "z", "L"
    };
    static const Py_ssize_t sizes[4] = {
        3, 13, 3, 9
    };
    Py_buffer views[4];
    int held = 0;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "navservo_interaction: expected 2 inputs and 2 outputs");
        return NULL;
    }
    for (; held < 4; ++held) {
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
    casadi_real *res[2] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[36 + 1];
    arg[1] = (const double *)views[1].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[2].buf + row * 3;
        res[1] = (double *)views[3].buf + row * 9;
        navservo_interaction(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_pose_from_image(z[3], geometry[13]) -> (q[3]) */
static PyObject *py_navservo_pose_from_image(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[3] = {
        "z", "geometry", "q"
    };
    static const Py_ssize_t sizes[3] = {
        3, 13, 3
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
    casadi_real w[28 + 1];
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

/* navservo_blowup_rational(z[3], geometry[13]) -> (y[3]) */
static PyObject *py_navservo_blowup_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[3] = {
        "z", "geometry", "y"
    };
    static const Py_ssize_t sizes[3] = {
        3, 13, 3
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

/* navservo_eval_rational(q[3], geometry[13], goal[4]) -> (phi[1], one_minus_phi[1], grad[3]) */
static PyObject *py_navservo_eval_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad"
    };
    static const Py_ssize_t sizes[6] = {
        3, 13, 4, 1, 1, 3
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
    casadi_real w[46 + 1];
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

/* navservo_eval4_rational(q[3], geometry[13], goal[4]) -> (phi[1], one_minus_phi[1], grad[3]) */
static PyObject *py_navservo_eval4_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad"
    };
    static const Py_ssize_t sizes[6] = {
        3, 13, 4, 1, 1, 3
    };
    Py_buffer views[6];
    int held = 0;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "navservo_eval4_rational: expected 3 inputs and 3 outputs");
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
    casadi_real w[44 + 1];
    arg[1] = (const double *)views[1].buf;
    arg[2] = (const double *)views[2].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[3].buf + row * 1;
        res[1] = (double *)views[4].buf + row * 1;
        res[2] = (double *)views[5].buf + row * 3;
        navservo_eval4_rational(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_evalh_rational(q[3], geometry[13], goal[4]) -> (phi[1], one_minus_phi[1], grad[3], hess[9]) */
static PyObject *py_navservo_evalh_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[7] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad", "hess"
    };
    static const Py_ssize_t sizes[7] = {
        3, 13, 4, 1, 1, 3, 9
    };
    Py_buffer views[7];
    int held = 0;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "navservo_evalh_rational: expected 3 inputs and 4 outputs");
        return NULL;
    }
    for (; held < 7; ++held) {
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
    casadi_real *res[4] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[138 + 1];
    arg[1] = (const double *)views[1].buf;
    arg[2] = (const double *)views[2].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[3].buf + row * 1;
        res[1] = (double *)views[4].buf + row * 1;
        res[2] = (double *)views[5].buf + row * 3;
        res[3] = (double *)views[6].buf + row * 9;
        navservo_evalh_rational(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_blowup_tan(z[3], geometry[13]) -> (y[3]) */
static PyObject *py_navservo_blowup_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[3] = {
        "z", "geometry", "y"
    };
    static const Py_ssize_t sizes[3] = {
        3, 13, 3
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

/* navservo_eval_tan(q[3], geometry[13], goal[4]) -> (phi[1], one_minus_phi[1], grad[3]) */
static PyObject *py_navservo_eval_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad"
    };
    static const Py_ssize_t sizes[6] = {
        3, 13, 4, 1, 1, 3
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
    casadi_real w[43 + 1];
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

/* navservo_eval4_tan(q[3], geometry[13], goal[4]) -> (phi[1], one_minus_phi[1], grad[3]) */
static PyObject *py_navservo_eval4_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad"
    };
    static const Py_ssize_t sizes[6] = {
        3, 13, 4, 1, 1, 3
    };
    Py_buffer views[6];
    int held = 0;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "navservo_eval4_tan: expected 3 inputs and 3 outputs");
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
    casadi_real w[41 + 1];
    arg[1] = (const double *)views[1].buf;
    arg[2] = (const double *)views[2].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[3].buf + row * 1;
        res[1] = (double *)views[4].buf + row * 1;
        res[2] = (double *)views[5].buf + row * 3;
        navservo_eval4_tan(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* navservo_evalh_tan(q[3], geometry[13], goal[4]) -> (phi[1], one_minus_phi[1], grad[3], hess[9]) */
static PyObject *py_navservo_evalh_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[7] = {
        "q", "geometry", "goal", "phi", "one_minus_phi", "grad", "hess"
    };
    static const Py_ssize_t sizes[7] = {
        3, 13, 4, 1, 1, 3, 9
    };
    Py_buffer views[7];
    int held = 0;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "navservo_evalh_tan: expected 3 inputs and 4 outputs");
        return NULL;
    }
    for (; held < 7; ++held) {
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
    casadi_real *res[4] = {0};
    casadi_int iw[0 + 1];
    casadi_real w[128 + 1];
    arg[1] = (const double *)views[1].buf;
    arg[2] = (const double *)views[2].buf;
    for (Py_ssize_t row = 0; row < n; ++row) {
        arg[0] = (const double *)views[0].buf + row * 3;
        res[0] = (double *)views[3].buf + row * 1;
        res[1] = (double *)views[4].buf + row * 1;
        res[2] = (double *)views[5].buf + row * 3;
        res[3] = (double *)views[6].buf + row * 9;
        navservo_evalh_tan(arg, res, iw, w, 0);
    }
    Py_END_ALLOW_THREADS
    release_all(views, held);
    Py_RETURN_NONE;
}

/* The closed-loop simulator: the whole trajectory runs here, calling a generated
 * navigation function directly (no Python per step).
 *
 * Continuous control: Dormand-Prince 5(4) with error control, and for the second-order
 * barrier flow near dV, where its damping is stiff, the L-stable Rosenbrock method ROS2.
 * A step is accepted only
 * if every stage lies in V (the generated function is NaN outside V), phi does not
 * increase (first order; judged with 1 - phi where phi is near 1) or the energy
 * phi + |qdot|^2 / 2 does not increase (second order).  So every accepted state is in V.
 * Sampled control: a zero-order hold of period `hold`; the motion between samples is
 * integrated exactly and checked for visibility at `substeps` points of each period.
 */
#include <float.h>
#include <math.h>
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#include <string.h>

typedef int (*nav_eval_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

enum { SIM_CONVERGED = 0, SIM_TIME_LIMIT = 1, SIM_STEP_LIMIT = 2, SIM_LEFT_V = 3, SIM_STALLED = 4 };
#define OPT_ORDER 0
#define OPT_FLOW 1
#define OPT_GAIN 2
#define OPT_DAMPING 3
#define OPT_VMAX 4
#define OPT_HOLD 5
#define OPT_SUBSTEPS 6
#define OPT_TOL 7
#define OPT_T_MAX 8
#define OPT_MAX_STEPS 9
#define OPT_RTOL 10
#define OPT_ATOL 11
#define OPT_H0 12
#define SIM_N_OPTIONS 13
#define RES_REASON 0
#define RES_T 1
#define RES_ERROR 2
#define RES_STEPS 3
#define RES_REJECTED 4
#define RES_EVALS 5
#define RES_PHI 6
#define RES_ONE_MINUS_PHI 7
#define RES_MIN_ONE_MINUS_PHI 8
#define RES_X0 9
#define RES_X1 10
#define RES_X2 11
#define RES_X3 12
#define RES_X4 13
#define RES_X5 14
#define SIM_N_RESULTS 15

typedef struct {
    nav_eval_fn eval, evalh;
    const double *geometry, *goal, *opt;
    long evals;
    double w[138 + 1];
    casadi_int iw[0 + 1];
} sim_ctx;

/* phi, 1 - phi and grad phi at q; returns 0 outside V. */
static int nav_at(sim_ctx *c, const double *q, double *phi, double *omp, double *grad)
{
    const casadi_real *arg[3] = {q, c->geometry, c->goal};
    casadi_real *res[3] = {phi, omp, grad};
    c->eval(arg, res, c->iw, c->w, 0);
    c->evals++;
    return !isnan(*phi);
}

/* phi, 1 - phi, grad phi and its Hessian (row-major) at q; returns 0 outside V. */
static int nav_hess_at(sim_ctx *c, const double *q, double *phi, double *omp, double *grad, double *hess)
{
    const casadi_real *arg[3] = {q, c->geometry, c->goal};
    casadi_real *res[4] = {phi, omp, grad, hess};
    c->evalh(arg, res, c->iw, c->w, 0);
    c->evals++;
    return !isnan(*phi);
}

/* The commanded velocity (first order) or torque (second order) at state x = (q, qdot). */
static int control(sim_ctx *c, const double *x, double *u, double *phi, double *omp)
{
    const double *o = c->opt;
    double g[3];
    if (!nav_at(c, x, phi, omp, g)) return 0;
    double scale = o[OPT_GAIN];
    if (o[OPT_ORDER] < 1.5 && o[OPT_FLOW] > 0.5) scale /= *omp;      /* barrier flow: -grad phi / (1 - phi) */
    for (int i = 0; i < 3; ++i) u[i] = -scale * g[i];
    if (o[OPT_ORDER] > 1.5) {
        for (int i = 0; i < 3; ++i) u[i] -= o[OPT_DAMPING] * x[3 + i];
    } else if (o[OPT_VMAX] > 0) {
        double n = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        if (n > o[OPT_VMAX]) for (int i = 0; i < 3; ++i) u[i] *= o[OPT_VMAX] / n;
    }
    return 1;
}

/* dx/dt for the continuous plant; returns 0 if x is outside V.  The barrier flow of the
 * second-order plant rescales the whole vector field by 1 / (1 - phi): same orbits in
 * (q, qdot), so the same energy decrease, on a clock that does not crawl near dV. */
static int rhs(sim_ctx *c, const double *x, double *dx, double *phi, double *omp)
{
    double u[3];
    if (!control(c, x, u, phi, omp)) return 0;
    if (c->opt[OPT_ORDER] > 1.5) {
        double s = c->opt[OPT_FLOW] > 0.5 ? 1.0 / *omp : 1.0;
        for (int i = 0; i < 3; ++i) { dx[i] = s * x[3 + i]; dx[3 + i] = s * u[i]; }
    } else {
        for (int i = 0; i < 3; ++i) dx[i] = u[i];
    }
    return 1;
}

typedef struct {
    double *t, *x, *phi, *omp, *u;
    long cap, count, stride, seen;
} sim_record;

static void record(sim_ctx *c, sim_record *r, double t, const double *x, double phi, double omp, int force)
{
    if (r->cap < 2) return;
    if (force && r->count > 0 && r->t[r->count - 1] == t) return;
    if (!force && (r->seen++ % r->stride) != 0) return;
    if (r->count == r->cap) {              /* full: keep every other sample, halve the rate */
        for (long i = 1; i < r->cap / 2; ++i) {
            r->t[i] = r->t[2 * i];
            r->phi[i] = r->phi[2 * i];
            r->omp[i] = r->omp[2 * i];
            memcpy(r->x + 6 * i, r->x + 12 * i, 6 * sizeof(double));
            memcpy(r->u + 3 * i, r->u + 6 * i, 3 * sizeof(double));
        }
        r->count = r->cap / 2;
        r->stride *= 2;
    }
    long k = r->count++;
    double p, o;
    r->t[k] = t;
    r->phi[k] = phi;
    r->omp[k] = omp;
    memcpy(r->x + 6 * k, x, 6 * sizeof(double));
    control(c, x, r->u + 3 * k, &p, &o);
}

static double norm(const double *v, int n)
{
    double s = 0;
    for (int i = 0; i < n; ++i) s += v[i] * v[i];
    return sqrt(s);
}

/* |q - q*| with the angle difference taken modulo 2 pi: the pose, not its chart. */
static double pose_error(const double *x, const double *goal_q)
{
    double dth = remainder(x[0] - goal_q[0], 2 * M_PI);
    return sqrt(dth * dth + (x[1] - goal_q[1]) * (x[1] - goal_q[1]) + (x[2] - goal_q[2]) * (x[2] - goal_q[2]));
}

static double speed(const double *x)
{
    return sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
}

static int done(const double *o, const double *x, const double *goal_q)
{
    return pose_error(x, goal_q) <= o[OPT_TOL] && (o[OPT_ORDER] < 1.5 || speed(x) <= o[OPT_TOL]);
}

/* Whether a step from energy/phi state (phi0, omp0) to (phi1, omp1) does not climb phi or the energy. */
static int descends(const double *o, const double *x0, const double *x1,
                    double phi0, double omp0, double phi1, double omp1)
{
    double dphi = phi0 < 0.5 ? phi1 - phi0 : omp0 - omp1;          /* accurate where phi ~ 1 */
    if (o[OPT_ORDER] < 1.5) return dphi <= 0;
    double k0 = 0.5 * (x0[3] * x0[3] + x0[4] * x0[4] + x0[5] * x0[5]);
    double k1 = 0.5 * (x1[3] * x1[3] + x1[4] * x1[4] + x1[5] * x1[5]);
    double e0 = phi0 + k0;
    return dphi + (k1 - k0) <= 4 * DBL_EPSILON * e0;               /* non-increasing up to rounding */
}

static const double DP_A[7][6] = {
    {0}, {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84},
};
static const double DP_E[7] = {71.0 / 57600, 0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200, 22.0 / 525, -1.0 / 40};

static void finish(double *res, int reason, double t, const double *x, const double *goal_q, long steps,
                   long rejected, long evals, double phi, double omp, double min_omp)
{
    res[RES_REASON] = reason;
    res[RES_T] = t;
    res[RES_ERROR] = pose_error(x, goal_q);
    res[RES_STEPS] = steps;
    res[RES_REJECTED] = rejected;
    res[RES_EVALS] = evals;
    res[RES_PHI] = phi;
    res[RES_ONE_MINUS_PHI] = omp;
    res[RES_MIN_ONE_MINUS_PHI] = min_omp;
    for (int i = 0; i < 6; ++i) res[RES_X0 + i] = x[i];
}

/* One DOPRI5 step: k[0] holds f(x); on success xn and k[6] = f(xn), and *err the scaled
 * error estimate.  Returns 0 if a stage left V. */
static int dopri_step(sim_ctx *c, int n, const double *x, double k[7][6], double h, double *xn,
                      double *phin, double *ompn, double *err, double *stiffness)
{
    const double *o = c->opt;
    double xs[6] = {0}, x6[6] = {0};
    for (int s = 1; s < 7; ++s) {
        for (int i = 0; i < n; ++i) {
            double acc = 0;
            for (int j = 0; j < s; ++j) acc += DP_A[s][j] * k[j][i];
            xs[i] = x[i] + h * acc;
        }
        if (s == 5) memcpy(x6, xs, sizeof xs);
        if (!rhs(c, xs, k[s], phin, ompn)) return 0;
    }
    /* h |lambda| estimated from the last two stages, both at t + h (Hairer & Wanner, IV.2) */
    double dk = 0, dx = 0;
    for (int i = 0; i < n; ++i) {
        dk += (k[6][i] - k[5][i]) * (k[6][i] - k[5][i]);
        dx += (xs[i] - x6[i]) * (xs[i] - x6[i]);
    }
    *stiffness = dx > 0 ? h * sqrt(dk / dx) : 0;
    memcpy(xn, xs, 6 * sizeof(double));                  /* stage 7 is the 5th-order solution (FSAL) */
    *err = 0;
    for (int i = 0; i < n; ++i) {
        double e = 0;
        for (int j = 0; j < 7; ++j) e += DP_E[j] * k[j][i];
        double sc = o[OPT_ATOL] + o[OPT_RTOL] * fmax(fabs(x[i]), fabs(xn[i]));
        *err = fmax(*err, fabs(h * e) / sc);
    }
    return 1;
}

/* (I - gamma h A) k = r for the stiff part A = s [[0, I], [0, -K_d I]] of the rescaled
 * second-order field (s = 1 / (1 - phi) frozen over the step): a 2x2 solve per axis. */
static void ros2_solve(double gh, double s, double kd, const double *r, double *k)
{
    for (int i = 0; i < 3; ++i) {
        k[3 + i] = r[3 + i] / (1 + gh * s * kd);
        k[i] = r[i] + gh * s * k[3 + i];
    }
}

/* One ROS2 step (Verwer et al. 1999, L-stable, order 2 with an approximate Jacobian) for the
 * second-order barrier flow where the damping is stiff (phi near 1): f0 = f(x); on success
 * xn, fn = f(xn) and *err (order-1 embedded estimate).  Returns 0 if a stage left V. */
static int ros2_step(sim_ctx *c, const double *x, const double *f0, double omp0, double h, double *xn,
                     double *fn, double *phin, double *ompn, double *err)
{
    const double *o = c->opt;
    const double gamma = 1 + 1 / sqrt(2.0);
    double k1[6], k2[6], r[6], x1[6], f1[6], s = 1 / omp0;
    ros2_solve(gamma * h, s, o[OPT_DAMPING], f0, k1);
    for (int i = 0; i < 6; ++i) x1[i] = x[i] + h * k1[i];
    if (!rhs(c, x1, f1, phin, ompn)) return 0;
    for (int i = 0; i < 6; ++i) r[i] = f1[i] - 2 * k1[i];
    ros2_solve(gamma * h, s, o[OPT_DAMPING], r, k2);
    for (int i = 0; i < 6; ++i) xn[i] = x[i] + h * (1.5 * k1[i] + 0.5 * k2[i]);
    if (!rhs(c, xn, fn, phin, ompn)) return 0;
    /* The velocity is slaved to the slow manifold here (overdamped): control the position
     * error, to a tolerance this low-order method can meet; the guarantees come from the
     * acceptance tests, not from accuracy. */
    *err = 0;
    for (int i = 0; i < 3; ++i) {
        double sc = o[OPT_ATOL] + fmax(o[OPT_RTOL], 1e-5) * fmax(fabs(x[i]), fabs(xn[i]));
        *err = fmax(*err, fabs(0.5 * h * (k1[i] + k2[i])) / sc);
    }
    return 1;
}

/* The first-order field f = -gain s grad phi (s = 1, or 1 / (1 - phi) for the barrier flow)
 * and its Jacobian J = -gain (s H + s^2 grad grad^T [barrier]); returns 0 outside V. */
static int field_and_jacobian(sim_ctx *c, const double *x, double *f, double *J, double *phi, double *omp)
{
    const double *o = c->opt;
    double g[3], H[9];
    if (!nav_hess_at(c, x, phi, omp, g, H)) return 0;
    int barrier = o[OPT_FLOW] > 0.5;
    double s = barrier ? 1 / *omp : 1;
    for (int i = 0; i < 3; ++i) {
        f[i] = -o[OPT_GAIN] * s * g[i];
        for (int j = 0; j < 3; ++j)
            J[3 * i + j] = -o[OPT_GAIN] * (s * H[3 * i + j] + (barrier ? s * s * g[i] * g[j] : 0));
    }
    if (o[OPT_VMAX] > 0) {           /* saturation scales f; J is kept as a W-matrix */
        double n = norm(f, 3);
        if (n > o[OPT_VMAX]) for (int i = 0; i < 3; ++i) f[i] *= o[OPT_VMAX] / n;
    }
    return 1;
}

/* x = W^-1 b for a 3x3 W (Cramer's rule; W = I - gamma h J is well conditioned here). */
static void solve3(const double *W, const double *b, double *x)
{
    double d = W[0] * (W[4] * W[8] - W[5] * W[7]) - W[1] * (W[3] * W[8] - W[5] * W[6])
             + W[2] * (W[3] * W[7] - W[4] * W[6]);
    x[0] = (b[0] * (W[4] * W[8] - W[5] * W[7]) - W[1] * (b[1] * W[8] - W[5] * b[2])
            + W[2] * (b[1] * W[7] - W[4] * b[2])) / d;
    x[1] = (W[0] * (b[1] * W[8] - W[5] * b[2]) - b[0] * (W[3] * W[8] - W[5] * W[6])
            + W[2] * (W[3] * b[2] - b[1] * W[6])) / d;
    x[2] = (W[0] * (W[4] * b[2] - b[1] * W[7]) - W[1] * (W[3] * b[2] - b[1] * W[6])
            + b[0] * (W[3] * W[7] - W[4] * W[6])) / d;
}

/* One ROS2 step of the first-order plant with the exact Jacobian, for the stiff approach to
 * the goal (Hessian condition numbers reach 1e5): f0, J0 at x; on success xn, fn, Jn and
 * *err, the embedded estimate filtered by W^-1 so stiff components do not limit the step. */
static int ros2_first_step(sim_ctx *c, const double *x, const double *f0, const double *J0, double h,
                           double *xn, double *fn, double *Jn, double *phin, double *ompn, double *err)
{
    const double *o = c->opt;
    const double gamma = 1 + 1 / sqrt(2.0);
    double W[9], k1[3], k2[3], r[3], x1[6] = {0}, f1[3], e[3], fe[3];
    for (int i = 0; i < 9; ++i) W[i] = (i % 4 == 0) - gamma * h * J0[i];
    solve3(W, f0, k1);
    for (int i = 0; i < 3; ++i) x1[i] = x[i] + h * k1[i];
    if (!rhs(c, x1, f1, phin, ompn)) return 0;
    for (int i = 0; i < 3; ++i) r[i] = f1[i] - 2 * k1[i];
    solve3(W, r, k2);
    memset(xn, 0, 6 * sizeof(double));
    for (int i = 0; i < 3; ++i) xn[i] = x[i] + h * (1.5 * k1[i] + 0.5 * k2[i]);
    if (!field_and_jacobian(c, xn, fn, Jn, phin, ompn)) return 0;
    for (int i = 0; i < 3; ++i) e[i] = 0.5 * h * (k1[i] + k2[i]);
    solve3(W, e, fe);
    *err = 0;
    for (int i = 0; i < 3; ++i) {
        double sc = o[OPT_ATOL] + fmax(o[OPT_RTOL], 1e-5) * fmax(fabs(x[i]), fabs(xn[i]));
        *err = fmax(*err, fabs(fe[i]) / sc);
    }
    return 1;
}

/* Continuous control: DOPRI5; for the first order, ROS2 with the exact Jacobian once DOPRI5
 * reports stiffness; for the second-order barrier flow, ROS2 where its damping term
 * K_d / (1 - phi) is stiff. */
static void run_continuous(sim_ctx *c, double *x, const double *goal_q, sim_record *r, double *res)
{
    const double *o = c->opt;
    int n = o[OPT_ORDER] > 1.5 ? 6 : 3, rescaled = n == 6 && o[OPT_FLOW] > 0.5;
    double k[7][6], xn[6], phi, omp, phin, ompn, err, stiffness = 0, J[9], Jn[9], t = 0, h = o[OPT_H0];
    long steps = 0, rejected = 0;
    int implicit = 0, stiff_steps = 0;
    memset(k, 0, sizeof k);
    rhs(c, x, k[0], &phi, &omp);
    h = fmin(h, 1e-2 * (1 + norm(x, n)) / fmax(norm(k[0], n), 1e-300));   /* first step moves ~1 % */
    double min_omp = omp;
    record(c, r, t, x, phi, omp, 1);
    for (;;) {
        if (done(o, x, goal_q)) { finish(res, SIM_CONVERGED, t, x, goal_q, steps, rejected, c->evals, phi, omp, min_omp); break; }
        if (t >= o[OPT_T_MAX]) { finish(res, SIM_TIME_LIMIT, t, x, goal_q, steps, rejected, c->evals, phi, omp, min_omp); break; }
        if (steps + rejected >= o[OPT_MAX_STEPS]) { finish(res, SIM_STEP_LIMIT, t, x, goal_q, steps, rejected, c->evals, phi, omp, min_omp); break; }
        if (h * norm(k[0], n) < 1e-15 * (1 + norm(x, n))) {    /* steps no longer move the state */
            finish(res, SIM_STALLED, t, x, goal_q, steps, rejected, c->evals, phi, omp, min_omp);
            break;
        }
        if (t + h > o[OPT_T_MAX]) h = o[OPT_T_MAX] - t;
        int stiff = rescaled && omp < 1e-2;
        double order = stiff || implicit ? 2 : 5;
        int ok = implicit ? ros2_first_step(c, x, k[0], J, h, xn, k[6], Jn, &phin, &ompn, &err)
               : stiff ? ros2_step(c, x, k[0], omp, h, xn, k[6], &phin, &ompn, &err)
                       : dopri_step(c, n, x, k, h, xn, &phin, &ompn, &err, &stiffness);
        if (!ok) { h *= 0.25; ++rejected; continue; }       /* a stage left V */
        if (err > 1 || !descends(o, x, xn, phi, omp, phin, ompn)) {
            h *= err > 1 ? fmax(0.2, 0.9 * pow(err, -1 / order)) : 0.5;
            ++rejected;
            continue;
        }
        t += h;
        memcpy(x, xn, sizeof xn);
        memcpy(k[0], k[6], sizeof k[0]);
        if (implicit) memcpy(J, Jn, sizeof J);
        phi = phin;
        omp = ompn;
        min_omp = fmin(min_omp, omp);
        ++steps;
        record(c, r, t, x, phi, omp, 0);
        h *= err > 0 ? fmin(5.0, fmax(0.2, 0.9 * pow(err, -1 / order))) : 5.0;
        /* first order: 15 steps in a row near the stability limit mean stiffness; go implicit */
        if (n == 3 && !implicit && (stiff_steps = stiffness > 2.0 ? stiff_steps + 1 : 0) >= 15) {
            implicit = field_and_jacobian(c, x, k[0], J, &phi, &omp);
        }
    }
    record(c, r, t, x, phi, omp, 1);
}

/* Sampled control: u held for `hold` seconds, motion between samples integrated exactly. */
static void run_sampled(sim_ctx *c, double *x, const double *goal_q, sim_record *r, double *res)
{
    const double *o = c->opt;
    int second = o[OPT_ORDER] > 1.5;
    double T = o[OPT_HOLD], u[3], xs[6], phi, omp, t = 0;
    long steps = 0;
    int sub = o[OPT_SUBSTEPS] < 1 ? 1 : (int)o[OPT_SUBSTEPS];
    control(c, x, u, &phi, &omp);
    double min_omp = omp;
    record(c, r, t, x, phi, omp, 1);
    for (;;) {
        if (done(o, x, goal_q)) { finish(res, SIM_CONVERGED, t, x, goal_q, steps, 0, c->evals, phi, omp, min_omp); break; }
        if (t >= o[OPT_T_MAX]) { finish(res, SIM_TIME_LIMIT, t, x, goal_q, steps, 0, c->evals, phi, omp, min_omp); break; }
        if (steps >= o[OPT_MAX_STEPS]) { finish(res, SIM_STEP_LIMIT, t, x, goal_q, steps, 0, c->evals, phi, omp, min_omp); break; }
        int inside = 1;
        double p, om, g[3];
        for (int s = 1; s <= sub && inside; ++s) {
            double tau = T * s / sub;
            for (int i = 0; i < 3; ++i) {
                if (second) {
                    xs[i] = x[i] + tau * x[3 + i] + 0.5 * tau * tau * u[i];
                    xs[3 + i] = x[3 + i] + tau * u[i];
                } else {
                    xs[i] = x[i] + tau * u[i];
                    xs[3 + i] = 0;
                }
            }
            inside = nav_at(c, xs, &p, &om, g);
        }
        if (!inside) {
            memcpy(x, xs, sizeof xs);
            finish(res, SIM_LEFT_V, t + T, x, goal_q, steps, 0, c->evals, NAN, NAN, min_omp);
            record(c, r, t + T, x, NAN, NAN, 1);
            return;
        }
        t += T;
        memcpy(x, xs, sizeof xs);
        ++steps;
        control(c, x, u, &phi, &omp);
        min_omp = fmin(min_omp, omp);
        record(c, r, t, x, phi, omp, 0);
    }
    record(c, r, t, x, phi, omp, 1);
}

/* One trajectory from x = (q0, qdot0); writes up to `cap` samples and the results. Returns the sample count. */
static long simulate(nav_eval_fn eval, nav_eval_fn evalh, const double *x0, const double *geometry, const double *goal,
                     const double *goal_q, const double *opt, sim_record *r, double *res)
{
    sim_ctx c;
    double x[6];
    c.eval = eval;
    c.evalh = evalh;
    c.geometry = geometry;
    c.goal = goal;
    c.opt = opt;
    c.evals = 0;
    memcpy(x, x0, sizeof x);
    if (opt[OPT_ORDER] < 1.5) for (int i = 3; i < 6; ++i) x[i] = 0;
    double p, om, g[3];
    if (!nav_at(&c, x, &p, &om, g)) {
        finish(res, SIM_LEFT_V, 0, x, goal_q, 0, 0, c.evals, NAN, NAN, NAN);
        return 0;
    }
    if (opt[OPT_HOLD] > 0) run_sampled(&c, x, goal_q, r, res);
    else run_continuous(&c, x, goal_q, r, res);
    return r->count;
}

/* The comparison loop: a camera in the loop of one of several visual servo laws.
 *
 * The plant moves with the true geometry; the law sees only what a camera gives it: the
 * image z of the true state (plus noise, possibly a frame late), and a pose q^ = c^-1(z)
 * and interaction matrix estimated from it with the controller's own (possibly wrong)
 * model of the camera and the edge.  Laws (LAW_*):
 *   navigation function  u = -gain grad phi(q^) / (1 - phi)     (navservo's default flow;
 *                        second order: tau = the same - K_d qdot, i.e. the mechanical system
 *                        on the barrier potential -log(1 - phi), whose clock does not crawl near dV)
 *   IBVS                 u = -gain L^-1 (z - z*), L the current L(q^), the desired L(q^*) or their mean
 *                        (second order: tau = -gain L^-1 (z - z*) - K_d qdot)
 *   PBVS                 u = -gain (q^ - q^*)  (second order: - K_d qdot as well)
 * A command limit umax > 0 scales u (or tau) down to that norm: same direction.
 * Continuous control is integrated by Dormand-Prince 5(4); a stage outside V is rejected, and
 * a trajectory that still leaves V as the step shrinks to nothing has "left the view".  Sampled
 * control holds u for one period, integrated exactly, and checks V at `substeps` points.
 */
enum { CMP_LAW_NF = 0, CMP_LAW_IBVS_CURRENT = 1, CMP_LAW_IBVS_DESIRED = 2, CMP_LAW_IBVS_MEAN = 3, CMP_LAW_PBVS = 4 };
enum {
    CMP_CONVERGED = 0,
    CMP_TIME_LIMIT = 1,
    CMP_LEFT_VIEW = 2,
    CMP_STALLED = 3,
    CMP_SINGULAR = 4,
    CMP_DIVERGED = 5,
    CMP_STEP_LIMIT = 6,
};
enum { LAW_OK = 0, LAW_UNUSABLE = 1, LAW_SINGULAR = 2 };
#define COPT_LAW 0
#define COPT_ORDER 1
#define COPT_GAIN 2
#define COPT_DAMPING 3
#define COPT_UMAX 4
#define COPT_HOLD 5
#define COPT_DELAY 6
#define COPT_NOISE 7
#define COPT_SUBSTEPS 8
#define COPT_TOL 9
#define COPT_T_MAX 10
#define COPT_MAX_STEPS 11
#define COPT_RTOL 12
#define COPT_ATOL 13
#define COPT_H0 14
#define CMP_N_OPTIONS 15
#define CRES_REASON 0
#define CRES_T 1
#define CRES_ERROR 2
#define CRES_PATH_LENGTH 3
#define CRES_STEPS 4
#define CRES_EVALS 5
#define CRES_X0 6
#define CRES_X1 7
#define CRES_X2 8
#define CRES_X3 9
#define CRES_X4 10
#define CRES_X5 11
#define CMP_N_RESULTS 12
#define CMP_DIVERGED_AT 1e4              /* |x| beyond this is divergence */

typedef struct {
    nav_eval_fn eval;
    const double *truth, *model, *goal, *zstar, *qstar, *goal_q, *opt;
    double lstar[9];                      /* the desired interaction matrix L(q^*) of the model */
    double u[3];                          /* the command held from the last usable frame */
    unsigned long long rng;
    long evals;
    double w[138 + 1];
    casadi_int iw[0 + 1];
} cmp_ctx;

static int call2(cmp_ctx *c, nav_eval_fn f, const double *a, const double *b, double *r0, double *r1,
                 double *r2, double *r3)
{
    const casadi_real *arg[2] = {a, b};
    casadi_real *res[4] = {r0, r1, r2, r3};
    return f(arg, res, c->iw, c->w, 0);
}

/* The true image of state q; 0 if q is outside V. */
static int camera_sees(cmp_ctx *c, const double *q, double *z)
{
    double v, depth[3], vis;
    call2(c, navservo_sense, q, c->truth, z, &v, depth, &vis);
    return vis > 0.5;
}

/* A standard normal deviate (splitmix64 and Box-Muller): the same stream for the same seed. */
static double normal(cmp_ctx *c)
{
    double u[2];
    for (int i = 0; i < 2; ++i) {
        unsigned long long z = (c->rng += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        u[i] = ((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
    }
    return sqrt(-2 * log1p(-u[0])) * cos(2 * M_PI * u[1]);
}

static double det3(const double *A)
{
    return A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) + A[2] * (A[3] * A[7] - A[4] * A[6]);
}

/* The law's command (velocity, or torque for the second order) from the measured image zm
 * and the velocity qdot; LAW_UNUSABLE when the model cannot explain zm. */
static int law(cmp_ctx *c, const double *zm, const double *qdot, double *u)
{
    const double *o = c->opt;
    int kind = (int)o[COPT_LAW];
    double qh[3], e[3], phi, omp, g[3];
    call2(c, navservo_pose_from_image, zm, c->model, qh, NULL, NULL, NULL);
    if (!(isfinite(qh[0]) && isfinite(qh[1]) && isfinite(qh[2]))) return LAW_UNUSABLE;
    if (kind == CMP_LAW_NF) {
        const casadi_real *arg[3] = {qh, c->model, c->goal};
        casadi_real *res[3] = {&phi, &omp, g};
        c->eval(arg, res, c->iw, c->w, 0);
        c->evals++;
        if (isnan(phi)) return LAW_UNUSABLE;
        for (int i = 0; i < 3; ++i) e[i] = g[i] / omp;
    } else if (kind == CMP_LAW_PBVS) {
        for (int i = 0; i < 3; ++i) e[i] = qh[i] - c->qstar[i];
        e[0] = remainder(e[0], 2 * M_PI);
    } else {
        double L[9], zh[3], r[3];
        if (kind == CMP_LAW_IBVS_DESIRED) {
            memcpy(L, c->lstar, sizeof L);
        } else {
            call2(c, navservo_interaction, qh, c->model, zh, L, NULL, NULL);
            if (kind == CMP_LAW_IBVS_MEAN) for (int i = 0; i < 9; ++i) L[i] = 0.5 * (L[i] + c->lstar[i]);
        }
        c->evals++;
        double scale = 0;
        for (int i = 0; i < 9; ++i) scale = fmax(scale, fabs(L[i]));
        double d = det3(L);
        if (!(fabs(d) > 1e-12 * scale * scale * scale)) return LAW_SINGULAR;
        for (int i = 0; i < 3; ++i) r[i] = zm[i] - c->zstar[i];
        solve3(L, r, e);
    }
    for (int i = 0; i < 3; ++i) u[i] = -o[COPT_GAIN] * e[i] - (o[COPT_ORDER] > 1.5 ? o[COPT_DAMPING] * qdot[i] : 0);
    double size = norm(u, 3);
    if (o[COPT_UMAX] > 0 && size > o[COPT_UMAX]) for (int i = 0; i < 3; ++i) u[i] *= o[COPT_UMAX] / size;
    return LAW_OK;
}

/* dx/dt of the continuous loop; returns -1 outside V, else the law's status. */
static int cmp_rhs(cmp_ctx *c, const double *x, double *dx)
{
    double z[3], u[3];
    if (!camera_sees(c, x, z)) return -1;
    int s = law(c, z, x + 3, u);
    if (s != LAW_OK) return s;
    for (int i = 0; i < 3; ++i) {
        if (c->opt[COPT_ORDER] > 1.5) { dx[i] = x[3 + i]; dx[3 + i] = u[i]; }
        else { dx[i] = u[i]; dx[3 + i] = 0; }
    }
    return LAW_OK;
}

typedef struct {
    double *t, *x;
    long cap, count, stride, seen;
} cmp_record;

static void cmp_keep(cmp_record *r, double t, const double *x, int force)
{
    if (r->cap < 2 || (force && r->count > 0 && r->t[r->count - 1] == t)) return;
    if (!force && (r->seen++ % r->stride) != 0) return;
    if (r->count == r->cap) {              /* full: keep every other sample, halve the rate */
        for (long i = 1; i < r->cap / 2; ++i) {
            r->t[i] = r->t[2 * i];
            memcpy(r->x + 6 * i, r->x + 12 * i, 6 * sizeof(double));
        }
        r->count = r->cap / 2;
        r->stride *= 2;
    }
    r->t[r->count] = t;
    memcpy(r->x + 6 * r->count++, x, 6 * sizeof(double));
}

static int cmp_done(cmp_ctx *c, const double *x)
{
    return pose_error(x, c->goal_q) <= c->opt[COPT_TOL] && (c->opt[COPT_ORDER] < 1.5 || speed(x) <= c->opt[COPT_TOL]);
}

static void cmp_finish(cmp_ctx *c, double *res, int reason, double t, const double *x, double path, long steps)
{
    res[CRES_REASON] = reason;
    res[CRES_T] = t;
    res[CRES_ERROR] = pose_error(x, c->goal_q);
    res[CRES_PATH_LENGTH] = path;
    res[CRES_STEPS] = steps;
    res[CRES_EVALS] = c->evals;
    for (int i = 0; i < 6; ++i) res[CRES_X0 + i] = x[i];
}

/* The end a loop has reached at (t, x), or -1 to go on. */
static int cmp_verdict(cmp_ctx *c, double t, const double *x, long steps)
{
    const double *o = c->opt;
    if (cmp_done(c, x)) return CMP_CONVERGED;
    for (int i = 0; i < 6; ++i) if (!(fabs(x[i]) < CMP_DIVERGED_AT)) return CMP_DIVERGED;
    if (t >= o[COPT_T_MAX]) return CMP_TIME_LIMIT;
    if (steps >= o[COPT_MAX_STEPS]) return CMP_STEP_LIMIT;
    return -1;
}

static void cmp_continuous(cmp_ctx *c, double *x, cmp_record *r, double *res)
{
    const double *o = c->opt;
    int n = o[COPT_ORDER] > 1.5 ? 6 : 3, blocked = CMP_LEFT_VIEW;
    double k[7][6], xs[6], t = 0, h = o[COPT_H0], path = 0;
    long steps = 0;
    memset(k, 0, sizeof k);
    int s = cmp_rhs(c, x, k[0]);
    for (;;) {
        int end = s == LAW_SINGULAR ? CMP_SINGULAR : cmp_verdict(c, t, x, steps);
        if (end < 0 && norm(k[0], n) < 1e-12) end = CMP_STALLED;          /* at rest away from the goal */
        if (end < 0 && h < 1e-12 * (1 + t)) end = blocked;                /* the flow crosses dV (or L) */
        if (end >= 0) { cmp_finish(c, res, end, t, x, path, steps); break; }
        if (t + h > o[COPT_T_MAX]) h = o[COPT_T_MAX] - t;
        int ok = 1;
        memcpy(xs, x, sizeof xs);
        for (int st = 1; st < 7 && ok; ++st) {
            for (int i = 0; i < n; ++i) {
                double acc = 0;
                for (int j = 0; j < st; ++j) acc += DP_A[st][j] * k[j][i];
                xs[i] = x[i] + h * acc;
            }
            int stage = cmp_rhs(c, xs, k[st]);
            ok = stage == LAW_OK;
            if (!ok) blocked = stage == LAW_SINGULAR ? CMP_SINGULAR : CMP_LEFT_VIEW;
        }
        if (!ok) { h *= 0.25; continue; }                /* a stage left V or met a singular L */
        double err = 0;
        for (int i = 0; i < n; ++i) {
            double e = 0;
            for (int j = 0; j < 7; ++j) e += DP_E[j] * k[j][i];
            err = fmax(err, fabs(h * e) / (o[COPT_ATOL] + o[COPT_RTOL] * fmax(fabs(x[i]), fabs(xs[i]))));
        }
        if (!(err <= 1)) { h *= fmax(0.2, 0.9 * pow(err, -0.2)); continue; }
        t += h;
        path += hypot(xs[1] - x[1], xs[2] - x[2]);
        for (int i = 0; i < n; ++i) x[i] = xs[i];
        memcpy(k[0], k[6], sizeof k[0]);
        ++steps;
        cmp_keep(r, t, x, 0);
        h *= err > 0 ? fmin(5.0, fmax(0.2, 0.9 * pow(err, -0.2))) : 5.0;
    }
    cmp_keep(r, t, x, 1);
}

/* One camera frame: the true image with noise, or 0 if the detector would not report an
 * ordered triple inside the image (then the law holds its last command). */
static int cmp_frame(cmp_ctx *c, const double *x, double *zm)
{
    double ze = c->truth[0] * c->truth[8];
    if (!camera_sees(c, x, zm)) return 0;
    for (int i = 0; i < 3 && c->opt[COPT_NOISE] > 0; ++i) zm[i] += c->opt[COPT_NOISE] * normal(c);
    return -ze < zm[0] && zm[0] < zm[1] && zm[1] < zm[2] && zm[2] < ze;
}

static void cmp_sampled(cmp_ctx *c, double *x, cmp_record *r, double *res)
{
    const double *o = c->opt;
    int second = o[COPT_ORDER] > 1.5, delay = (int)o[COPT_DELAY], sub = (int)o[COPT_SUBSTEPS];
    double T = o[COPT_HOLD], t = 0, path = 0, frames[2][3], xs[6], z[3];
    int usable[2] = {0, 0};
    long steps = 0;
    memset(c->u, 0, sizeof c->u);
    for (;;) {
        int end = cmp_verdict(c, t, x, steps);
        if (end >= 0) { cmp_finish(c, res, end, t, x, path, steps); break; }
        /* the frame taken now; with a delay the law acts on the previous one */
        memcpy(frames[1], frames[0], sizeof frames[0]);
        usable[1] = steps > 0 && usable[0];
        usable[0] = cmp_frame(c, x, frames[0]);
        if (usable[delay]) {
            int s = law(c, frames[delay], x + 3, c->u);
            if (s == LAW_SINGULAR) { cmp_finish(c, res, CMP_SINGULAR, t, x, path, steps); break; }
        }                                                /* else hold the last command (zero at first) */
        if (steps > delay && norm(c->u, 3) < 1e-12 && (!second || speed(x) < 1e-12)) {
            cmp_finish(c, res, CMP_STALLED, t, x, path, steps);         /* at rest away from the goal */
            break;
        }
        int inside = 1;
        double prev[2] = {x[1], x[2]};
        for (int s = 1; s <= sub && inside; ++s) {
            double tau = T * s / sub;
            for (int i = 0; i < 3; ++i) {
                xs[i] = second ? x[i] + tau * x[3 + i] + 0.5 * tau * tau * c->u[i] : x[i] + tau * c->u[i];
                xs[3 + i] = second ? x[3 + i] + tau * c->u[i] : 0;
            }
            inside = camera_sees(c, xs, z);
            path += hypot(xs[1] - prev[0], xs[2] - prev[1]);
            prev[0] = xs[1];
            prev[1] = xs[2];
        }
        memcpy(x, xs, sizeof xs);
        ++steps;
        t += T;
        if (!inside) { cmp_finish(c, res, CMP_LEFT_VIEW, t, x, path, steps); break; }
        cmp_keep(r, t, x, 0);
    }
    cmp_keep(r, t, x, 1);
}

/* One comparison trajectory from x0 = (q0, qdot0, noise seed). */
static long compare_run(nav_eval_fn eval, const double *x0, const double *truth, const double *model,
                        const double *goal, const double *zstar, const double *qstar, const double *goal_q,
                        const double *opt, cmp_record *r, double *res)
{
    cmp_ctx c;
    double x[6], zq[3], z[3];
    c.eval = eval;
    c.truth = truth;
    c.model = model;
    c.goal = goal;
    c.zstar = zstar;
    c.qstar = qstar;
    c.goal_q = goal_q;
    c.opt = opt;
    c.evals = 0;
    c.rng = (unsigned long long)x0[6];
    call2(&c, navservo_interaction, qstar, model, zq, c.lstar, NULL, NULL);
    memcpy(x, x0, sizeof x);
    if (opt[COPT_ORDER] < 1.5) for (int i = 3; i < 6; ++i) x[i] = 0;
    cmp_keep(r, 0, x, 1);
    if (!camera_sees(&c, x, z)) cmp_finish(&c, res, CMP_LEFT_VIEW, 0, x, 0, 0);
    else if (opt[COPT_HOLD] > 0) cmp_sampled(&c, x, r, res);
    else cmp_continuous(&c, x, r, res);
    return r->count;
}

static int get_all(PyObject *const *args, Py_buffer *views, int count, int first_output, const char **names)
{
    for (int i = 0; i < count; ++i) {
        if (get_buffer(args[i], &views[i], i >= first_output, names[i]) < 0) {
            release_all(views, i);
            return -1;
        }
    }
    return 0;
}

static int check_len(Py_buffer *views, int i, Py_ssize_t want, const char **names)
{
    Py_ssize_t have = views[i].len / (Py_ssize_t)sizeof(double);
    if (have == want) return 0;
    PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", names[i], want, have);
    return -1;
}

/* simulate(x0[6], geometry, goal, goal_q[3], options, t[M], x[M*6], phi[M], one_minus_phi[M], u[M*3], results):
 * one trajectory, at most M samples kept (evenly thinned); returns the sample count. */
static PyObject *simulate_one(nav_eval_fn eval, nav_eval_fn evalh, Py_ssize_t n_geometry, Py_ssize_t n_goal,
                              PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[11] = {"x0", "geometry", "goal", "goal_q", "options", "t", "x", "phi",
                                    "one_minus_phi", "u", "results"};
    Py_buffer v[11];
    if (nargs != 11) { PyErr_SetString(PyExc_TypeError, "simulate: expected 11 arguments"); return NULL; }
    if (get_all(args, v, 11, 5, names) < 0) return NULL;
    Py_ssize_t cap = v[5].len / (Py_ssize_t)sizeof(double);
    if (check_len(v, 0, 6, names) || check_len(v, 1, n_geometry, names) || check_len(v, 2, n_goal, names)
        || check_len(v, 3, 3, names) || check_len(v, 4, SIM_N_OPTIONS, names) || check_len(v, 6, 6 * cap, names)
        || check_len(v, 7, cap, names) || check_len(v, 8, cap, names) || check_len(v, 9, 3 * cap, names)
        || check_len(v, 10, SIM_N_RESULTS, names)) {
        release_all(v, 11);
        return NULL;
    }
    sim_record r = {v[5].buf, v[6].buf, v[7].buf, v[8].buf, v[9].buf, cap, 0, 1, 0};
    long count;
    Py_BEGIN_ALLOW_THREADS
    count = simulate(eval, evalh, v[0].buf, v[1].buf, v[2].buf, v[3].buf, v[4].buf, &r, v[10].buf);
    Py_END_ALLOW_THREADS
    release_all(v, 11);
    return PyLong_FromLong(count);
}

/* simulate_batch(x0[n*6], geometry, goal, goal_q[3], options, results[n*R]): n trajectories, results only. */
static PyObject *simulate_many(nav_eval_fn eval, nav_eval_fn evalh, Py_ssize_t n_geometry, Py_ssize_t n_goal,
                               PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[6] = {"x0", "geometry", "goal", "goal_q", "options", "results"};
    Py_buffer v[6];
    if (nargs != 6) { PyErr_SetString(PyExc_TypeError, "simulate_batch: expected 6 arguments"); return NULL; }
    if (get_all(args, v, 6, 5, names) < 0) return NULL;
    Py_ssize_t n = v[0].len / (Py_ssize_t)sizeof(double) / 6;
    if (check_len(v, 0, 6 * n, names) || check_len(v, 1, n_geometry, names) || check_len(v, 2, n_goal, names)
        || check_len(v, 3, 3, names) || check_len(v, 4, SIM_N_OPTIONS, names)
        || check_len(v, 5, SIM_N_RESULTS * n, names)) {
        release_all(v, 6);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; ++i) {
        sim_record r = {0};
        simulate(eval, evalh, (const double *)v[0].buf + 6 * i, v[1].buf, v[2].buf, v[3].buf, v[4].buf, &r,
                 (double *)v[5].buf + SIM_N_RESULTS * i);
    }
    Py_END_ALLOW_THREADS
    release_all(v, 6);
    Py_RETURN_NONE;
}
/* compare(x0[n*7], truth, model, goal, zstar[3], qstar[3], goal_q[3], options, results[n*R], t[M], x[M*6]):
 * n comparison trajectories from rows (q0, qdot0, noise seed); with n = 1 and M >= 2, up to M
 * samples are kept (evenly thinned) and their count is returned. */
static PyObject *compare_many(nav_eval_fn eval, Py_ssize_t n_geometry, Py_ssize_t n_goal, PyObject *const *args,
                              Py_ssize_t nargs)
{
    static const char *names[11] = {"x0", "truth", "model", "goal", "zstar", "qstar", "goal_q", "options",
                                    "results", "t", "x"};
    Py_buffer v[11];
    if (nargs != 11) { PyErr_SetString(PyExc_TypeError, "compare: expected 11 arguments"); return NULL; }
    if (get_all(args, v, 11, 8, names) < 0) return NULL;
    Py_ssize_t n = v[0].len / (Py_ssize_t)sizeof(double) / 7, cap = v[9].len / (Py_ssize_t)sizeof(double);
    if (check_len(v, 0, 7 * n, names) || check_len(v, 1, n_geometry, names) || check_len(v, 2, n_geometry, names)
        || check_len(v, 3, n_goal, names) || check_len(v, 4, 3, names) || check_len(v, 5, 3, names)
        || check_len(v, 6, 3, names) || check_len(v, 7, CMP_N_OPTIONS, names)
        || check_len(v, 8, CMP_N_RESULTS * n, names) || check_len(v, 10, 6 * cap, names)) {
        release_all(v, 11);
        return NULL;
    }
    if (cap >= 2 && n != 1) {
        release_all(v, 11);
        PyErr_SetString(PyExc_ValueError, "t: samples are kept for a single trajectory only");
        return NULL;
    }
    long count = 0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; ++i) {
        cmp_record r = {v[9].buf, v[10].buf, cap, 0, 1, 0};
        count = compare_run(eval, (const double *)v[0].buf + 7 * i, v[1].buf, v[2].buf, v[3].buf, v[4].buf,
                            v[5].buf, v[6].buf, v[7].buf, &r, (double *)v[8].buf + CMP_N_RESULTS * i);
    }
    Py_END_ALLOW_THREADS
    release_all(v, 11);
    return PyLong_FromLong(count);
}

static PyObject *py_compare_navservo_eval_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return compare_many(navservo_eval_rational, 13, 4, args, nargs);
}

static PyObject *py_simulate_navservo_eval_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_one(navservo_eval_rational, navservo_evalh_rational, 13, 4, args, nargs);
}

static PyObject *py_simulate_batch_navservo_eval_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_many(navservo_eval_rational, navservo_evalh_rational, 13, 4, args, nargs);
}

static PyObject *py_compare_navservo_eval4_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return compare_many(navservo_eval4_rational, 13, 4, args, nargs);
}

static PyObject *py_simulate_navservo_eval4_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_one(navservo_eval4_rational, navservo_evalh_rational, 13, 4, args, nargs);
}

static PyObject *py_simulate_batch_navservo_eval4_rational(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_many(navservo_eval4_rational, navservo_evalh_rational, 13, 4, args, nargs);
}

static PyObject *py_compare_navservo_eval_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return compare_many(navservo_eval_tan, 13, 4, args, nargs);
}

static PyObject *py_simulate_navservo_eval_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_one(navservo_eval_tan, navservo_evalh_tan, 13, 4, args, nargs);
}

static PyObject *py_simulate_batch_navservo_eval_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_many(navservo_eval_tan, navservo_evalh_tan, 13, 4, args, nargs);
}

static PyObject *py_compare_navservo_eval4_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return compare_many(navservo_eval4_tan, 13, 4, args, nargs);
}

static PyObject *py_simulate_navservo_eval4_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_one(navservo_eval4_tan, navservo_evalh_tan, 13, 4, args, nargs);
}

static PyObject *py_simulate_batch_navservo_eval4_tan(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return simulate_many(navservo_eval4_tan, navservo_evalh_tan, 13, 4, args, nargs);
}

/* Evaluator(name, geometry, goal): one navigation function (navservo_eval_* or
 * navservo_eval4_*) with its parameters copied in, for the single-state fast path of a
 * controller.  grad(q), u(q) = -grad(q) and evaluate(q) take q as three float64 values (a
 * 1-d array or a flat sequence) and return new arrays; they return None for anything else, a non-finite q
 * or a q outside V, so the caller's validating path can say why. */
typedef struct {
    PyObject_HEAD
    nav_eval_fn fn;
    double params[64];                 /* geometry, then goal */
    Py_ssize_t n_geometry;
} Evaluator;

static PyObject *numpy_empty, *three;

static const struct { const char *name; nav_eval_fn fn; Py_ssize_t n_geometry, n_goal; } EVALUATORS[] = {
    {"navservo_eval_rational", navservo_eval_rational, 13, 4},
    {"navservo_eval4_rational", navservo_eval4_rational, 13, 4},
    {"navservo_eval_tan", navservo_eval_tan, 13, 4},
    {"navservo_eval4_tan", navservo_eval4_tan, 13, 4},
};

static int read_q(PyObject *q, double *x)
{
    if (PyTuple_Check(q) || PyList_Check(q)) {
        if (PySequence_Fast_GET_SIZE(q) != 3) return 0;
        for (int i = 0; i < 3; ++i) {
            x[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(q, i));
            if (x[i] == -1.0 && PyErr_Occurred()) { PyErr_Clear(); return 0; }
        }
    } else {
        Py_buffer view;
        if (PyObject_GetBuffer(q, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) { PyErr_Clear(); return 0; }
        int ok = view.ndim == 1 && view.shape[0] == 3 && view.format && strcmp(view.format, "d") == 0;
        if (ok) memcpy(x, view.buf, 3 * sizeof(double));
        PyBuffer_Release(&view);
        if (!ok) return 0;
    }
    return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]);
}

/* phi, 1 - phi and a new array holding sign * grad phi at q; NULL with no error set: not handled here. */
static PyObject *evaluator_run(Evaluator *e, PyObject *q, double sign, double *phi, double *omp)
{
    double x[3], g[3];
    if (!read_q(q, x)) return NULL;
    const casadi_real *arg[3] = {x, e->params, e->params + e->n_geometry};
    casadi_real *res[3] = {phi, omp, g};
    casadi_int iw[0 + 1];
    casadi_real w[138 + 1];
    e->fn(arg, res, iw, w, 0);
    if (isnan(*phi)) return NULL;
    PyObject *out = PyObject_Vectorcall(numpy_empty, &three, 1, NULL);
    if (out == NULL) return NULL;
    Py_buffer view;
    if (PyObject_GetBuffer(out, &view, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE) < 0) { Py_DECREF(out); return NULL; }
    for (int i = 0; i < 3; ++i) ((double *)view.buf)[i] = sign * g[i];
    PyBuffer_Release(&view);
    return out;
}

static PyObject *evaluator_vector(PyObject *self, PyObject *q, double sign)
{
    double phi, omp;
    PyObject *g = evaluator_run((Evaluator *)self, q, sign, &phi, &omp);
    if (g == NULL && !PyErr_Occurred()) Py_RETURN_NONE;
    return g;
}

static PyObject *evaluator_grad(PyObject *self, PyObject *q) { return evaluator_vector(self, q, 1.0); }

static PyObject *evaluator_u(PyObject *self, PyObject *q) { return evaluator_vector(self, q, -1.0); }

static PyObject *evaluator_evaluate(PyObject *self, PyObject *q)
{
    double phi, omp;
    PyObject *g = evaluator_run((Evaluator *)self, q, 1.0, &phi, &omp);
    if (g == NULL) {
        if (PyErr_Occurred()) return NULL;
        Py_RETURN_NONE;
    }
    return Py_BuildValue("(ddN)", phi, omp, g);
}

static int evaluator_init(PyObject *self, PyObject *args, PyObject *kw)
{
    Evaluator *e = (Evaluator *)self;
    const char *name;
    Py_buffer geometry, goal;
    if (!PyArg_ParseTuple(args, "sy*y*:Evaluator", &name, &geometry, &goal)) return -1;
    int ok = 0;
    for (size_t i = 0; i < sizeof EVALUATORS / sizeof EVALUATORS[0]; ++i) {
        if (strcmp(EVALUATORS[i].name, name) != 0) continue;
        if (geometry.len == EVALUATORS[i].n_geometry * (Py_ssize_t)sizeof(double)
            && goal.len == EVALUATORS[i].n_goal * (Py_ssize_t)sizeof(double)
            && EVALUATORS[i].n_geometry + EVALUATORS[i].n_goal <= 64) {
            e->fn = EVALUATORS[i].fn;
            e->n_geometry = EVALUATORS[i].n_geometry;
            memcpy(e->params, geometry.buf, geometry.len);
            memcpy(e->params + e->n_geometry, goal.buf, goal.len);
            ok = 1;
        }
        break;
    }
    PyBuffer_Release(&geometry);
    PyBuffer_Release(&goal);
    if (!ok) PyErr_Format(PyExc_ValueError, "Evaluator: no navigation function %s taking these parameters", name);
    return ok ? 0 : -1;
}

static PyMethodDef evaluator_methods[] = {
    {"grad", evaluator_grad, METH_O, "grad(q) -> grad phi as a new array, or None"},
    {"u", evaluator_u, METH_O, "u(q) -> -grad phi as a new array, or None"},
    {"evaluate", evaluator_evaluate, METH_O, "evaluate(q) -> (phi, 1 - phi, grad phi), or None"},
    {NULL, NULL, 0, NULL}
};

static PyTypeObject EvaluatorType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "navservo._ext.Evaluator",
    .tp_basicsize = sizeof(Evaluator),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Evaluator(name, geometry, goal): the single-state fast path of one navigation function",
    .tp_methods = evaluator_methods,
    .tp_init = evaluator_init,
    .tp_new = PyType_GenericNew,
};

static PyMethodDef methods[] = {
    {"navservo_prepare", (PyCFunction)(void (*)(void))py_navservo_prepare, METH_FASTCALL,
     "navservo_prepare(geometry, prepared): the prepared geometry every other function takes: geometry-only terms computed once"},
    {"navservo_sense", (PyCFunction)(void (*)(void))py_navservo_sense, METH_FASTCALL,
     "navservo_sense(q, geometry, z, v, depth, visible): image z = c(psi(q)), facing v, feature depths and visibility (1 or 0), unmasked"},
    {"navservo_interaction", (PyCFunction)(void (*)(void))py_navservo_interaction, METH_FASTCALL,
     "navservo_interaction(q, geometry, z, L): image z and the interaction matrix L = dz/dq (row-major 3x3) of classical IBVS; NaN outside V"},
    {"navservo_pose_from_image", (PyCFunction)(void (*)(void))py_navservo_pose_from_image, METH_FASTCALL,
     "navservo_pose_from_image(z, geometry, q): closed-form c^-1: the configuration q whose edge has image z; NaN outside I"},
    {"navservo_blowup_rational", (PyCFunction)(void (*)(void))py_navservo_blowup_rational, METH_FASTCALL,
     "navservo_blowup_rational(z, geometry, y): blow-up y = b(z), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside (-zE, zE)"},
    {"navservo_eval_rational", (PyCFunction)(void (*)(void))py_navservo_eval_rational, METH_FASTCALL,
     "navservo_eval_rational(q, geometry, goal, phi, one_minus_phi, grad): phi, 1 - phi and grad phi (stable forms), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside V"},
    {"navservo_eval4_rational", (PyCFunction)(void (*)(void))py_navservo_eval4_rational, METH_FASTCALL,
     "navservo_eval4_rational(q, geometry, goal, phi, one_minus_phi, grad): as navservo_eval_rational, specialised for k = 4 (no log, exp or pow; the goal's k unused)"},
    {"navservo_evalh_rational", (PyCFunction)(void (*)(void))py_navservo_evalh_rational, METH_FASTCALL,
     "navservo_evalh_rational(q, geometry, goal, phi, one_minus_phi, grad, hess): phi, 1 - phi, grad phi and its Hessian (row-major), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside V"},
    {"navservo_blowup_tan", (PyCFunction)(void (*)(void))py_navservo_blowup_tan, METH_FASTCALL,
     "navservo_blowup_tan(z, geometry, y): blow-up y = b(z), beta = tan(pi z / (2 zE)); NaN outside (-zE, zE)"},
    {"navservo_eval_tan", (PyCFunction)(void (*)(void))py_navservo_eval_tan, METH_FASTCALL,
     "navservo_eval_tan(q, geometry, goal, phi, one_minus_phi, grad): phi, 1 - phi and grad phi (stable forms), beta = tan(pi z / (2 zE)); NaN outside V"},
    {"navservo_eval4_tan", (PyCFunction)(void (*)(void))py_navservo_eval4_tan, METH_FASTCALL,
     "navservo_eval4_tan(q, geometry, goal, phi, one_minus_phi, grad): as navservo_eval_tan, specialised for k = 4 (no log, exp or pow; the goal's k unused)"},
    {"navservo_evalh_tan", (PyCFunction)(void (*)(void))py_navservo_evalh_tan, METH_FASTCALL,
     "navservo_evalh_tan(q, geometry, goal, phi, one_minus_phi, grad, hess): phi, 1 - phi, grad phi and its Hessian (row-major), beta = tan(pi z / (2 zE)); NaN outside V"},
    {"simulate_navservo_eval_rational", (PyCFunction)(void (*)(void))py_simulate_navservo_eval_rational, METH_FASTCALL,
     "simulate_navservo_eval_rational(x0, geometry, goal, goal_q, options, t, x, phi, one_minus_phi, u, results) -> samples"},
    {"simulate_batch_navservo_eval_rational", (PyCFunction)(void (*)(void))py_simulate_batch_navservo_eval_rational, METH_FASTCALL,
     "simulate_batch_navservo_eval_rational(x0, geometry, goal, goal_q, options, results)"},
    {"compare_navservo_eval_rational", (PyCFunction)(void (*)(void))py_compare_navservo_eval_rational, METH_FASTCALL,
     "compare_navservo_eval_rational(x0, truth, model, goal, zstar, qstar, goal_q, options, results, t, x) -> samples"},
    {"simulate_navservo_eval4_rational", (PyCFunction)(void (*)(void))py_simulate_navservo_eval4_rational, METH_FASTCALL,
     "simulate_navservo_eval4_rational(x0, geometry, goal, goal_q, options, t, x, phi, one_minus_phi, u, results) -> samples"},
    {"simulate_batch_navservo_eval4_rational", (PyCFunction)(void (*)(void))py_simulate_batch_navservo_eval4_rational, METH_FASTCALL,
     "simulate_batch_navservo_eval4_rational(x0, geometry, goal, goal_q, options, results)"},
    {"compare_navservo_eval4_rational", (PyCFunction)(void (*)(void))py_compare_navservo_eval4_rational, METH_FASTCALL,
     "compare_navservo_eval4_rational(x0, truth, model, goal, zstar, qstar, goal_q, options, results, t, x) -> samples"},
    {"simulate_navservo_eval_tan", (PyCFunction)(void (*)(void))py_simulate_navservo_eval_tan, METH_FASTCALL,
     "simulate_navservo_eval_tan(x0, geometry, goal, goal_q, options, t, x, phi, one_minus_phi, u, results) -> samples"},
    {"simulate_batch_navservo_eval_tan", (PyCFunction)(void (*)(void))py_simulate_batch_navservo_eval_tan, METH_FASTCALL,
     "simulate_batch_navservo_eval_tan(x0, geometry, goal, goal_q, options, results)"},
    {"compare_navservo_eval_tan", (PyCFunction)(void (*)(void))py_compare_navservo_eval_tan, METH_FASTCALL,
     "compare_navservo_eval_tan(x0, truth, model, goal, zstar, qstar, goal_q, options, results, t, x) -> samples"},
    {"simulate_navservo_eval4_tan", (PyCFunction)(void (*)(void))py_simulate_navservo_eval4_tan, METH_FASTCALL,
     "simulate_navservo_eval4_tan(x0, geometry, goal, goal_q, options, t, x, phi, one_minus_phi, u, results) -> samples"},
    {"simulate_batch_navservo_eval4_tan", (PyCFunction)(void (*)(void))py_simulate_batch_navservo_eval4_tan, METH_FASTCALL,
     "simulate_batch_navservo_eval4_tan(x0, geometry, goal, goal_q, options, results)"},
    {"compare_navservo_eval4_tan", (PyCFunction)(void (*)(void))py_compare_navservo_eval4_tan, METH_FASTCALL,
     "compare_navservo_eval4_tan(x0, truth, model, goal, zstar, qstar, goal_q, options, results, t, x) -> samples"},
    {NULL, NULL, 0, NULL}
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ext",
    "Compiled navservo functions (generated; see navservo.derive).", -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ext(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    PyObject *numpy = PyImport_ImportModule("numpy");
    if (numpy == NULL) { Py_DECREF(m); return NULL; }
    numpy_empty = PyObject_GetAttrString(numpy, "empty");
    Py_DECREF(numpy);
    three = PyLong_FromLong(3);
    if (numpy_empty == NULL || three == NULL || PyType_Ready(&EvaluatorType) < 0
        || PyModule_AddObjectRef(m, "Evaluator", (PyObject *)&EvaluatorType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddStringConstant(m, "SIM_OPTIONS", "order,flow,gain,damping,vmax,hold,substeps,tol,t_max,max_steps,rtol,atol,h0") < 0
        || PyModule_AddStringConstant(m, "SIM_RESULTS", "reason,t,error,steps,rejected,evals,phi,one_minus_phi,min_one_minus_phi,x0,x1,x2,x3,x4,x5") < 0
        || PyModule_AddStringConstant(m, "COMPARE_OPTIONS", "law,order,gain,damping,umax,hold,delay,noise,substeps,tol,t_max,max_steps,rtol,atol,h0") < 0
        || PyModule_AddStringConstant(m, "COMPARE_RESULTS", "reason,t,error,path_length,steps,evals,x0,x1,x2,x3,x4,x5") < 0
        || PyModule_AddStringConstant(m, "COMPARE_REASONS", "converged,time limit,left view,stalled,singular,diverged,step limit") < 0) {
        Py_DECREF(m);
        return NULL;
    }
    /* Names, sizes and fields of every function's inputs and outputs, as JSON. */
    if (PyModule_AddStringConstant(m, "SIGNATURES", "{\"navservo_prepare\":{\"inputs\":[{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]}],\"outputs\":[{\"name\":\"prepared\",\"size\":13}]},\"navservo_sense\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"z\",\"size\":3},{\"name\":\"v\",\"size\":1},{\"name\":\"depth\",\"size\":3},{\"name\":\"visible\",\"size\":1}]},\"navservo_interaction\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"z\",\"size\":3},{\"name\":\"L\",\"size\":9}]},\"navservo_pose_from_image\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"q\",\"size\":3}]},\"navservo_blowup_rational\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"y\",\"size\":3}]},\"navservo_eval_rational\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_eval4_rational\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_evalh_rational\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3},{\"name\":\"hess\",\"size\":9}]},\"navservo_blowup_tan\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"y\",\"size\":3}]},\"navservo_eval_tan\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_eval4_tan\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_evalh_tan\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3},{\"name\":\"hess\",\"size\":9}]}}") < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}

/* Helpers shared by the compiled kernels' sources (_hotloop.c, _hotloop_outer.c), and the
 * outer-loop kernels _hotloop.c registers in the module sim_bridge._hotloop. */
#ifndef STREAMLINE_HOTLOOP_H
#define STREAMLINE_HOTLOOP_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* Reads exactly n numbers from a tuple or list into out. */
static inline int read_doubles(PyObject *seq, double *out, Py_ssize_t n, const char *what)
{
    PyObject *fast = PySequence_Fast(seq, what);
    if (fast == NULL)
        return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "%s: %zd values expected, got %zd", what, n,
                     PySequence_Fast_GET_SIZE(fast));
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(items[i]);
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
}

/* Truth values of exactly n items of a list (the saturation flags). */
static inline int read_flags(PyObject *list, int *out, Py_ssize_t n, const char *what)
{
    if (!PyList_Check(list) || PyList_GET_SIZE(list) != n) {
        PyErr_Format(PyExc_TypeError, "%s: a list of %zd expected", what, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyObject_IsTrue(PyList_GET_ITEM(list, i));
        if (out[i] < 0)
            return -1;
    }
    return 0;
}

/* list[i] = v (a new float), for lists checked to hold at least i + 1 items. */
static inline int store(PyObject *list, Py_ssize_t i, double v)
{
    PyObject *f = PyFloat_FromDouble(v);
    if (f == NULL)
        return -1;
    PyList_SetItem(list, i, f); /* steals f, releases the old item */
    return 0;
}

static inline int check_list(PyObject *obj, Py_ssize_t n, const char *what)
{
    if (!PyList_Check(obj) || PyList_GET_SIZE(obj) != n) {
        PyErr_Format(PyExc_TypeError, "%s: a list of %zd expected", what, n);
        return -1;
    }
    return 0;
}

static inline double clamp_sym(double v, double m)
{
    return v < -m ? -m : (v > m ? m : v);
}

/* A Python float from the number obj, or -1 with an exception set. */
static inline int as_double(PyObject *obj, double *out)
{
    *out = PyFloat_AsDouble(obj);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* Python's math.cos and math.sin refuse an infinite argument ("math domain error"). */
static inline int finite_angle(double a)
{
    if (isinf(a)) {
        PyErr_SetString(PyExc_ValueError, "math domain error");
        return -1;
    }
    return 0;
}

/* A new tuple (as_list 0) or list (1) of the n floats v. */
static inline PyObject *floats_of(const double *v, Py_ssize_t n, int as_list)
{
    PyObject *out = as_list ? PyList_New(n) : PyTuple_New(n);
    if (out == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        if (as_list)
            PyList_SET_ITEM(out, i, f);
        else
            PyTuple_SET_ITEM(out, i, f);
    }
    return out;
}

static inline PyObject *tuple_of(const double *v, Py_ssize_t n)
{
    return floats_of(v, n, 0);
}

/* 0 when a kernel got the number of arguments it takes, else -1 with a TypeError. */
static inline int nargs_ok(const char *kernel, Py_ssize_t got, Py_ssize_t takes)
{
    if (got == takes)
        return 0;
    PyErr_Format(PyExc_TypeError, "%s: %zd arguments expected, got %zd", kernel, takes, got);
    return -1;
}

/* _hotloop_outer.c: the position loop and the hover-thrust filter (100 Hz). */
extern const char position_update_doc[];
PyObject *position_update(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
extern const char hover_thrust_fuse_doc[];
PyObject *hover_thrust_fuse(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
int outer_init(void);

#endif

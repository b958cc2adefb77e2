/* The simulator's two per-physics-step kernels, compiled (issue 17).
 *
 * Python module sim_bridge._hotloop, loaded by sim_bridge/hotloop.py when `make` could build it.
 * Each function does exactly the floating-point operations of its pure-Python twin, in the same
 * order, so the flight is bit-identical (tests/test_sim_hotloop_compiled.py):
 *
 *   rate_mix6  <->  Cascade.update_rates_python   (sim_bridge/control/cascade.py):
 *                   PX4's rate PID (filtered D on the measured rate, anti-windup, integrator
 *                   clamp) and the six-rotor mix when no rotor saturates.
 *   motor6     <->  JSBSimHexa._step6             (sim_bridge/jsbsim_model.py):
 *                   the first-order rotor model, the thrusts and yaw moment handed to JSBSim,
 *                   and one FGFDMExec.run().
 *
 * Built with -ffp-contract=off: no fused multiply-add, so every product is rounded as Python
 * rounds it. Units are those of the Python twins (rad/s, N, N m, lbf, lbf ft).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* Reads exactly n numbers from a tuple or list into out. */
static int read_doubles(PyObject *seq, double *out, Py_ssize_t n, const char *what)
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
static int read_flags(PyObject *list, int *out, Py_ssize_t n, const char *what)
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
static int store(PyObject *list, Py_ssize_t i, double v)
{
    PyObject *f = PyFloat_FromDouble(v);
    if (f == NULL)
        return -1;
    PyList_SetItem(list, i, f); /* steals f, releases the old item */
    return 0;
}

static int check_list(PyObject *obj, Py_ssize_t n, const char *what)
{
    if (!PyList_Check(obj) || PyList_GET_SIZE(obj) != n) {
        PyErr_Format(PyExc_TypeError, "%s: a list of %zd expected", what, n);
        return -1;
    }
    return 0;
}

static double clamp_sym(double v, double m)
{
    return v < -m ? -m : (v > m ? m : v);
}

PyDoc_STRVAR(rate_mix6_doc,
"rate_mix6(dt_s, rates, rate_sp, thrust_norm, landed, prev_rates, alpha, ang_acc, rate_int,\n"
"          sat_pos, sat_neg, gains, i_factor_inv, mix, torque_out) -> list | None\n\n"
"One step of the rate loop and, when no rotor saturates, the six-rotor mix: rotor thrusts [N]\n"
"(the flags in sat_pos/sat_neg cleared). None when the plain mix leaves [0, 1]: the torques\n"
"(roll, pitch, yaw) are then in torque_out for the desaturating mix. Updates ang_acc (the\n"
"filtered angular acceleration, when prev_rates is not None and dt_s > 0) and rate_int (the\n"
"integrators) in place. gains: rate P, D, FF, I (3 each) and the integrator limits (3);\n"
"mix: the uniform thrust column entry, the roll, pitch and yaw columns (6 each), max thrust.");

static PyObject *rate_mix6(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 15) {
        PyErr_Format(PyExc_TypeError, "rate_mix6: 15 arguments expected, got %zd", nargs);
        return NULL;
    }
    double dt = PyFloat_AsDouble(args[0]);
    if (dt == -1.0 && PyErr_Occurred())
        return NULL;
    double p[3], s[3], q[3], d[3], ri[3], g[15], mx[20];
    int sp[3], sn[3];
    if (read_doubles(args[1], p, 3, "rates") < 0 || read_doubles(args[2], s, 3, "rate_sp") < 0)
        return NULL;
    double thrust_norm = PyFloat_AsDouble(args[3]);
    if (thrust_norm == -1.0 && PyErr_Occurred())
        return NULL;
    int landed = PyObject_IsTrue(args[4]);
    if (landed < 0)
        return NULL;
    PyObject *prev = args[5];
    double alpha = PyFloat_AsDouble(args[6]);
    if (alpha == -1.0 && PyErr_Occurred())
        return NULL;
    PyObject *acc = args[7], *rint = args[8], *tout = args[14];
    if (check_list(acc, 3, "ang_acc") < 0 || check_list(rint, 3, "rate_int") < 0
        || check_list(tout, 3, "torque_out") < 0)
        return NULL;
    if (read_doubles(acc, d, 3, "ang_acc") < 0 || read_doubles(rint, ri, 3, "rate_int") < 0
        || read_flags(args[9], sp, 3, "sat_pos") < 0 || read_flags(args[10], sn, 3, "sat_neg") < 0
        || read_doubles(args[11], g, 15, "gains") < 0 || read_doubles(args[13], mx, 20, "mix") < 0)
        return NULL;
    double c = PyFloat_AsDouble(args[12]);
    if (c == -1.0 && PyErr_Occurred())
        return NULL;

    /* the D term's input: the measured rate's derivative, low-passed */
    if (prev != Py_None && dt > 0.0) {
        if (read_doubles(prev, q, 3, "prev_rates") < 0)
            return NULL;
        for (int i = 0; i < 3; i++) {
            d[i] = d[i] + alpha * ((p[i] - q[i]) / dt - d[i]);
            if (store(acc, i, d[i]) < 0)
                return NULL;
        }
    }
    const double *kp = g, *kd = g + 3, *ff = g + 6, *ki = g + 9, *lim = g + 12;
    double e[3], t[3];
    for (int i = 0; i < 3; i++) {
        e[i] = s[i] - p[i];
        t[i] = kp[i] * e[i] + ri[i] - kd[i] * d[i];
    }
    if (ff[0] != 0.0 || ff[1] != 0.0 || ff[2] != 0.0) {
        for (int i = 0; i < 3; i++)
            t[i] = t[i] + ff[i] * s[i];
    }
    if (!landed) {
        for (int i = 0; i < 3; i++) {
            if ((sp[i] && e[i] > 0.0) || (sn[i] && e[i] < 0.0))
                continue; /* saturated that way: no further integration */
            double x = e[i] * c;
            double f = 1.0 - x * x;
            if (f > 0.0 && store(rint, i, clamp_sym(ri[i] + f * ki[i] * e[i] * dt, lim[i])) < 0)
                return NULL;
        }
    }

    /* the six-rotor mix: roll and pitch first, then yaw, each checked against [0, 1] */
    const double tc = thrust_norm * mx[0];
    const double *cr = mx + 1, *cp = mx + 7, *cy = mx + 13, m = mx[19];
    double a[6];
    int inside = 1;
    for (int i = 0; i < 6; i++) {
        a[i] = tc + (t[0] * cr[i] + t[1] * cp[i]);
        inside = inside && 0.0 <= a[i] && a[i] <= 1.0;
    }
    if (inside) {
        for (int i = 0; i < 6; i++) {
            a[i] += t[2] * cy[i];
            inside = inside && 0.0 <= a[i] && a[i] <= 1.0;
        }
    }
    if (!inside) {
        for (int i = 0; i < 3; i++)
            if (store(tout, i, t[i]) < 0)
                return NULL;
        Py_RETURN_NONE;
    }
    for (int i = 0; i < 3; i++) {
        if (PyList_SetItem(args[9], i, Py_NewRef(Py_False)) < 0
            || PyList_SetItem(args[10], i, Py_NewRef(Py_False)) < 0)
            return NULL;
    }
    PyObject *out = PyList_New(6);
    if (out == NULL)
        return NULL;
    for (int i = 0; i < 6; i++) {
        PyObject *f = PyFloat_FromDouble(a[i] * m);
        if (f == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyList_SET_ITEM(out, i, f);
    }
    return out;
}

/* Calls fn(v) and drops the result. */
static int call_with(PyObject *fn, double v)
{
    PyObject *x = PyFloat_FromDouble(v);
    if (x == NULL)
        return -1;
    PyObject *r = PyObject_CallOneArg(fn, x);
    Py_DECREF(x);
    if (r == NULL)
        return -1;
    Py_DECREF(r);
    return 0;
}

PyDoc_STRVAR(motor6_doc,
"motor6(thrust_cmd_n, speeds, thrusts, consts, get_w_aero, setters, run) -> None\n\n"
"One physics step of six rotors: rotor speed commands from the thrust commands [N] (clipped),\n"
"the first-order lag, thrusts scaled by the axial-flow factor, the forces, yaw moment and speed\n"
"sum handed to JSBSim through setters (6 forces [lbf], moment [lbf ft], speed sum [rad/s]),\n"
"then run(). speeds, thrusts: lists of 6, updated in place. consts: c_t, w_max, a_up, a_down,\n"
"axial factor per fps, N->lbf, N m->lbf ft, and the six yaw gains.");

static PyObject *motor6(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 7) {
        PyErr_Format(PyExc_TypeError, "motor6: 7 arguments expected, got %zd", nargs);
        return NULL;
    }
    double cmd[6], w[6], k[13];
    PyObject *speeds = args[1], *thrusts = args[2], *setters = args[5];
    if (read_doubles(args[0], cmd, 6, "thrust_cmd_n") < 0 || check_list(speeds, 6, "speeds") < 0
        || check_list(thrusts, 6, "thrusts") < 0 || read_doubles(speeds, w, 6, "speeds") < 0
        || read_doubles(args[3], k, 13, "consts") < 0)
        return NULL;
    if (!PyTuple_Check(setters) || PyTuple_GET_SIZE(setters) != 8) {
        PyErr_SetString(PyExc_TypeError, "setters: a tuple of 8 expected");
        return NULL;
    }
    const double ct = k[0], w_max = k[1], a_up = k[2], a_down = k[3], per_fps = k[4];
    const double n_to_lbf = k[5], nm_to_lbfft = k[6], *yaw_gain = k + 7;

    PyObject *r = PyObject_CallNoArgs(args[4]);
    if (r == NULL)
        return NULL;
    double w_aero = PyFloat_AsDouble(r);
    Py_DECREF(r);
    if (w_aero == -1.0 && PyErr_Occurred())
        return NULL;
    double axial = 1.0 - fabs(w_aero) * per_fps;
    double ct_eff = ct * (axial < 0.0 ? 0.0 : axial);
    double t[6];
    for (int i = 0; i < 6; i++) {
        double x = cmd[i] > 0.0 ? sqrt(cmd[i] / ct) : 0.0;
        x = x > w_max ? w_max : x;
        w[i] += (x - w[i]) * (x > w[i] ? a_up : a_down);
    }
    for (int i = 0; i < 6; i++) {
        if (store(speeds, i, w[i]) < 0)
            return NULL;
    }
    for (int i = 0; i < 6; i++) {
        t[i] = ct_eff * w[i] * w[i];
        if (store(thrusts, i, t[i]) < 0)
            return NULL;
    }
    for (int i = 0; i < 6; i++) {
        if (call_with(PyTuple_GET_ITEM(setters, i), t[i] * n_to_lbf) < 0)
            return NULL;
    }
    double yaw = 0.0, speed_sum = 0.0;
    for (int i = 0; i < 6; i++)
        yaw = yaw + yaw_gain[i] * t[i];
    for (int i = 0; i < 6; i++)
        speed_sum = speed_sum + w[i];
    if (call_with(PyTuple_GET_ITEM(setters, 6), yaw * nm_to_lbfft) < 0
        || call_with(PyTuple_GET_ITEM(setters, 7), speed_sum) < 0)
        return NULL;
    r = PyObject_CallNoArgs(args[6]);
    if (r == NULL)
        return NULL;
    Py_DECREF(r);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"rate_mix6", (PyCFunction)(void (*)(void))rate_mix6, METH_FASTCALL, rate_mix6_doc},
    {"motor6", (PyCFunction)(void (*)(void))motor6, METH_FASTCALL, motor6_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "sim_bridge._hotloop",
    "The simulator's per-physics-step kernels, compiled (see sim_bridge/hotloop.py).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__hotloop(void)
{
    return PyModule_Create(&module);
}

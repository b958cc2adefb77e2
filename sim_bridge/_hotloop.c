/* The simulator's per-step kernels, compiled (issue 17).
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
 *   unit_quat  <->  unit_quat_from_euler          (sim_bridge/jsbsim_model.py):
 *                   ZYX Euler angles -> unit quaternion, for the attitude loop (200 Hz).
 *   attitude_p <->  Cascade.update_attitude_python (sim_bridge/control/cascade.py) with
 *                   attitude_p_rates              (sim_bridge/control/attitude_control.py):
 *                   PX4's quaternion attitude P law, yaw feed-forward, rate limits (200 Hz).
 *   position_update (in _hotloop_outer.c) <-> Cascade.update_position_python: PX4's position
 *                   and velocity control and the attitude of the thrust (100 Hz);
 *   hover_thrust_fuse (in _hotloop_outer.c) <-> HoverThrustEstimator.update's in-air step,
 *                   PX4's hover-thrust filter (100 Hz).
 *
 * Built with -ffp-contract=off: no fused multiply-add, so every product is rounded as Python
 * rounds it; cos, sin, acos, asin and sqrt are the C library's, which Python's math module
 * calls too. Units are those of the Python twins (rad, rad/s, N, N m, lbf, lbf ft).
 */
#include "_hotloop.h"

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
    if (nargs_ok("rate_mix6", nargs, 15) < 0)
        return NULL;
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
    if (nargs_ok("motor6", nargs, 7) < 0)
        return NULL;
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

PyDoc_STRVAR(unit_quat_doc,
"unit_quat(roll, pitch, yaw) -> (w, x, y, z)\n\n"
"Unit quaternion, body FRD -> NED, of ZYX Euler angles [rad] (identity when the norm is\n"
"below 1e-12); ValueError for an infinite angle, as Python's math.cos.");

static PyObject *unit_quat(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs_ok("unit_quat", nargs, 3) < 0)
        return NULL;
    double roll, pitch, yaw;
    if (as_double(args[0], &roll) < 0 || as_double(args[1], &pitch) < 0
        || as_double(args[2], &yaw) < 0)
        return NULL;
    double hr = 0.5 * roll, hp = 0.5 * pitch, hy = 0.5 * yaw;
    if (finite_angle(hr) < 0 || finite_angle(hp) < 0 || finite_angle(hy) < 0)
        return NULL;
    double cr = cos(hr), sr = sin(hr), cp = cos(hp), sp = sin(hp), cy = cos(hy), sy = sin(hy);
    double q[4];
    q[0] = cr * cp * cy + sr * sp * sy;
    q[1] = sr * cp * cy - cr * sp * sy;
    q[2] = cr * sp * cy + sr * cp * sy;
    q[3] = cr * cp * sy - sr * sp * cy;
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (n < 1e-12) {
        const double identity[4] = {1.0, 0.0, 0.0, 0.0};
        return tuple_of(identity, 4);
    }
    for (int i = 0; i < 4; i++)
        q[i] = q[i] / n;
    return tuple_of(q, 4);
}

PyDoc_STRVAR(attitude_p_doc,
"attitude_p(q, q_sp, yaw_rate_ff, att_p, yaw_weight, rate_max) -> (p, q, r)\n\n"
"PX4's quaternion attitude P law: body rate setpoint [rad/s] turning q onto q_sp (w, x, y, z;\n"
"body FRD -> NED) with roll/pitch priority (att_p: 3 gains [1/s]; yaw_weight in [0, 1]), plus\n"
"the yaw-rate feed-forward [rad/s] about the world z axis, limited to rate_max (3, rad/s).");

static PyObject *attitude_p(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs_ok("attitude_p", nargs, 6) < 0)
        return NULL;
    double q[4], d[4], kp[3], lim[3], ff, yw;
    if (read_doubles(args[0], q, 4, "q") < 0 || read_doubles(args[1], d, 4, "q_sp") < 0
        || as_double(args[2], &ff) < 0 || read_doubles(args[3], kp, 3, "att_p") < 0
        || as_double(args[4], &yw) < 0 || read_doubles(args[5], lim, 3, "rate_max") < 0)
        return NULL;
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double dw = d[0], dx = d[1], dy = d[2], dz = d[3];
    /* the shortest rotation of the body z axis onto the target's (reduced attitude) */
    double ezx = 2.0 * (x * z + w * y), ezy = 2.0 * (y * z - w * x);
    double ezz = w * w - x * x - y * y + z * z;
    double edx = 2.0 * (dx * dz + dw * dy), edy = 2.0 * (dy * dz - dw * dx);
    double edz = dw * dw - dx * dx - dy * dy + dz * dz;
    double cw = 1.0 + ezx * edx + ezy * edy + ezz * edz;
    double cx = ezy * edz - ezz * edy, cy = ezz * edx - ezx * edz, cz = ezx * edy - ezy * edx;
    double nrm = sqrt(cw * cw + cx * cx + cy * cy + cz * cz);
    double rw, rx, ry, rz;
    if (nrm < 1e-9 || fabs(cx / nrm) > 1.0 - 1e-5 || fabs(cy / nrm) > 1.0 - 1e-5) {
        rw = dw; rx = dx; ry = dy; rz = dz;
    } else {
        cw = cw / nrm; cx = cx / nrm; cy = cy / nrm; cz = cz / nrm;
        rw = cw * w - cx * x - cy * y - cz * z;
        rx = cw * x + cx * w + cy * z - cz * y;
        ry = cw * y - cx * z + cy * w + cz * x;
        rz = cw * z + cx * y - cy * x + cz * w;
    }
    /* the remaining rotation about z, scaled by the yaw weight */
    double mw = rw * dw + rx * dx + ry * dy + rz * dz;
    double mz = rw * dz - rx * dy + ry * dx - rz * dw;
    if (mw < 0.0) {
        mw = -mw; mz = -mz;
    }
    mw = mw > 1.0 ? 1.0 : mw;
    mz = mz < -1.0 ? -1.0 : (mz > 1.0 ? 1.0 : mz);
    double pw = cos(yw * acos(mw)), pz = sin(yw * asin(mz));
    double qw = rw * pw - rz * pz, qx = rx * pw + ry * pz;
    double qy = ry * pw - rx * pz, qz = rz * pw + rw * pz;
    /* the error quaternion q^-1 * q_target times the gains (yaw's divided by the weight) */
    double ew = w * qw + x * qx + y * qy + z * qz;
    double ex = w * qx - x * qw - y * qz + z * qy;
    double ey = w * qy + x * qz - y * qw - z * qx;
    double ez = w * qz - x * qy + y * qx - z * qw;
    double sgn = ew >= 0.0 ? 2.0 : -2.0;
    double kz = yw > 1e-4 ? kp[2] / yw : kp[2];
    double r[3] = {sgn * ex * kp[0], sgn * ey * kp[1], sgn * ez * kz};
    if (ff != 0.0) {
        r[0] += 2.0 * (x * z - w * y) * ff;
        r[1] += 2.0 * (y * z + w * x) * ff;
        r[2] += (w * w - x * x - y * y + z * z) * ff;
    }
    for (int i = 0; i < 3; i++)
        r[i] = clamp_sym(r[i], lim[i]);
    return tuple_of(r, 3);
}

static PyMethodDef methods[] = {
    {"rate_mix6", (PyCFunction)(void (*)(void))rate_mix6, METH_FASTCALL, rate_mix6_doc},
    {"motor6", (PyCFunction)(void (*)(void))motor6, METH_FASTCALL, motor6_doc},
    {"unit_quat", (PyCFunction)(void (*)(void))unit_quat, METH_FASTCALL, unit_quat_doc},
    {"attitude_p", (PyCFunction)(void (*)(void))attitude_p, METH_FASTCALL, attitude_p_doc},
    {"position_update", (PyCFunction)(void (*)(void))position_update, METH_FASTCALL,
     position_update_doc},
    {"hover_thrust_fuse", (PyCFunction)(void (*)(void))hover_thrust_fuse, METH_FASTCALL,
     hover_thrust_fuse_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "sim_bridge._hotloop",
    "The simulator's per-physics-step kernels, compiled (see sim_bridge/hotloop.py).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__hotloop(void)
{
    if (outer_init() < 0)
        return NULL;
    return PyModule_Create(&module);
}

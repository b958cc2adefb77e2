/* The outer loop's kernels, compiled (issue 17): part of the module sim_bridge._hotloop.
 *
 *   position_update <-> Cascade.update_position_python (sim_bridge/control/cascade.py) in the
 *                       common case: the velocity-derivative filter, then
 *                       PositionControl.update_checked with _acc_to_thrust
 *                       (sim_bridge/control/position_control.py; constrain_xy and limit_tilt of
 *                       control_math.py), then the attitude setpoint of the thrust vector
 *                       (contract/frames.py attitude_from_body_z, quat_from_dcm_columns,
 *                       quat_normalize). 100 Hz in the simulator.
 *
 *   hover_thrust_fuse <-> the in-air step of HoverThrustEstimator.update
 *                       (sim_bridge/control/hover_thrust_estimator.py): the prediction, the
 *                       noise scale and ZeroOrderHoverThrustEkf.fuse_acc_z. 100 Hz.
 *
 * The same floating-point operations in the same order as the Python, so the same bits
 * (tests/test_sim_hotloop_compiled.py). math.hypot is CPython's own algorithm, not the C
 * library's hypot, so it is called through Python. Whatever the common case does not cover
 * (a position or velocity setpoint that is not three numbers, a sum that is not finite, a
 * division Python would refuse, an infinite angle, a thrust that comes out non-finite) makes
 * the kernel return None having changed nothing: the caller then runs the Python reference,
 * which gives its result or raises its error.
 */
#include "_hotloop.h"

#define G_M_S2 9.80665

static PyObject *math_hypot = NULL; /* math.hypot, taken at module init */

int outer_init(void)
{
    PyObject *math = PyImport_ImportModule("math");
    if (math == NULL)
        return -1;
    math_hypot = PyObject_GetAttrString(math, "hypot");
    Py_DECREF(math);
    return math_hypot == NULL ? -1 : 0;
}

/* *out = math.hypot(a, b); -1 with an exception set on failure. */
static int hypot_py(double a, double b, double *out)
{
    PyObject *fa = PyFloat_FromDouble(a), *fb = PyFloat_FromDouble(b);
    PyObject *r = NULL;
    if (fa != NULL && fb != NULL) {
        PyObject *argv[2] = {fa, fb};
        r = PyObject_Vectorcall(math_hypot, argv, 2, NULL);
    }
    Py_XDECREF(fa);
    Py_XDECREF(fb);
    if (r == NULL)
        return -1;
    *out = PyFloat_AsDouble(r);
    Py_DECREF(r);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* Exactly n floats (Python floats or their subclasses), or for a setpoint (`ints`) floats
 * and ints, which float() converts exactly as PyLong_AsDouble does. 1: read; 0: anything else
 * (None items, which the Python turns into NaN, included), no exception left set. The common
 * case is floats: an int state or gain would compare and add exactly in Python. */
static int read_n(PyObject *seq, double *out, Py_ssize_t n, int ints)
{
    PyObject *fast = PySequence_Fast(seq, "vector");
    if (fast == NULL) {
        PyErr_Clear();
        return 0;
    }
    int ok = PySequence_Fast_GET_SIZE(fast) == n;
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; ok && i < n; i++) {
        if (PyFloat_Check(items[i])) {
            out[i] = PyFloat_AS_DOUBLE(items[i]);
        } else if (ints && PyLong_Check(items[i])) {
            out[i] = PyLong_AsDouble(items[i]);
            if (out[i] == -1.0 && PyErr_Occurred()) {
                PyErr_Clear(); /* too large for a float: Python raises it */
                ok = 0;
            }
        } else {
            ok = 0;
        }
    }
    Py_DECREF(fast);
    return ok;
}

/* A float argument; 1: read, 0: not a float. */
static int read_f(PyObject *obj, double *out)
{
    if (!PyFloat_Check(obj))
        return 0;
    *out = PyFloat_AS_DOUBLE(obj);
    return 1;
}

/* constrain_xy((v0x, v0y), (v1x, v1y), vmax) into out; 1 done, 0 a division by zero (Python
 * raises), -1 an error from math.hypot. */
static int constrain_xy(double v0x, double v0y, double v1x, double v1y, double vmax,
                        double *out)
{
    double sx = v0x + v1x, sy = v0y + v1y, h, n0, n1;
    if (hypot_py(sx, sy, &h) < 0)
        return -1;
    if (h <= vmax) {
        out[0] = sx;
        out[1] = sy;
        return 1;
    }
    if (hypot_py(v0x, v0y, &n0) < 0)
        return -1;
    int same = 0;
    if (!(n0 >= vmax)) {
        if (hypot_py(v1x - v0x, v1y - v0y, &h) < 0)
            return -1;
        same = h < 0.001;
    }
    if (n0 >= vmax || same) {
        if (n0 == 0.0)
            return 0;
        out[0] = v0x / n0 * vmax;
        out[1] = v0y / n0 * vmax;
        return 1;
    }
    if (hypot_py(v1x, v1y, &n1) < 0)
        return -1;
    if (n1 == 0.0)
        return 0;
    if (n0 < 0.001) {
        out[0] = v1x / n1 * vmax;
        out[1] = v1y / n1 * vmax;
        return 1;
    }
    double ux = v1x / n1, uy = v1y / n1;
    double m = ux * v0x + uy * v0y;
    double c = n0 * n0 - vmax * vmax;
    double x = m * m - c;
    if (x < 0.0)
        return 0; /* math.sqrt: domain error */
    double s = -m + sqrt(x);
    out[0] = v0x + ux * s;
    out[1] = v0y + uy * s;
    return 1;
}

/* limit_tilt(b, (0, 0, 1), max_angle) in place; 0 where Python's math.cos would refuse. */
static int limit_tilt_up(double *b, double max_angle)
{
    double dot = b[0] * 0.0 + b[1] * 0.0 + b[2] * 1.0;
    dot = dot < -1.0 ? -1.0 : (dot > 1.0 ? 1.0 : dot);
    double angle = acos(dot);
    if (angle <= max_angle)
        return 1;
    if (isinf(max_angle))
        return 0;
    double rx = b[0] - dot * 0.0, ry = b[1] - dot * 0.0, rz = b[2] - dot * 1.0;
    double n = sqrt(rx * rx + ry * ry + rz * rz);
    if (n < 1e-9) {
        rx = 1.0; ry = 0.0; rz = 0.0;
        n = 1.0;
    }
    rx = rx / n; ry = ry / n; rz = rz / n;
    double c = cos(max_angle), s = sin(max_angle);
    b[0] = c * 0.0 + s * rx;
    b[1] = c * 0.0 + s * ry;
    b[2] = c * 1.0 + s * rz;
    return 1;
}

/* attitude_from_body_z(z, yaw) -> q (w, x, y, z); 0 where Python would raise. */
static int attitude_of_body_z(const double *z, double yaw, double *q)
{
    if (isinf(yaw))
        return 0;
    double zx = z[0], zy = z[1], zz = z[2];
    double yx = -sin(yaw), yy = cos(yaw);
    double bxx = yy * zz, bxy = -yx * zz, bxz = yx * zy - yy * zx;
    if (zz < 0.0) {
        bxx = -bxx; bxy = -bxy; bxz = -bxz;
    }
    double n = sqrt(bxx * bxx + bxy * bxy + bxz * bxz);
    if (n < 1e-9) {
        bxx = 0.0; bxy = 0.0; bxz = 1.0;
        n = 1.0;
    }
    bxx = bxx / n; bxy = bxy / n; bxz = bxz / n;
    double byx = zy * bxz - zz * bxy, byy = zz * bxx - zx * bxz, byz = zx * bxy - zy * bxx;
    /* quat_from_dcm_columns((bxx, bxy, bxz), (byx, byy, byz), (zx, zy, zz)) */
    double r00 = bxx, r10 = bxy, r20 = bxz, r01 = byx, r11 = byy, r21 = byz;
    double r02 = zx, r12 = zy, r22 = zz;
    double tr = r00 + r11 + r22, x, s;
    if (tr > 0.0) {
        x = tr + 1.0;
    } else if (r00 > r11 && r00 > r22) {
        x = 1.0 + r00 - r11 - r22;
    } else if (r11 > r22) {
        x = 1.0 + r11 - r00 - r22;
    } else {
        x = 1.0 + r22 - r00 - r11;
    }
    if (x < 0.0)
        return 0; /* math.sqrt: domain error */
    s = sqrt(x) * 2.0;
    if (s == 0.0)
        return 0; /* ZeroDivisionError */
    if (tr > 0.0) {
        q[0] = 0.25 * s; q[1] = (r21 - r12) / s; q[2] = (r02 - r20) / s; q[3] = (r10 - r01) / s;
    } else if (r00 > r11 && r00 > r22) {
        q[0] = (r21 - r12) / s; q[1] = 0.25 * s; q[2] = (r01 + r10) / s; q[3] = (r02 + r20) / s;
    } else if (r11 > r22) {
        q[0] = (r02 - r20) / s; q[1] = (r01 + r10) / s; q[2] = 0.25 * s; q[3] = (r12 + r21) / s;
    } else {
        q[0] = (r10 - r01) / s; q[1] = (r02 + r20) / s; q[2] = (r12 + r21) / s; q[3] = 0.25 * s;
    }
    if (q[0] < 0.0) {
        for (int i = 0; i < 4; i++)
            q[i] = -q[i];
    }
    /* quat_normalize */
    double qn = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (qn < 1e-12) {
        q[0] = 1.0; q[1] = 0.0; q[2] = 0.0; q[3] = 0.0;
    } else {
        for (int i = 0; i < 4; i++)
            q[i] = q[i] / qn;
    }
    return 1;
}

const char position_update_doc[] =
"position_update(dt_s, alpha, prev_vel, pos, vel, vel_dot, pos_sp, vel_sp, yaw, hover,\n"
"                pos_p, vel_p, vel_i, vel_d, vel_max_xy, vel_max_up, vel_max_down,\n"
"                tilt_max, thr_min, thr_max, thr_xy_margin, vel_int)\n"
"    -> (pos_sp, vel_sp, acc_sp, thr_sp, q_sp, collective) | None\n\n"
"One step of PX4's position and velocity control and the attitude of its thrust (NED: m,\n"
"m/s, m/s^2; thrust normalised; yaw rad): Cascade.update_position_python when the setpoint is\n"
"a position and/or a velocity of three finite numbers each (pos_sp or vel_sp may be None, not\n"
"both), without an acceleration setpoint, and the states are finite. vel_dot (the filtered\n"
"velocity derivative, with alpha when prev_vel is not None and dt_s > 0) and vel_int (the\n"
"velocity integrators) are updated in place. None, with nothing changed, outside that case\n"
"or where a result would not be finite: run the Python then.";

PyObject *position_update(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs_ok("position_update", nargs, 22) < 0)
        return NULL;
    PyObject *vd_list = args[5], *vi_list = args[21];
    if (check_list(vd_list, 3, "vel_dot") < 0 || check_list(vi_list, 3, "vel_int") < 0)
        return NULL;
    double dt, alpha, yaw, hover, vmax_xy, vmax_up, vmax_down, tilt_max, thr_min, thr_max;
    double margin;
    double pos[3], vel[3], vd[3], vi[3], kp[3], vp[3], ki[3], kd[3], prev[3], ps[3], vs[3];
    int has_prev = args[2] != Py_None, has_ps = args[6] != Py_None, has_vs = args[7] != Py_None;
    if (!(has_ps || has_vs) || !read_f(args[0], &dt) || !read_f(args[1], &alpha)
        || !read_f(args[8], &yaw) || !read_f(args[9], &hover) || !read_f(args[14], &vmax_xy)
        || !read_f(args[15], &vmax_up) || !read_f(args[16], &vmax_down)
        || !read_f(args[17], &tilt_max) || !read_f(args[18], &thr_min)
        || !read_f(args[19], &thr_max) || !read_f(args[20], &margin)
        || !read_n(args[3], pos, 3, 0) || !read_n(args[4], vel, 3, 0)
        || !read_n(vd_list, vd, 3, 0) || !read_n(vi_list, vi, 3, 0)
        || !read_n(args[10], kp, 3, 0) || !read_n(args[11], vp, 3, 0)
        || !read_n(args[12], ki, 3, 0) || !read_n(args[13], kd, 3, 0)
        || (has_prev && !read_n(args[2], prev, 3, 0))
        || (has_ps && !read_n(args[6], ps, 3, 1)) || (has_vs && !read_n(args[7], vs, 3, 1)))
        Py_RETURN_NONE;

    /* the velocity derivative for the D term (low-passed finite difference) */
    if (has_prev && dt > 0.0) {
        for (int i = 0; i < 3; i++)
            vd[i] = vd[i] + alpha * ((vel[i] - prev[i]) / dt - vd[i]);
    }
    /* the common case: what Cascade.update_position hands to update_checked */
    if (!((!has_ps || (isfinite(ps[0] + ps[1] + ps[2]) && isfinite(pos[0] + pos[1] + pos[2])))
          && (!has_vs || isfinite(vs[0] + vs[1] + vs[2]))
          && isfinite(vel[0] + vel[1] + vel[2]) && isfinite(vd[0] + vd[1] + vd[2])))
        Py_RETURN_NONE;

    /* update_checked: position P, the velocity setpoint and its limits */
    double c0 = 0.0, c1 = 0.0, c2 = 0.0, v0, v1, v2;
    if (has_ps) {
        c0 = kp[0] * (ps[0] - pos[0]);
        c1 = kp[1] * (ps[1] - pos[1]);
        c2 = kp[2] * (ps[2] - pos[2]);
        if (has_vs) {
            v0 = vs[0] + c0; v1 = vs[1] + c1; v2 = vs[2] + c2;
        } else {
            v0 = c0; v1 = c1; v2 = c2;
        }
        if (!isfinite(c0 + c1 + c2))
            Py_RETURN_NONE;
    } else {
        v0 = vs[0]; v1 = vs[1]; v2 = vs[2];
    }
    if (!isfinite(v0 + v1 + v2))
        Py_RETURN_NONE;
    double xy[2];
    int r = constrain_xy(c0, c1, v0 - c0, v1 - c1, vmax_xy, xy);
    if (r < 0)
        return NULL;
    if (r == 0)
        Py_RETURN_NONE;
    v0 = xy[0];
    v1 = xy[1];
    double lo = -vmax_up, hi = vmax_down;
    v2 = lo > v2 ? lo : v2;
    v2 = hi < v2 ? hi : v2;
    double e0 = v0 - vel[0], e1 = v1 - vel[1], e2 = v2 - vel[2];
    double ax = vp[0] * e0 + vi[0] - kd[0] * vd[0];
    double ay = vp[1] * e1 + vi[1] - kd[1] * vd[1];
    double az = vp[2] * e2 + vi[2] - kd[2] * vd[2];
    if (!isfinite(ax + ay + az))
        Py_RETURN_NONE;

    /* _acc_to_thrust: acceleration -> thrust with the limits */
    double n = sqrt(ax * ax + ay * ay + G_M_S2 * G_M_S2);
    double bz[3] = {-ax / n, -ay / n, G_M_S2 / n};
    if (!limit_tilt_up(bz, tilt_max))
        Py_RETURN_NONE;
    double thrust_ned_z = az * (hover / G_M_S2) - hover;
    if (bz[2] == 0.0 || hover == 0.0)
        Py_RETURN_NONE; /* ZeroDivisionError in Python */
    double collective = thrust_ned_z / bz[2];
    double lim = -thr_min;
    collective = lim < collective ? lim : collective;
    double tx = bz[0] * collective, ty = bz[1] * collective, tz = bz[2] * collective;
    /* vertical anti-windup at the thrust limits */
    if ((tz >= -thr_min && e2 >= 0.0) || (tz <= -thr_max && e2 <= 0.0))
        e2 = 0.0;
    /* vertical priority keeping a horizontal margin */
    double txy;
    if (hypot_py(tx, ty, &txy) < 0)
        return NULL;
    double thr_max2 = thr_max * thr_max;
    margin = margin < txy ? margin : txy;
    double x = thr_max2 - margin * margin;
    lim = -sqrt(x < 0.0 ? 0.0 : x);
    tz = lim > tz ? lim : tz;
    x = thr_max2 - tz * tz;
    double txy_max = sqrt(x < 0.0 ? 0.0 : x);
    if (txy > txy_max && txy > 0.0) {
        tx = tx / txy * txy_max;
        ty = ty / txy * txy_max;
    }
    /* horizontal tracking anti-reset windup towards the achievable acceleration */
    double scale = G_M_S2 / hover;
    double px = tx * scale, py = ty * scale;
    if (ax * ax + ay * ay > px * px + py * py) {
        double arw = vp[0] > 0.0 ? 2.0 / vp[0] : 0.0;
        e0 -= arw * (ax - px);
        e1 -= arw * (ay - py);
    }
    double nvi[3];
    nvi[0] = vi[0] + ki[0] * e0 * dt;
    nvi[1] = vi[1] + ki[1] * e1 * dt;
    nvi[2] = vi[2] + ki[2] * e2 * dt;
    x = nvi[2];
    x = x < -G_M_S2 ? -G_M_S2 : x;
    nvi[2] = x > G_M_S2 ? G_M_S2 : x;
    if (!(isfinite(ax) && isfinite(ay) && isfinite(az) && isfinite(tx) && isfinite(ty)
          && isfinite(tz)))
        Py_RETURN_NONE; /* the Python flies PX4's failsafe setpoint then */

    /* the attitude of the thrust vector, and the collective */
    double tn = sqrt(tx * tx + ty * ty + tz * tz), body_z[3] = {0.0, 0.0, 1.0}, q[4];
    if (tn > 1e-9) {
        body_z[0] = -tx / tn;
        body_z[1] = -ty / tn;
        body_z[2] = -tz / tn;
    }
    if (!attitude_of_body_z(body_z, yaw, q))
        Py_RETURN_NONE;

    double pos_sp[3] = {NAN, NAN, NAN}, vel_sp[3] = {v0, v1, v2}, acc_sp[3] = {ax, ay, az};
    double thr[3] = {tx, ty, tz};
    if (has_ps) {
        pos_sp[0] = ps[0]; pos_sp[1] = ps[1]; pos_sp[2] = ps[2];
    }
    PyObject *out = PyTuple_New(6);
    if (out == NULL)
        return NULL;
    PyObject *items[6] = {floats_of(pos_sp, 3, 1), floats_of(vel_sp, 3, 1),
                          floats_of(acc_sp, 3, 1), tuple_of(thr, 3),
                          tuple_of(q, 4), PyFloat_FromDouble(tn)};
    for (int i = 0; i < 6; i++) {
        if (items[i] == NULL) {
            for (int j = 0; j < 6; j++)
                Py_XDECREF(items[j]);
            Py_DECREF(out);
            return NULL;
        }
    }
    for (int i = 0; i < 6; i++)
        PyTuple_SET_ITEM(out, i, items[i]);
    /* commit: nothing was written before this point */
    for (Py_ssize_t i = 0; i < 3; i++) {
        if (store(vd_list, i, vd[i]) < 0 || store(vi_list, i, nvi[i]) < 0) {
            Py_DECREF(out);
            return NULL;
        }
    }
    return out;
}

const char hover_thrust_fuse_doc[] =
"hover_thrust_fuse(dt_s, vel, vz_thr, vxy_thr, acc_z_up, thrust_up, state_var, process_var,\n"
"                  hover_thrust, acc_var, gate, hover_min, hover_max, residual_lpf,\n"
"                  signed_ratio_lpf)\n"
"    -> (state_var, acc_var_scale, hover_thrust, acc_var, residual_lpf, signed_ratio_lpf,\n"
"        innov, innov_var, innov_test_ratio) | None\n\n"
"One step of PX4's hover-thrust filter as HoverThrustEstimator.update runs it in air: the\n"
"prediction, the speed-dependent noise scale (vel: NED m/s; HTE_VZ_THR, HTE_VXY_THR m/s) and\n"
"ZeroOrderHoverThrustEkf.fuse_acc_z of the vertical acceleration [m/s^2, up] for the vertical\n"
"thrust [normalised, up]. All arguments floats (vel three of them); the new filter state\n"
"comes back. None where Python would refuse a division: run the Python then.";

PyObject *hover_thrust_fuse(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs_ok("hover_thrust_fuse", nargs, 15) < 0)
        return NULL;
    double a[15], vel[3];
    for (int i = 0; i < 15; i++) {
        if (i != 1 && !read_f(args[i], &a[i]))
            Py_RETURN_NONE;
    }
    if (!read_n(args[1], vel, 3, 0))
        Py_RETURN_NONE;
    const double dt = a[0], vz_thr = a[2], vxy_thr = a[3], acc_z = a[4], thrust = a[5];
    double p = a[6];
    const double q = a[7];
    double h = a[8], acc_var = a[9];
    const double gate = a[10], h_min = a[11], h_max = a[12];
    double res_lpf = a[13], sig_lpf = a[14];
    /* the prediction (the state is constant, its variance grows) */
    p = p + q * dt * dt;
    /* the measurement noise scaled by the speeds above the thresholds */
    double coeff_z = fabs(vel[2]) - vz_thr + 1.0, speed_xy;
    coeff_z = coeff_z < 1.0 ? 1.0 : coeff_z;
    if (hypot_py(vel[0], vel[1], &speed_xy) < 0)
        return NULL;
    double coeff_xy = speed_xy - vxy_thr + 1.0;
    coeff_xy = coeff_xy < 1.0 ? 1.0 : coeff_xy;
    double scale = coeff_z > coeff_xy ? coeff_z : coeff_xy;
    double acc_var_scale = scale * scale;
    /* fuse_acc_z */
    if (h * h == 0.0 || h == 0.0)
        Py_RETURN_NONE;
    double big_h = -G_M_S2 * thrust / (h * h);
    double r = acc_var * acc_var_scale;
    double innov_var = big_h * p * big_h + r;
    innov_var = r > innov_var ? r : innov_var;
    double innov = acc_z - (G_M_S2 * thrust / h - G_M_S2);
    if (innov_var == 0.0 || gate * gate * innov_var == 0.0)
        Py_RETURN_NONE;
    double gain = p * big_h / innov_var;
    double ratio = innov * innov / (gate * gate * innov_var);
    double residual = innov, x;
    if (ratio < 1.0) {
        x = h + gain * innov;
        h = x < h_min ? h_min : (x > h_max ? h_max : x);
        x = (1.0 - gain * big_h) * p;
        p = x < 1e-10 ? 1e-10 : (x > 1.0 ? 1.0 : x);
        if (h == 0.0)
            Py_RETURN_NONE;
        residual = acc_z - (G_M_S2 * thrust / h - G_M_S2);
    } else if (fabs(sig_lpf) > 0.2) {
        /* rejected for a while: the hover thrust changed (or the filter diverges) */
        p += 1e3 * q * dt * dt;
    }
    if (1.0 + dt == 0.0 || 2.0 + dt == 0.0)
        Py_RETURN_NONE;
    double lpf = dt / (1.0 + dt);
    res_lpf = (1.0 - lpf) * res_lpf + lpf * residual;
    x = innov != 0.0 ? copysign(ratio, innov) : 0.0;
    x = x < -1.0 ? -1.0 : (x > 1.0 ? 1.0 : x);
    sig_lpf = (1.0 - lpf) * sig_lpf + lpf * x;
    double an = dt / (2.0 + dt);
    double res_nb = residual - res_lpf;
    x = (1.0 - an) * acc_var + an * (res_nb * res_nb + big_h * p * big_h);
    acc_var = x < 1.0 ? 1.0 : (x > 400.0 ? 400.0 : x);
    const double out[9] = {p, acc_var_scale, h, acc_var, res_lpf, sig_lpf, innov, innov_var,
                           ratio};
    return tuple_of(out, 9);
}

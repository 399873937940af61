/* kinteach.native._kernels: the per-step control laws of the 1 kHz loop in C.
 *
 * Each kernel is the exact counterpart of a numpy reference implementation in the Python module
 * that uses it (tests/native check the two agree to 1e-12 relative on random inputs); the
 * kernels only remove numpy's per-call overhead (~0.5-1.5 us per small product), which is what
 * the laws cost in Python. No allocation per call: outputs go into arrays the caller owns.
 *
 * Arrays arrive through the buffer protocol as float64 vectors/matrices of any strides (Pinocchio
 * hands out column-major 3x3 views, numpy row-major (6, nv) Jacobians). Shapes are checked;
 * a mismatch raises ValueError naming the argument.
 *
 *   log3(R (3,3), out (3,))                                   rotation log, angle-axis [rad]
 *   log3_of_product(A, B, out)                                 log(A B^T), an orientation error
 *   push_row(J, r0, r1, r2, n0, n1, n2, out)                   n^T J_C of a contact point
 *   symv_add(y, alpha, M, x, x_prev)                           y += alpha M (x - x_prev)
 *   impedance_tau(J, q, qd, p, R, p_d, v_d, R_d, q_rest, g,
 *                 S, D, K_r, D_r, K_n, D_n, lam2, tau, e_p[, lower])
 *                                                           -> 0, or 1 if J J^T + lam2 I
 *                                                               is not positive definite
 *                                                               (lower: the rotation through
 *                                                               the position's null space)
 *   prioritized_solve(terms, damping, rank_tol, qdot)          prioritized IK stack
 *   contact_force(J, o, R, offset, tau_e, damping, p, f, J_C)  contact point and force
 *   tube_errors(frames, k, w, state)                           the tube frames' wrenches
 *   observer_step(M, nle, qd, tau, D, M_prev, qd_prev, r, c, gain, a, kdt, have_prev)
 *                                                              the momentum observer's step
 *   ttc_weights(A_d, X, B_d, target, X_out, w[, thr]) -> active  TTC's weight dynamics
 *   servo_step(g, Kp, Kd, q_d, qdot, q, qd, dt, q_min, q_max, tau, q_d_next)   TTC's servo
 *   clamp_into(raw, limit, tau, ctrl)                          torque limits, into MjData.ctrl
 *   track_error(P, k, p, acc)                                  tracking error statistics
 *   state_ok(q, qd, lo, hi, vlim) -> bool                      the divergence monitor's test
 *   tridiag_solve(a, b, c, d, x)                               a spline's knot slopes
 *   apply_forces(xfrc, site_xpos, site_xmat, xipos, clear, rows, points)   teacher forces
 *   poses_xyzquat(poses, out)                                  frame poses for the log
 *   pack_floats(buf, sid, parts) -> n                          a log record's floats
 *   pack_frames(buf, sid, t, views, refs, ref_Rs) -> n         a /frames record from views
 *
 * and two types that hold views into a Pinocchio Data (built once per run, one call a step):
 *   ContactResolver (_contact_resolve.c)   the estimator's contact link, point and force
 *   TTCCore (_ttc_core.c)                  TTC's tasks, stacks, blend and speed limit
 *
 * Built by hatch_build.py at install time; kinteach.native falls back to the numpy laws when
 * this extension is missing.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_22_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define NV_MAX 64 /* joints a kernel accepts (stack buffers); more raises ValueError */

typedef struct {
    double *p;
    Py_ssize_t s0, s1; /* strides in elements */
    Py_ssize_t n0, n1;
} view;

#define V1(v, i) ((v).p[(i) * (v).s0])
#define V2(v, i, j) ((v).p[(i) * (v).s0 + (j) * (v).s1])

/* Acquire a float64 buffer of ndim 1 (n0) or 2 (n0, n1); n < 0: any length. */
static int get_view(PyObject *o, Py_buffer *b, view *v, int ndim, Py_ssize_t n0, Py_ssize_t n1,
                    int writable, const char *name) {
    if (PyArray_Check(o)) { /* numpy's own fields: its buffer export costs ~60 ns per array */
        PyArrayObject *a = (PyArrayObject *)o;
        b->obj = NULL; /* nothing for PyBuffer_Release to release */
        if (writable && !PyArray_ISWRITEABLE(a)) {
            PyErr_Format(PyExc_TypeError, "%s: a float64 array (writable) is required", name);
            return -1;
        }
        if (PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(a) || PyArray_NDIM(a) != ndim) {
            PyErr_Format(PyExc_ValueError, "%s: a float64 array of %d dimension(s) is required",
                         name, ndim);
            return -1;
        }
        const npy_intp *shape = PyArray_DIMS(a), *strides = PyArray_STRIDES(a);
        v->p = (double *)PyArray_DATA(a);
        v->n0 = shape[0];
        v->s0 = strides[0] / 8;
        v->n1 = ndim == 2 ? shape[1] : 1;
        v->s1 = ndim == 2 ? strides[1] / 8 : 0;
        if ((strides[0] % 8) || (ndim == 2 && (strides[1] % 8)) || (n0 >= 0 && v->n0 != n0) ||
            (ndim == 2 && n1 >= 0 && v->n1 != n1)) {
            if (ndim == 2)
                PyErr_Format(PyExc_ValueError, "%s: shape (%zd, %zd) where (%zd, %zd) is required",
                             name, v->n0, v->n1, n0, n1);
            else
                PyErr_Format(PyExc_ValueError, "%s: length %zd where %zd is required", name,
                             v->n0, n0);
            return -1;
        }
        return 0;
    }
    int flags = PyBUF_STRIDES | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, b, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: a float64 array%s is required", name,
                     writable ? " (writable)" : "");
        return -1;
    }
    if (b->itemsize != 8 || (b->format != NULL && strcmp(b->format, "d") != 0) ||
        b->ndim != ndim) {
        PyErr_Format(PyExc_ValueError, "%s: a float64 array of %d dimension(s) is required",
                     name, ndim);
        PyBuffer_Release(b);
        return -1;
    }
    v->p = (double *)b->buf;
    v->n0 = b->shape[0];
    v->s0 = b->strides[0] / 8;
    v->n1 = ndim == 2 ? b->shape[1] : 1;
    v->s1 = ndim == 2 ? b->strides[1] / 8 : 0;
    if ((b->strides[0] % 8) || (ndim == 2 && (b->strides[1] % 8)) || (n0 >= 0 && v->n0 != n0) ||
        (ndim == 2 && n1 >= 0 && v->n1 != n1)) {
        if (ndim == 2)
            PyErr_Format(PyExc_ValueError, "%s: shape (%zd, %zd) where (%zd, %zd) is required",
                         name, v->n0, v->n1, n0, n1);
        else
            PyErr_Format(PyExc_ValueError, "%s: length %zd where %zd is required", name, v->n0,
                         n0);
        PyBuffer_Release(b);
        return -1;
    }
    return 0;
}

static double as_double(PyObject *o, int *bad) {
    double x = PyFloat_AsDouble(o);
    if (x == -1.0 && PyErr_Occurred()) *bad = 1;
    return x;
}

/* ---- rotation log ---------------------------------------------------------------------- */

/* angle and axis of E (3x3 row-major) (orientation.angle_axis_floats) */
static void angle_axis_c(const double E[9], double *theta, double a[3]) {
    const double e00 = E[0], e01 = E[1], e02 = E[2], e10 = E[3], e11 = E[4], e12 = E[5];
    const double e20 = E[6], e21 = E[7], e22 = E[8];
    const double vx = e21 - e12, vy = e02 - e20, vz = e10 - e01;
    double c = 0.5 * (e00 + e11 + e22 - 1.0);
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    const double s2 = sqrt(vx * vx + vy * vy + vz * vz);
    *theta = atan2(0.5 * s2, c);
    if (c > 0.0 || 0.5 * s2 > 1e-3) { /* orientation._SIN_SMALL */
        if (s2 == 0.0) {
            a[0] = a[1] = a[2] = 0.0;
            return;
        }
        a[0] = vx / s2, a[1] = vy / s2, a[2] = vz / s2;
        return;
    }
    const double d[3] = {e00 - c, e11 - c, e22 - c};
    int i = 0;
    if (d[1] > d[i]) i = 1; /* max(range(3), key=d.__getitem__): the first of equal maxima */
    if (d[2] > d[i]) i = 2;
    const double B[3][3] = {{e00 - c, 0.5 * (e01 + e10), 0.5 * (e02 + e20)},
                            {0.5 * (e01 + e10), e11 - c, 0.5 * (e12 + e21)},
                            {0.5 * (e02 + e20), 0.5 * (e12 + e21), e22 - c}};
    double ax = B[i][0], ay = B[i][1], az = B[i][2];
    if (ax * vx + ay * vy + az * vz < 0.0) ax = -ax, ay = -ay, az = -az;
    const double n = sqrt(ax * ax + ay * ay + az * az);
    a[0] = ax / n, a[1] = ay / n, a[2] = az / n;
}

/* w = log(R) (3,) [rad]: theta a from angle_axis_c (the one form of the rotation log; its
 * numpy twin is orientation.rotation_log). */
static void log3_c(const view R, double w[3]) {
    double E[9], theta, a[3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) E[3 * i + j] = V2(R, i, j);
    angle_axis_c(E, &theta, a);
    w[0] = theta * a[0], w[1] = theta * a[1], w[2] = theta * a[2];
}

static PyObject *py_log3(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "log3(R, out) takes 2 arguments");
        return NULL;
    }
    Py_buffer bR, bo;
    view R, o;
    if (get_view(args[0], &bR, &R, 2, 3, 3, 0, "R") < 0) return NULL;
    if (get_view(args[1], &bo, &o, 1, 3, -1, 1, "out") < 0) {
        PyBuffer_Release(&bR);
        return NULL;
    }
    double w[3];
    log3_c(R, w);
    V1(o, 0) = w[0], V1(o, 1) = w[1], V1(o, 2) = w[2];
    PyBuffer_Release(&bR);
    PyBuffer_Release(&bo);
    Py_RETURN_NONE;
}

/* log3_of_product(A (3, 3), B (3, 3), out (3,)): out <- log(A B^T) (the orientation error
 * vee(log(R_d R^T)) without forming the product in numpy) */
static PyObject *py_log3_of_product(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "log3_of_product(A, B, out) takes 3 arguments");
        return NULL;
    }
    Py_buffer ba, bb, bo;
    view A, B, o;
    if (get_view(args[0], &ba, &A, 2, 3, 3, 0, "A") < 0) return NULL;
    if (get_view(args[1], &bb, &B, 2, 3, 3, 0, "B") < 0) {
        PyBuffer_Release(&ba);
        return NULL;
    }
    if (get_view(args[2], &bo, &o, 1, 3, -1, 1, "out") < 0) {
        PyBuffer_Release(&ba);
        PyBuffer_Release(&bb);
        return NULL;
    }
    double E[9], w[3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            E[3 * i + j] = V2(A, i, 0) * V2(B, j, 0) + V2(A, i, 1) * V2(B, j, 1) +
                           V2(A, i, 2) * V2(B, j, 2);
    const view Ev = {E, 3, 1, 3, 3};
    log3_c(Ev, w);
    V1(o, 0) = w[0], V1(o, 1) = w[1], V1(o, 2) = w[2];
    PyBuffer_Release(&ba);
    PyBuffer_Release(&bb);
    PyBuffer_Release(&bo);
    Py_RETURN_NONE;
}

/* push_row(J (6, nv), r0, r1, r2, n0, n1, n2, out (1, nv)): out = [n; r x n]^T J, the speed of
 * the point r (world, from the joint's origin) along n per joint velocity (n^T J_C). */
static PyObject *py_push_row(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "push_row(J, r0, r1, r2, n0, n1, n2, out) takes 8 arguments");
        return NULL;
    }
    Py_buffer bj, bo;
    view J, o;
    if (get_view(args[0], &bj, &J, 2, 6, -1, 0, "J") < 0) return NULL;
    if (get_view(args[7], &bo, &o, 2, 1, J.n1, 1, "out") < 0) {
        PyBuffer_Release(&bj);
        return NULL;
    }
    int bad = 0;
    double x[6];
    for (int i = 0; i < 6; i++) x[i] = as_double(args[1 + i], &bad);
    int ok = !bad;
    if (ok) {
        const double rx = x[0], ry = x[1], rz = x[2], n0 = x[3], n1 = x[4], n2 = x[5];
        const double a[6] = {n0, n1, n2, ry * n2 - rz * n1, rz * n0 - rx * n2, rx * n1 - ry * n0};
        for (Py_ssize_t c = 0; c < J.n1; c++) {
            double sum = 0.0;
            for (int k = 0; k < 6; k++) sum += a[k] * V2(J, k, c);
            V2(o, 0, c) = sum;
        }
    }
    PyBuffer_Release(&bj);
    PyBuffer_Release(&bo);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* symv_add(y (nv,), alpha, M (nv, nv), x (nv,), x_prev (nv,)): y += alpha M (x - x_prev), M read
 * from its upper triangle (TTC's acceleration feed-forward M(q) qddot_d). */
static PyObject *py_symv_add(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "symv_add(y, alpha, M, x, x_prev) takes 5 arguments");
        return NULL;
    }
    Py_buffer b[4];
    view y, M, x, xp;
    int got = 0, ok = 0;
    if (get_view(args[0], &b[got], &y, 1, -1, -1, 1, "y") < 0) goto done;
    got++;
    const Py_ssize_t nv = y.n0;
    if (get_view(args[2], &b[got], &M, 2, nv, nv, 0, "M") < 0) goto done;
    got++;
    if (get_view(args[3], &b[got], &x, 1, nv, -1, 0, "x") < 0) goto done;
    got++;
    if (get_view(args[4], &b[got], &xp, 1, nv, -1, 0, "x_prev") < 0) goto done;
    got++;
    int bad = 0;
    const double alpha = as_double(args[1], &bad);
    if (bad) goto done;
    if (nv > NV_MAX) {
        PyErr_Format(PyExc_ValueError, "y: %zd joints; at most %d are allowed", nv, NV_MAX);
        goto done;
    }
    {
        double d[NV_MAX];
        for (Py_ssize_t i = 0; i < nv; i++) d[i] = V1(x, i) - V1(xp, i);
        for (Py_ssize_t i = 0; i < nv; i++) {
            double sum = 0.0;
            for (Py_ssize_t j = 0; j < nv; j++) sum += (j >= i ? V2(M, i, j) : V2(M, j, i)) * d[j];
            V1(y, i) += alpha * sum;
        }
    }
    ok = 1;
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* ---- small SPD solve -------------------------------------------------------------------- */

/* Solve A x = b in place (b <- x) for SPD A (n, n), n <= 6, by Cholesky. 0, or 1 if not PD. */
static int chol_solve6(double A[6][6], double b[6], int n) {
    for (int j = 0; j < n; j++) {
        double d = A[j][j];
        for (int k = 0; k < j; k++) d -= A[j][k] * A[j][k];
        if (!(d > 0.0)) return 1; /* also catches NaN */
        d = sqrt(d);
        A[j][j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = A[i][j];
            for (int k = 0; k < j; k++) s -= A[i][k] * A[j][k];
            A[i][j] = s / d;
        }
    }
    for (int i = 0; i < n; i++) { /* L y = b */
        double s = b[i];
        for (int k = 0; k < i; k++) s -= A[i][k] * b[k];
        b[i] = s / A[i][i];
    }
    for (int i = n - 1; i >= 0; i--) { /* L^T x = y */
        double s = b[i];
        for (int k = i + 1; k < n; k++) s -= A[k][i] * b[k];
        b[i] = s / A[i][i];
    }
    return 0;
}

/* ---- Cartesian impedance ([Saveriano2015] fn. 3 gains, kinteach.control.impedance) ------- */

enum { I_J, I_Q, I_QD, I_P, I_R, I_PD, I_VD, I_RD, I_QREST, I_G, I_TAU, I_EP, I_NBUF };

static PyObject *py_impedance_tau(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char *names[I_NBUF] = {"J",   "q",   "qd",     "p", "R",   "p_d",
                                        "v_d", "R_d", "q_rest", "g", "tau", "e_p"};
    if (nargs != 19 && nargs != 20) {
        PyErr_SetString(PyExc_TypeError,
                        "impedance_tau(J, q, qd, p, R, p_d, v_d, R_d, q_rest, g, S, D, K_r, D_r, "
                        "K_n, D_n, lam2, tau, e_p[, lower]) takes 19 or 20 arguments");
        return NULL;
    }
    const int lower = nargs == 20 ? PyObject_IsTrue(args[19]) : 0;
    if (lower < 0) return NULL;
    Py_buffer b[I_NBUF];
    view v[I_NBUF];
    int got = 0, rc = -1;
    /* q first: it fixes nv */
    PyObject *objs[I_NBUF] = {args[0], args[1], args[2], args[3], args[4], args[5],
                              args[6], args[7], args[8], args[9], args[17], args[18]};
    if (get_view(objs[I_Q], &b[0], &v[I_Q], 1, -1, -1, 0, "q") < 0) return NULL;
    const Py_ssize_t nv = v[I_Q].n0;
    PyBuffer_Release(&b[0]);
    if (nv < 1 || nv > NV_MAX) {
        PyErr_Format(PyExc_ValueError, "q: %zd joints; 1 to %d are allowed", nv, NV_MAX);
        return NULL;
    }
    static const int nd[I_NBUF] = {2, 1, 1, 1, 2, 1, 1, 2, 1, 1, 1, 1};
    const Py_ssize_t n0[I_NBUF] = {6, nv, nv, 3, 3, 3, 3, 3, nv, nv, nv, 3};
    const Py_ssize_t n1[I_NBUF] = {nv, -1, -1, -1, 3, -1, -1, 3, -1, -1, -1, -1};
    for (; got < I_NBUF; got++)
        if (get_view(objs[got], &b[got], &v[got], nd[got], n0[got], n1[got],
                     got == I_TAU || got == I_EP, names[got]) < 0)
            goto done;
    int bad = 0;
    const double S = as_double(args[10], &bad), D = as_double(args[11], &bad);
    const double K_r = as_double(args[12], &bad), D_r = as_double(args[13], &bad);
    const double K_n = as_double(args[14], &bad), D_n = as_double(args[15], &bad);
    const double lam2 = as_double(args[16], &bad);
    if (bad) goto done;
    {
        const view J = v[I_J], q = v[I_Q], qd = v[I_QD], p = v[I_P], R = v[I_R];
        const view p_d = v[I_PD], v_d = v[I_VD], R_d = v[I_RD], q_rest = v[I_QREST];
        const view g = v[I_G], tau = v[I_TAU], e_p = v[I_EP];
        double xd[6], tau0[NV_MAX], y[6], A[6][6], Re[9], e_R[3], z[6];
        for (int k = 0; k < 6; k++) { /* xd = J qd (6,) [v; w] */
            double s = 0.0;
            for (Py_ssize_t i = 0; i < nv; i++) s += V2(J, k, i) * V1(qd, i);
            xd[k] = s;
        }
        for (Py_ssize_t i = 0; i < nv; i++) /* tau0 = K_n (q_rest - q) - D_n qd (nv,) */
            tau0[i] = K_n * (V1(q_rest, i) - V1(q, i)) - D_n * V1(qd, i);
        for (int k = 0; k < 6; k++) { /* A = J J^T + lam2 I (6, 6), y = J tau0 (6,) */
            double s = 0.0;
            for (Py_ssize_t i = 0; i < nv; i++) s += V2(J, k, i) * tau0[i];
            y[k] = s;
            for (int l = 0; l <= k; l++) {
                double a = 0.0;
                for (Py_ssize_t i = 0; i < nv; i++) a += V2(J, k, i) * V2(J, l, i);
                A[k][l] = A[l][k] = a;
            }
            A[k][k] += lam2;
        }
        double A3[6][6], B3[3][3]; /* Jv Jv^T + lam2 I and Jv Jw^T: blocks of A, kept for lower */
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++) A3[i][k] = A[i][k], B3[i][k] = A[i][3 + k];
        const int info = chol_solve6(A, y, 6); /* y = (J J^T + lam2 I)^-1 J tau0 */
        for (int i = 0; i < 3; i++) /* Re = R_d R^T (3, 3), row-major */
            for (int j = 0; j < 3; j++)
                Re[3 * i + j] = V2(R_d, i, 0) * V2(R, j, 0) + V2(R_d, i, 1) * V2(R, j, 1) +
                                V2(R_d, i, 2) * V2(R, j, 2);
        const view Rv = {Re, 3, 1, 3, 3};
        log3_c(Rv, e_R);
        double yp[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
        int info3 = 0;
        if (lower) { /* N_p^T Jw^T m = Jw^T m - Jv^T yp, yp = (Jv Jv^T + lam2 I)^-1 Jv Jw^T m */
            double m[3];
            for (int k = 0; k < 3; k++) m[k] = K_r * e_R[k] - D_r * xd[3 + k];
            for (int i = 0; i < 3; i++) yp[i] = B3[i][0] * m[0] + B3[i][1] * m[1] + B3[i][2] * m[2];
            info3 = chol_solve6(A3, yp, 3);
        }
        for (int k = 0; k < 3; k++) {
            const double e = V1(p_d, k) - V1(p, k); /* e_p (3,) [m] */
            V1(e_p, k) = e;
            z[k] = S * e + D * (V1(v_d, k) - xd[k]) - (info ? NAN : y[k]) - (info3 ? NAN : yp[k]);
            z[3 + k] = K_r * e_R[k] - D_r * xd[3 + k] - (info ? NAN : y[3 + k]);
        }
        for (Py_ssize_t i = 0; i < nv; i++) { /* tau = g + J^T z + tau0 (nv,) [Nm] */
            double s = V1(g, i) + tau0[i];
            double jz = 0.0;
            for (int k = 0; k < 6; k++) jz += V2(J, k, i) * z[k];
            V1(tau, i) = s + jz;
        }
        rc = info;
    }
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (rc < 0) return NULL;
    return PyLong_FromLong(rc);
}

/* ---- prioritized IK (kinteach.control.prioritized) --------------------------------------- */

#define M_MAX 6 /* rows of one task */

/* Thin SVD of Jbar (m, nv) by one-sided Jacobi on the columns of B = Jbar^T (nv, m):
 * B G = W with orthogonal columns, so Jbar = G diag(s) V^T with s_i = |W_i|, V_i = W_i / s_i.
 * Outputs sorted by s descending: s (m,), U (m, m) = G column-permuted, V (m, nv) rows V_i
 * (zero for s_i = 0). Returns 0, or 1 if it did not converge in 60 sweeps.
 * A column whose norm is below 8 eps ||Jbar||_F is rounding noise (a zero singular value of a
 * rank-deficient Jbar): it is not rotated against the others, because rounding keeps it from
 * ever becoming orthogonal to them relative to its own norm (the sweeps would not converge);
 * its singular value is far below any rank tolerance, so it is dropped either way. */
static int svd_jacobi(int m, Py_ssize_t nv, const double *Jbar, double *s, double U[M_MAX][M_MAX],
                      double *V) {
    double W[M_MAX][NV_MAX], G[M_MAX][M_MAX];
    double fro2 = 0.0;
    for (int i = 0; i < m; i++) {
        for (Py_ssize_t c = 0; c < nv; c++) {
            W[i][c] = Jbar[i * nv + c];
            fro2 += W[i][c] * W[i][c];
        }
        for (int j = 0; j < m; j++) G[i][j] = i == j ? 1.0 : 0.0; /* G[row][col] */
    }
    const double noise2 = 64.0 * 4.930380657631324e-32 * fro2; /* (8 eps)^2 ||Jbar||_F^2 */
    int converged = 0;
    for (int sweep = 0; sweep < 60 && !converged; sweep++) {
        converged = 1;
        for (int a = 0; a < m - 1; a++)
            for (int b = a + 1; b < m; b++) {
                double alpha = 0.0, beta = 0.0, gamma = 0.0;
                for (Py_ssize_t c = 0; c < nv; c++) {
                    alpha += W[a][c] * W[a][c];
                    beta += W[b][c] * W[b][c];
                    gamma += W[a][c] * W[b][c];
                }
                if (gamma == 0.0 || fabs(gamma) <= 1e-15 * sqrt(alpha * beta) ||
                    alpha <= noise2 || beta <= noise2)
                    continue;
                converged = 0;
                const double zeta = (beta - alpha) / (2.0 * gamma);
                const double t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                const double cs = 1.0 / sqrt(1.0 + t * t), sn = cs * t;
                for (Py_ssize_t c = 0; c < nv; c++) {
                    const double wa = W[a][c], wb = W[b][c];
                    W[a][c] = cs * wa - sn * wb;
                    W[b][c] = sn * wa + cs * wb;
                }
                for (int i = 0; i < m; i++) {
                    const double ga = G[i][a], gb = G[i][b];
                    G[i][a] = cs * ga - sn * gb;
                    G[i][b] = sn * ga + cs * gb;
                }
            }
    }
    double norm[M_MAX];
    int order[M_MAX];
    for (int i = 0; i < m; i++) {
        double n2 = 0.0;
        for (Py_ssize_t c = 0; c < nv; c++) n2 += W[i][c] * W[i][c];
        norm[i] = sqrt(n2);
        order[i] = i;
    }
    for (int i = 1; i < m; i++) /* insertion sort, descending */
        for (int j = i; j > 0 && norm[order[j]] > norm[order[j - 1]]; j--) {
            const int tmp = order[j];
            order[j] = order[j - 1], order[j - 1] = tmp;
        }
    for (int k = 0; k < m; k++) {
        const int i = order[k];
        s[k] = norm[i];
        for (int r = 0; r < m; r++) U[r][k] = G[r][i];
        for (Py_ssize_t c = 0; c < nv; c++) V[k * nv + c] = norm[i] > 0.0 ? W[i][c] / norm[i] : 0.0;
    }
    return converged ? 0 : 1;
}

/* One level of the recursion (prioritized.prioritized_step): qdot += Jbar^# r, N -= P.
 * Jbar = J N (m, nv), r = xdot - J qdot. N is (nv, nv) row-major, identity when !have_N.
 * Returns 0, or -1 if the SVD did not converge. */
static int prio_level(int m, Py_ssize_t nv, const view J, const view xdot, double *qdot,
                      double *N, int *have_N, double damping, double rank_tol, int project) {
    double Jbar[M_MAX * NV_MAX], r[M_MAX];
    for (int i = 0; i < m; i++) {
        double ri = V1(xdot, i);
        for (Py_ssize_t c = 0; c < nv; c++) ri -= V2(J, i, c) * qdot[c];
        r[i] = ri;
        for (Py_ssize_t c = 0; c < nv; c++) {
            double x;
            if (*have_N) {
                x = 0.0;
                for (Py_ssize_t k = 0; k < nv; k++) x += V2(J, i, k) * N[k * nv + c];
            } else {
                x = V2(J, i, c);
            }
            Jbar[i * nv + c] = x;
        }
    }
    double P[NV_MAX * NV_MAX];
    int rank = 0;
    const double lam2_max = damping * damping;
    if (m == 1) { /* sigma = |jb|, v = jb / sigma */
        double s2 = 0.0;
        for (Py_ssize_t c = 0; c < nv; c++) s2 += Jbar[c] * Jbar[c];
        if (!(s2 < INFINITY)) goto svd; /* NaN / inf: the SVD path (which fails) */
        const double sigma = sqrt(s2);
        if (sigma <= rank_tol * (sigma > 1.0 ? sigma : 1.0)) return 0; /* rank 0 */
        const double lam2 = lam2_max - 0.5 * s2;
        const double g = sigma / (s2 + (lam2 > 0.0 ? lam2 : 0.0));
        const double f = g * r[0] / sigma;
        for (Py_ssize_t c = 0; c < nv; c++) qdot[c] += Jbar[c] * f;
        if (project)
            for (Py_ssize_t a = 0; a < nv; a++)
                for (Py_ssize_t b = 0; b < nv; b++) P[a * nv + b] = Jbar[a] * (Jbar[b] / s2);
        rank = 1;
    } else {
        /* certified Cholesky (prioritized.cholesky_step): A = Jbar Jbar^T = L L^T */
        double A[M_MAX][M_MAX], L[M_MAX][M_MAX], Li[M_MAX][M_MAX];
        double tr = 0.0;
        for (int i = 0; i < m; i++)
            for (int j = 0; j <= i; j++) {
                double a = 0.0;
                for (Py_ssize_t c = 0; c < nv; c++) a += Jbar[i * nv + c] * Jbar[j * nv + c];
                A[i][j] = A[j][i] = a;
            }
        for (int i = 0; i < m; i++) tr += A[i][i];
        int ok = 1;
        for (int j = 0; j < m && ok; j++) {
            double d = A[j][j];
            for (int k = 0; k < j; k++) d -= L[j][k] * L[j][k];
            if (!(d > 0.0)) {
                ok = 0;
                break;
            }
            L[j][j] = sqrt(d);
            for (int i = j + 1; i < m; i++) {
                double x = A[i][j];
                for (int k = 0; k < j; k++) x -= L[i][k] * L[j][k];
                L[i][j] = x / L[j][j];
            }
        }
        if (ok) { /* Li = L^-1, lower triangular */
            double inv_s2 = 0.0;
            for (int j = 0; j < m; j++) {
                Li[j][j] = 1.0 / L[j][j];
                for (int i = j + 1; i < m; i++) {
                    double x = 0.0;
                    for (int k = j; k < i; k++) x -= L[i][k] * Li[k][j];
                    Li[i][j] = x / L[i][i];
                }
            }
            for (int i = 0; i < m; i++)
                for (int j = 0; j <= i; j++) inv_s2 += Li[i][j] * Li[i][j];
            const double floor2 = rank_tol * rank_tol * (tr > 1.0 ? tr : 1.0);
            const double eps2 = 2.0 * lam2_max;
            if (inv_s2 * (eps2 > floor2 ? eps2 : floor2) < 1.0) { /* every sigma exact */
                double Wr[M_MAX * NV_MAX], y[M_MAX];
                for (int i = 0; i < m; i++) {
                    double yi = 0.0;
                    for (int k = 0; k <= i; k++) yi += Li[i][k] * r[k];
                    y[i] = yi;
                    for (Py_ssize_t c = 0; c < nv; c++) {
                        double x = 0.0;
                        for (int k = 0; k <= i; k++) x += Li[i][k] * Jbar[k * nv + c];
                        Wr[i * nv + c] = x;
                    }
                }
                for (Py_ssize_t c = 0; c < nv; c++) {
                    double x = 0.0;
                    for (int i = 0; i < m; i++) x += Wr[i * nv + c] * y[i];
                    qdot[c] += x;
                }
                if (project)
                    for (Py_ssize_t a = 0; a < nv; a++)
                        for (Py_ssize_t b = 0; b <= a; b++) {
                            double x = 0.0;
                            for (int i = 0; i < m; i++) x += Wr[i * nv + a] * Wr[i * nv + b];
                            P[a * nv + b] = P[b * nv + a] = x;
                        }
                rank = m;
                goto projected;
            }
        }
    svd:;
        double sv[M_MAX], U[M_MAX][M_MAX], Vt[M_MAX * NV_MAX];
        if (svd_jacobi(m, nv, Jbar, sv, U, Vt) != 0) return -1;
        const double tol = rank_tol * (sv[0] > 1.0 ? sv[0] : 1.0);
        const double inv_eps2 = 1.0 / (2.0 * lam2_max);
        double coef[M_MAX];
        for (int k = 0; k < m; k++) {
            const double sigma = sv[k];
            if (!(sigma > tol)) break;
            double lam2 = lam2_max * (1.0 - sigma * sigma * inv_eps2);
            const double g = sigma / (sigma * sigma + (lam2 > 0.0 ? lam2 : 0.0));
            double ur = 0.0;
            for (int i = 0; i < m; i++) ur += U[i][k] * r[i];
            coef[k] = g * ur;
            rank = k + 1;
        }
        if (rank == 0) return 0;
        for (Py_ssize_t c = 0; c < nv; c++) {
            double x = 0.0;
            for (int k = 0; k < rank; k++) x += Vt[k * nv + c] * coef[k];
            qdot[c] += x;
        }
        if (project)
            for (Py_ssize_t a = 0; a < nv; a++)
                for (Py_ssize_t b = 0; b <= a; b++) {
                    double x = 0.0;
                    for (int k = 0; k < rank; k++) x += Vt[k * nv + a] * Vt[k * nv + b];
                    P[a * nv + b] = P[b * nv + a] = x;
                }
    }
projected:
    if (project && rank > 0) {
        for (Py_ssize_t a = 0; a < nv; a++)
            for (Py_ssize_t b = 0; b < nv; b++) {
                const double n0 = *have_N ? N[a * nv + b] : (a == b ? 1.0 : 0.0);
                N[a * nv + b] = n0 - P[a * nv + b];
            }
        *have_N = 1;
    }
    return 0;
}

/* prioritized_solve(terms (tuple of (J (m, nv), xdot (m,))), damping, rank_tol, qdot (nv,)):
 * qdot <- the stack's joint velocity (prioritized.prioritized_velocity). */
static PyObject *py_prioritized_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4 || !PyTuple_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError,
                        "prioritized_solve(terms: tuple, damping, rank_tol, qdot) takes 4 "
                        "arguments");
        return NULL;
    }
    int bad = 0;
    const double damping = as_double(args[1], &bad), rank_tol = as_double(args[2], &bad);
    if (bad) return NULL;
    if (!(damping > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "prioritized_solve: damping must be > 0");
        return NULL;
    }
    Py_buffer bq;
    view qv;
    if (get_view(args[3], &bq, &qv, 1, -1, -1, 1, "qdot") < 0) return NULL;
    const Py_ssize_t nv = qv.n0;
    const Py_ssize_t n = PyTuple_GET_SIZE(args[0]);
    int ok = 0;
    double qdot[NV_MAX], N[NV_MAX * NV_MAX];
    int have_N = 0;
    if (nv < 1 || nv > NV_MAX) {
        PyErr_Format(PyExc_ValueError, "qdot: %zd joints; 1 to %d are allowed", nv, NV_MAX);
        goto done;
    }
    for (Py_ssize_t c = 0; c < nv; c++) qdot[c] = 0.0;
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *term = PyTuple_GET_ITEM(args[0], k);
        if (!PyTuple_Check(term) || PyTuple_GET_SIZE(term) != 2) {
            PyErr_SetString(PyExc_ValueError, "prioritized_solve: each term is (J, xdot)");
            goto done;
        }
        Py_buffer bJ, bx;
        view J, x;
        if (get_view(PyTuple_GET_ITEM(term, 0), &bJ, &J, 2, -1, nv, 0, "J") < 0) goto done;
        if (J.n0 < 1 || J.n0 > M_MAX) {
            PyErr_Format(PyExc_ValueError, "J: %zd rows; 1 to %d are allowed", J.n0, M_MAX);
            PyBuffer_Release(&bJ);
            goto done;
        }
        if (get_view(PyTuple_GET_ITEM(term, 1), &bx, &x, 1, J.n0, -1, 0, "xdot") < 0) {
            PyBuffer_Release(&bJ);
            goto done;
        }
        const int rc = prio_level((int)J.n0, nv, J, x, qdot, N, &have_N, damping, rank_tol,
                                  k < n - 1);
        PyBuffer_Release(&bJ);
        PyBuffer_Release(&bx);
        if (rc != 0) {
            PyErr_SetString(PyExc_ArithmeticError, "prioritized_solve: the SVD did not converge");
            goto done;
        }
    }
    for (Py_ssize_t c = 0; c < nv; c++) V1(qv, c) = qdot[c];
    ok = 1;
done:
    PyBuffer_Release(&bq);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* ---- contact force (kinteach.estimation.contact) ------------------------------------------ */

/* f = (J_C J_C^T + damping^2 I)^-1 J_C tau_e (3,) [N] by cofactors (force_from_torque);
 * returns the residual norm |tau_e - J_C^T f| [Nm]. J_C (3, nv) rows in JC. */
static double force_of_jc(double JC[3][NV_MAX], Py_ssize_t nv, const view tau, double damping,
                          double f[3]) {
    double A[3][3], x[3];
    for (int i = 0; i < 3; i++) {
        double xi = 0.0;
        for (Py_ssize_t c = 0; c < nv; c++) xi += JC[i][c] * V1(tau, c);
        x[i] = xi;
        for (int j = i; j < 3; j++) {
            double a = 0.0;
            for (Py_ssize_t c = 0; c < nv; c++) a += JC[i][c] * JC[j][c];
            A[i][j] = A[j][i] = a;
        }
    }
    const double l2 = damping * damping;
    const double a = A[0][0] + l2, bb = A[0][1], cc = A[0][2], e = A[1][1] + l2, ff = A[1][2],
                 ii = A[2][2] + l2;
    const double c00 = e * ii - ff * ff, c01 = ff * cc - bb * ii, c02 = bb * ff - e * cc;
    const double c11 = a * ii - cc * cc, c12 = bb * cc - a * ff, c22 = a * e - bb * bb;
    const double det = a * c00 + bb * c01 + cc * c02;
    f[0] = (c00 * x[0] + c01 * x[1] + c02 * x[2]) / det;
    f[1] = (c01 * x[0] + c11 * x[1] + c12 * x[2]) / det;
    f[2] = (c02 * x[0] + c12 * x[1] + c22 * x[2]) / det;
    double r2 = 0.0;
    for (Py_ssize_t c = 0; c < nv; c++) {
        const double d = V1(tau, c) - (JC[0][c] * f[0] + JC[1][c] * f[1] + JC[2][c] * f[2]);
        r2 += d * d;
    }
    return sqrt(r2);
}

/* contact_force(J (6, nv), o (3,), R (3, 3), offset (3,), tau_e (nv,), damping, p (3,), f (3,),
 *               J_C (3, nv) | None) -> residual:
 * the contact point p = o + R offset (the link end, contact_point), its Jacobian
 * J_C = Jv - [p - o]x Jw from the joint's LOCAL_WORLD_ALIGNED J (point_jacobian), the damped
 * force f = (J_C J_C^T + damping^2 I)^-1 J_C tau_e by cofactors and the residual norm
 * |tau_e - J_C^T f| (force_from_torque). */
static PyObject *py_contact_force(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError,
                        "contact_force(J, o, R, offset, tau_e, damping, p, f, J_C) takes 9 "
                        "arguments");
        return NULL;
    }
    enum { C_J, C_O, C_R, C_OFF, C_TAU, C_P, C_F, C_JC, C_N };
    static const char *names[C_N] = {"J", "o", "R", "offset", "tau_e", "p", "f", "J_C"};
    PyObject *objs[C_N] = {args[0], args[1], args[2], args[3], args[4], args[6], args[7], args[8]};
    Py_buffer b[C_N];
    view v[C_N];
    int held[C_N] = {0};
    double res = -1.0;
    if (get_view(objs[C_TAU], &b[C_TAU], &v[C_TAU], 1, -1, -1, 0, "tau_e") < 0) return NULL;
    held[C_TAU] = 1;
    const Py_ssize_t nv = v[C_TAU].n0;
    const int nd[C_N] = {2, 1, 2, 1, 1, 1, 1, 2};
    const Py_ssize_t n0[C_N] = {6, 3, 3, 3, nv, 3, 3, 3}, n1[C_N] = {nv, -1, 3, -1, -1, -1, -1, nv};
    for (int i = 0; i < C_N; i++) {
        if (i == C_TAU || (i == C_JC && objs[i] == Py_None)) continue;
        if (get_view(objs[i], &b[i], &v[i], nd[i], n0[i], n1[i], i >= C_P, names[i]) < 0) goto done;
        held[i] = 1;
    }
    int bad = 0;
    const double damping = as_double(args[5], &bad);
    if (bad) goto done;
    {
        const view J = v[C_J], o = v[C_O], R = v[C_R], off = v[C_OFF], tau = v[C_TAU];
        double p[3], r[3];
        for (int i = 0; i < 3; i++) {
            p[i] = V2(R, i, 0) * V1(off, 0) + V2(R, i, 1) * V1(off, 1) + V2(R, i, 2) * V1(off, 2) +
                   V1(o, i);
            r[i] = p[i] - V1(o, i);
            V1(v[C_P], i) = p[i];
        }
        /* J_C = Jv - [r]x Jw: row0 = Jv0 - (-rz Jw1 + ry Jw2), row1 = Jv1 - (rz Jw0 - rx Jw2),
         * row2 = Jv2 - (-ry Jw0 + rx Jw1) */
        double JC[3][NV_MAX];
        if (nv > NV_MAX) {
            PyErr_Format(PyExc_ValueError, "tau_e: %zd joints; at most %d are allowed", nv, NV_MAX);
            goto done;
        }
        for (Py_ssize_t c = 0; c < nv; c++) {
            const double w0 = V2(J, 3, c), w1 = V2(J, 4, c), w2 = V2(J, 5, c);
            JC[0][c] = V2(J, 0, c) - (-r[2] * w1 + r[1] * w2);
            JC[1][c] = V2(J, 1, c) - (r[2] * w0 - r[0] * w2);
            JC[2][c] = V2(J, 2, c) - (-r[1] * w0 + r[0] * w1);
        }
        if (held[C_JC])
            for (int i = 0; i < 3; i++)
                for (Py_ssize_t c = 0; c < nv; c++) V2(v[C_JC], i, c) = JC[i][c];
        double f[3];
        res = force_of_jc(JC, nv, tau, damping, f);
        for (int i = 0; i < 3; i++) V1(v[C_F], i) = f[i];
    }
done:
    for (int i = 0; i < C_N; i++)
        if (held[i]) PyBuffer_Release(&b[i]);
    if (res < 0.0) return NULL;
    return PyFloat_FromDouble(res);
}

/* ---- the refinement tube ([Lee2011] eq. 7-10, kinteach.control.tube_wrench) ------------- */

static double logcosh_c(double u) { /* ln cosh u without overflow (stiffness._logcosh) */
    u = fabs(u);
    return u + log1p(exp(-2.0 * u)) - M_LN2;
}

/* (f(x), f(x) / x) of eq. 8 for x >= 0 (the compiled form of kinteach.control.stiffness.tube_force,
 * operation for operation) */
static void tube_force_c(double x, double k0, double kl, double F, double delta, double *f_out,
                         double *g_out) {
    const double u = k0 * x / F;
    double f = F * tanh(u);
    double g = u < 1e-6 ? k0 * (1.0 - u * u / 3.0) : f / x;
    if (x >= delta && x > 0.0) {
        const double wall = F * logcosh_c(kl * (x - delta) / F);
        f += wall;
        g += wall / x;
    }
    *f_out = f, *g_out = g;
}

/* angle and axis of E = R R_d^T from R (3, 3) and row k of R_d9 (K+1, 9)
 * (orientation.error_angle_axis): below pi / 2 from the trace and skew part of E (E_ij = R_i .
 * Rd_j), without forming E; else E is formed and angle_axis_c runs. */
static void error_angle_axis_c(const view R, const view Rd, Py_ssize_t k, double *theta,
                               double a[3]) {
    const double r00 = V2(R, 0, 0), r01 = V2(R, 0, 1), r02 = V2(R, 0, 2);
    const double r10 = V2(R, 1, 0), r11 = V2(R, 1, 1), r12 = V2(R, 1, 2);
    const double r20 = V2(R, 2, 0), r21 = V2(R, 2, 1), r22 = V2(R, 2, 2);
    const double a00 = V2(Rd, k, 0), a01 = V2(Rd, k, 1), a02 = V2(Rd, k, 2);
    const double a10 = V2(Rd, k, 3), a11 = V2(Rd, k, 4), a12 = V2(Rd, k, 5);
    const double a20 = V2(Rd, k, 6), a21 = V2(Rd, k, 7), a22 = V2(Rd, k, 8);
    const double tr = r00 * a00 + r01 * a01 + r02 * a02 + r10 * a10 + r11 * a11 +
                      r12 * a12 + r20 * a20 + r21 * a21 + r22 * a22;
    const double vx = r20 * a10 + r21 * a11 + r22 * a12 - r10 * a20 - r11 * a21 - r12 * a22;
    const double vy = r00 * a20 + r01 * a21 + r02 * a22 - r20 * a00 - r21 * a01 - r22 * a02;
    const double vz = r10 * a00 + r11 * a01 + r12 * a02 - r00 * a10 - r01 * a11 - r02 * a12;
    const double c = 0.5 * (tr - 1.0);
    if (c > 0.0) {
        const double s2 = sqrt(vx * vx + vy * vy + vz * vz);
        *theta = atan2(0.5 * s2, c < 1.0 ? c : 1.0);
        if (s2 > 0.0) a[0] = vx / s2, a[1] = vy / s2, a[2] = vz / s2;
        else a[0] = a[1] = a[2] = 0.0;
        return;
    }
    const double Rr[3][3] = {{r00, r01, r02}, {r10, r11, r12}, {r20, r21, r22}};
    const double Ad[3][3] = {{a00, a01, a02}, {a10, a11, a12}, {a20, a21, a22}};
    double E[9];
    for (int x = 0; x < 3; x++)
        for (int y = 0; y < 3; y++)
            E[3 * x + y] = Rr[x][0] * Ad[y][0] + Rr[x][1] * Ad[y][1] + Rr[x][2] * Ad[y][2];
    angle_axis_c(E, theta, a);
}

/* tube_errors(frames, k, w (6m,), state (m, 10)): each frame i is a tuple
 *   (p (3,), R (3, 3), P_d (K+1, 3), R_d9 (K+1, 9), rad_t (K+1,) | None, gains_t | None,
 *    rad_r (K+1,) | None, gains_r | None), gains = (k0, kl, Fmax);
 * w[6i:6i+6] <- the frame's wrench [g (p - p_d); f(theta) a] (components a frame lacks: 0),
 * state[i] <- [e_t, d_t, dx, dy, dz, theta, ax, ay, az, d_r] (tube_wrench.FrameDeviation; the
 * numpy form is tube_wrench.NumpyFrameErrors, the angle-axis orientation.error_angle_axis). */
static int gains3(PyObject *o, double g[3]) {
    if (!PyTuple_Check(o) || PyTuple_GET_SIZE(o) != 3) {
        PyErr_SetString(PyExc_ValueError, "tube_errors: gains are (k0, kl, Fmax)");
        return -1;
    }
    for (int i = 0; i < 3; i++) {
        g[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(o, i));
        if (g[i] == -1.0 && PyErr_Occurred()) return -1;
    }
    return 0;
}

static PyObject *py_tube_errors(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4 || !PyTuple_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "tube_errors(frames: tuple, k, w, state) takes 4 arguments");
        return NULL;
    }
    const Py_ssize_t m = PyTuple_GET_SIZE(args[0]);
    const Py_ssize_t k = PyLong_AsSsize_t(args[1]);
    if (k == -1 && PyErr_Occurred()) return NULL;
    Py_buffer bw, bs;
    view w, st;
    if (get_view(args[2], &bw, &w, 1, 6 * m, -1, 1, "w") < 0) return NULL;
    if (get_view(args[3], &bs, &st, 2, m, 10, 1, "state") < 0) {
        PyBuffer_Release(&bw);
        return NULL;
    }
    int ok = 1;
    for (Py_ssize_t i = 0; i < m && ok; i++) {
        PyObject *fr = PyTuple_GET_ITEM(args[0], i);
        if (!PyTuple_Check(fr) || PyTuple_GET_SIZE(fr) != 8) {
            PyErr_SetString(PyExc_ValueError, "tube_errors: a frame is an 8-tuple");
            ok = 0;
            break;
        }
        Py_buffer b[6];
        view v[6];
        int held[6] = {0};
        static const char *names[6] = {"p", "R", "P_d", "R_d9", "rad_t", "rad_r"};
        PyObject *objs[6] = {PyTuple_GET_ITEM(fr, 0), PyTuple_GET_ITEM(fr, 1),
                             PyTuple_GET_ITEM(fr, 2), PyTuple_GET_ITEM(fr, 3),
                             PyTuple_GET_ITEM(fr, 4), PyTuple_GET_ITEM(fr, 6)};
        const int nd[6] = {1, 2, 2, 2, 1, 1};
        const Py_ssize_t n0[6] = {3, 3, -1, -1, -1, -1}, n1[6] = {-1, 3, 3, 9, -1, -1};
        PyObject *gt = PyTuple_GET_ITEM(fr, 5), *gr = PyTuple_GET_ITEM(fr, 7);
        const int has_t = gt != Py_None, has_r = gr != Py_None;
        for (int j = 0; j < 6 && ok; j++) {
            if ((j == 4 && !has_t) || (j == 5 && !has_r) || (j == 3 && !has_r) ||
                (j == 2 && !has_t))
                continue;
            if (get_view(objs[j], &b[j], &v[j], nd[j], n0[j], n1[j], 0, names[j]) < 0) ok = 0;
            else held[j] = 1;
        }
        if (ok && ((has_t && (k >= v[2].n0 || k >= v[4].n0)) ||
                   (has_r && (k >= v[3].n0 || k >= v[5].n0)) || k < 0)) {
            PyErr_SetString(PyExc_IndexError, "tube_errors: k beyond a frame's tables");
            ok = 0;
        }
        double g3[3];
        double *wi = NULL;
        (void)wi;
        for (int c = 0; c < 6 && ok; c++) V1(w, 6 * i + c) = 0.0;
        if (ok && has_t && gains3(gt, g3) == 0) {
            const view pv = v[0], P_d = v[2];
            const double dx = V1(pv, 0) - V2(P_d, k, 0), dy = V1(pv, 1) - V2(P_d, k, 1),
                         dz = V1(pv, 2) - V2(P_d, k, 2);
            const double e = sqrt(dx * dx + dy * dy + dz * dz);
            const double d = V1(v[4], k);
            double f, g;
            tube_force_c(e, g3[0], g3[1], g3[2], d, &f, &g);
            V1(w, 6 * i + 0) = g * dx, V1(w, 6 * i + 1) = g * dy, V1(w, 6 * i + 2) = g * dz;
            V2(st, i, 0) = e, V2(st, i, 1) = d;
            V2(st, i, 2) = dx, V2(st, i, 3) = dy, V2(st, i, 4) = dz;
        } else if (ok && has_t) {
            ok = 0;
        }
        if (ok && has_r && gains3(gr, g3) == 0) {
            double th, a[3];
            error_angle_axis_c(v[1], v[3], k, &th, a);
            const double d = V1(v[5], k);
            double f, g;
            tube_force_c(th, g3[0], g3[1], g3[2], d, &f, &g);
            V1(w, 6 * i + 3) = f * a[0], V1(w, 6 * i + 4) = f * a[1], V1(w, 6 * i + 5) = f * a[2];
            V2(st, i, 5) = th, V2(st, i, 6) = a[0], V2(st, i, 7) = a[1], V2(st, i, 8) = a[2];
            V2(st, i, 9) = d;
        } else if (ok && has_r) {
            ok = 0;
        }
        for (int j = 0; j < 6; j++)
            if (held[j]) PyBuffer_Release(&b[j]);
    }
    PyBuffer_Release(&bw);
    PyBuffer_Release(&bs);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* ---- momentum observer (kinteach.estimation.observer) ----------------------------------- */

/* observer_step(M, nle, qd, tau, D | None, M_prev, qd_prev, r, c, gain, a, kdt, have_prev):
 * one step of kinteach.estimation.observer.MomentumObserver, in place:
 *   if have_prev: r <- a r + gain M_prev (qd - qd_prev) - c     (M_prev's upper triangle)
 *   M_prev <- M (upper triangle), qd_prev <- qd, c <- kdt (tau - D qd - nle)
 * M, M_prev (nv, nv); the others (nv,). */
static PyObject *py_observer_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 13) {
        PyErr_SetString(PyExc_TypeError,
                        "observer_step(M, nle, qd, tau, D, M_prev, qd_prev, r, c, gain, a, kdt, "
                        "have_prev) takes 13 arguments");
        return NULL;
    }
    enum { O_M, O_NLE, O_QD, O_TAU, O_D, O_MP, O_QP, O_R, O_C, O_N };
    static const char *names[O_N] = {"M", "nle", "qd", "tau", "D", "M_prev", "qd_prev", "r", "c"};
    Py_buffer b[O_N];
    view v[O_N];
    int held[O_N] = {0};
    int ok = 0;
    if (get_view(args[O_QD], &b[O_QD], &v[O_QD], 1, -1, -1, 0, "qd") < 0) return NULL;
    held[O_QD] = 1;
    const Py_ssize_t nv = v[O_QD].n0;
    if (nv > NV_MAX) {
        PyErr_Format(PyExc_ValueError, "qd: %zd joints; at most %d are allowed", nv, NV_MAX);
        goto done;
    }
    for (int i = 0; i < O_N; i++) {
        if (i == O_QD || (i == O_D && args[i] == Py_None)) continue;
        const int two = i == O_M || i == O_MP;
        const int writable = i == O_MP || i == O_QP || i == O_R || i == O_C;
        if (get_view(args[i], &b[i], &v[i], two ? 2 : 1, nv, two ? nv : -1, writable, names[i]) < 0)
            goto done;
        held[i] = 1;
    }
    int bad = 0;
    const double gain = as_double(args[9], &bad), a = as_double(args[10], &bad);
    const double kdt = as_double(args[11], &bad);
    const int have_prev = PyObject_IsTrue(args[12]);
    if (bad || have_prev < 0) goto done;
    {
        const view M = v[O_M], nle = v[O_NLE], qd = v[O_QD], tau = v[O_TAU], D = v[O_D];
        const view Mp = v[O_MP], qp = v[O_QP], r = v[O_R], c = v[O_C];
        if (have_prev) {
            double dq[NV_MAX], out[NV_MAX];
            for (Py_ssize_t i = 0; i < nv; i++) dq[i] = V1(qd, i) - V1(qp, i);
            for (Py_ssize_t i = 0; i < nv; i++) {
                double sum = 0.0;
                for (Py_ssize_t j = 0; j < nv; j++)
                    sum += (j >= i ? V2(Mp, i, j) : V2(Mp, j, i)) * dq[j];
                out[i] = gain * sum + a * V1(r, i) - V1(c, i);
            }
            for (Py_ssize_t i = 0; i < nv; i++) V1(r, i) = out[i];
        }
        for (Py_ssize_t i = 0; i < nv; i++) {
            for (Py_ssize_t j = i; j < nv; j++) V2(Mp, i, j) = V2(M, i, j);
            const double tk = held[O_D] ? V1(tau, i) - V1(D, i) * V1(qd, i) : V1(tau, i);
            V1(c, i) = kdt * (tk - V1(nle, i));
            V1(qp, i) = V1(qd, i);
        }
        ok = 1;
    }
done:
    for (int i = 0; i < O_N; i++)
        if (held[i]) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* ---- TTC's weights ([Saveriano2015] eq. 2, kinteach.control.ttc) -------------------------- */

/* ttc_weights(A_d (n, n), X (n, l), B_d (n,), target, X_out (n, l), w (l,)[, threshold]):
 * X_out = A_d X, X_out[:, target] += B_d (zero-order hold of w_d = e_target over dt), and
 * w = max(X_out[0], 0) / sum(max(X_out[0], 0)) (TaskTransitionController.step). X_out may be
 * X (the product is formed first). With a threshold, returns the tuple of the j (ascending)
 * with X_out[0, j] > threshold (TaskTransitionController.active), else None. */
static PyObject *py_ttc_weights(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 6 && nargs != 7) {
        PyErr_SetString(PyExc_TypeError,
                        "ttc_weights(A_d, X, B_d, target, X_out, w[, threshold]) takes 6 or 7 "
                        "arguments");
        return NULL;
    }
    double threshold = 0.0;
    if (nargs == 7) {
        int bad_t = 0;
        threshold = as_double(args[6], &bad_t);
        if (bad_t) return NULL;
    }
    PyObject *active = NULL;
    Py_buffer b[5];
    view A, X, B, Xo, w;
    int got = 0, ok = 0;
    if (get_view(args[1], &b[got], &X, 2, -1, -1, 0, "X") < 0) goto done;
    got++;
    const Py_ssize_t n = X.n0, l = X.n1;
    if (get_view(args[0], &b[got], &A, 2, n, n, 0, "A_d") < 0) goto done;
    got++;
    if (get_view(args[2], &b[got], &B, 1, n, -1, 0, "B_d") < 0) goto done;
    got++;
    if (get_view(args[4], &b[got], &Xo, 2, n, l, 1, "X_out") < 0) goto done;
    got++;
    if (get_view(args[5], &b[got], &w, 1, l, -1, 1, "w") < 0) goto done;
    got++;
    const Py_ssize_t target = PyLong_AsSsize_t(args[3]);
    if (target == -1 && PyErr_Occurred()) goto done;
    if (target < 0 || target >= l || n > 8 || l > 64) {
        PyErr_SetString(PyExc_IndexError, "ttc_weights: target or sizes out of range");
        goto done;
    }
    {
        double Y[8][64];
        for (Py_ssize_t i = 0; i < n; i++)
            for (Py_ssize_t j = 0; j < l; j++) {
                double sum = 0.0;
                for (Py_ssize_t k = 0; k < n; k++) sum += V2(A, i, k) * V2(X, k, j);
                Y[i][j] = sum + (j == target ? V1(B, i) : 0.0);
            }
        double total = 0.0;
        for (Py_ssize_t j = 0; j < l; j++) total += Y[0][j] > 0.0 ? Y[0][j] : 0.0;
        for (Py_ssize_t i = 0; i < n; i++)
            for (Py_ssize_t j = 0; j < l; j++) V2(Xo, i, j) = Y[i][j];
        for (Py_ssize_t j = 0; j < l; j++) V1(w, j) = (Y[0][j] > 0.0 ? Y[0][j] : 0.0) / total;
        if (nargs == 7) {
            Py_ssize_t na = 0;
            for (Py_ssize_t j = 0; j < l; j++) na += Y[0][j] > threshold;
            active = PyTuple_New(na);
            if (active == NULL) goto done;
            na = 0;
            for (Py_ssize_t j = 0; j < l; j++)
                if (Y[0][j] > threshold) PyTuple_SET_ITEM(active, na++, PyLong_FromSsize_t(j));
        }
    }
    ok = 1;
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    if (active != NULL) return active;
    Py_RETURN_NONE;
}

/* ---- TTC's joint servo (kinteach.control.position.JointVelocityServo) ---------------------- */

/* servo_step(g, Kp, Kd, q_d, qdot, q, qd, dt, q_min, q_max, tau, q_d_next), all (nv,):
 * tau = g + Kp (q_d - q) + Kd (qdot - qd), q_d_next = clip(q_d + qdot dt, q_min, q_max). */
static PyObject *py_servo_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 12) {
        PyErr_SetString(PyExc_TypeError,
                        "servo_step(g, Kp, Kd, q_d, qdot, q, qd, dt, q_min, q_max, tau, q_d_next) "
                        "takes 12 arguments");
        return NULL;
    }
    enum { S_G, S_KP, S_KD, S_QD_REF, S_QDOT, S_Q, S_QD, S_MIN, S_MAX, S_TAU, S_NEXT, S_N };
    static const char *names[S_N] = {"g",  "Kp",    "Kd",    "q_d", "qdot",    "q",
                                     "qd", "q_min", "q_max", "tau", "q_d_next"};
    PyObject *objs[S_N] = {args[0], args[1], args[2], args[3], args[4], args[5],
                           args[6], args[8], args[9], args[10], args[11]};
    Py_buffer b[S_N];
    view v[S_N];
    int got = 0, ok = 0;
    if (get_view(objs[0], &b[0], &v[0], 1, -1, -1, 0, names[0]) < 0) return NULL;
    got = 1;
    const Py_ssize_t nv = v[0].n0;
    for (; got < S_N; got++)
        if (get_view(objs[got], &b[got], &v[got], 1, nv, -1, got >= S_TAU, names[got]) < 0)
            goto done;
    int bad = 0;
    const double dt = as_double(args[7], &bad);
    if (bad) goto done;
    for (Py_ssize_t i = 0; i < nv; i++) {
        const double qr = V1(v[S_QD_REF], i), w = V1(v[S_QDOT], i);
        V1(v[S_TAU], i) = V1(v[S_G], i) + V1(v[S_KP], i) * (qr - V1(v[S_Q], i)) +
                          V1(v[S_KD], i) * (w - V1(v[S_QD], i));
        double x = qr + w * dt;
        const double lo = V1(v[S_MIN], i), hi = V1(v[S_MAX], i);
        if (x < lo) x = lo; /* np.clip = minimum(maximum(x, lo), hi); NaN stays NaN */
        if (x > hi) x = hi;
        V1(v[S_NEXT], i) = x;
    }
    ok = 1;
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* ---- the loop's glue (kinteach.sim.loop, forces, stats, monitor) ------------------------ */

/* clamp_into(raw (n,), limit (n,), tau (n,), ctrl (n,) or None): tau = ctrl = clip(raw, -limit,
 * limit); NaN stays NaN (as numpy's minimum/maximum). */
static PyObject *py_clamp_into(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "clamp_into(raw, limit, tau, ctrl) takes 4 arguments");
        return NULL;
    }
    Py_buffer b[4];
    view v[4];
    static const char *names[4] = {"raw", "limit", "tau", "ctrl"};
    const int n_arr = args[3] == Py_None ? 3 : 4;
    int got = 0, ok = 0;
    if (get_view(args[0], &b[0], &v[0], 1, -1, -1, 0, "raw") < 0) return NULL;
    got = 1;
    for (; got < n_arr; got++)
        if (get_view(args[got], &b[got], &v[got], 1, v[0].n0, -1, got >= 2, names[got]) < 0)
            goto done;
    for (Py_ssize_t i = 0; i < v[0].n0; i++) {
        const double lim = V1(v[1], i);
        double x = V1(v[0], i);
        if (x < -lim) x = -lim;
        if (x > lim) x = lim;
        V1(v[2], i) = x;
        if (n_arr == 4) V1(v[3], i) = x;
    }
    ok = 1;
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* track_error(P (K+1, 3), k, p (3,), acc (6,)): with r = P[min(k, K)], e2 = |p - r|^2,
 * acc = [n + 1, sum_sq + e2, max(max_sq, e2), p]. The sums in kinteach.sim.stats's order. */
static PyObject *py_track_error(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "track_error(P, k, p, acc) takes 4 arguments");
        return NULL;
    }
    Py_buffer b[3];
    view P, p, acc;
    const Py_ssize_t k = PyLong_AsSsize_t(args[1]);
    if (k == -1 && PyErr_Occurred()) return NULL;
    if (get_view(args[0], &b[0], &P, 2, -1, 3, 0, "P") < 0) return NULL;
    if (get_view(args[2], &b[1], &p, 1, 3, -1, 0, "p") < 0) {
        PyBuffer_Release(&b[0]);
        return NULL;
    }
    if (get_view(args[3], &b[2], &acc, 1, 6, -1, 1, "acc") < 0) {
        PyBuffer_Release(&b[0]);
        PyBuffer_Release(&b[1]);
        return NULL;
    }
    int ok = 0;
    if (P.n0 < 1 || k < 0) {
        PyErr_SetString(PyExc_ValueError, "track_error: P needs a row and k must be >= 0");
    } else {
        const Py_ssize_t row = k < P.n0 - 1 ? k : P.n0 - 1;
        const double p0 = V1(p, 0), p1 = V1(p, 1), p2 = V1(p, 2);
        const double d0 = p0 - V2(P, row, 0), d1 = p1 - V2(P, row, 1), d2 = p2 - V2(P, row, 2);
        const double e2 = d0 * d0 + d1 * d1 + d2 * d2;
        V1(acc, 0) += 1.0;
        V1(acc, 1) += e2;
        if (e2 > V1(acc, 2)) V1(acc, 2) = e2;
        V1(acc, 3) = p0, V1(acc, 4) = p1, V1(acc, 5) = p2;
        ok = 1;
    }
    for (int i = 0; i < 3; i++) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* tridiag_solve(a, b, c, d, x): x (n, D) <- the solution of the tridiagonal system with
 * sub-diagonal a, diagonal b, super-diagonal c (n,) and right-hand sides d (n, D) by forward
 * elimination and back substitution, in the order of kinteach.spline._thomas (its reference). */
static PyObject *py_tridiag_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "tridiag_solve(a, b, c, d, x) takes 5 arguments");
        return NULL;
    }
    Py_buffer b[5];
    view v[5];
    int got = 0, ok = 0;
    if (get_view(args[0], &b[0], &v[0], 1, -1, -1, 0, "a") < 0) return NULL;
    const Py_ssize_t n = v[0].n0;
    got = 1;
    if (get_view(args[1], &b[1], &v[1], 1, n, -1, 0, "b") < 0) goto done;
    got = 2;
    if (get_view(args[2], &b[2], &v[2], 1, n, -1, 0, "c") < 0) goto done;
    got = 3;
    if (get_view(args[3], &b[3], &v[3], 2, n, -1, 0, "d") < 0) goto done;
    got = 4;
    if (get_view(args[4], &b[4], &v[4], 2, n, v[3].n1, 1, "x") < 0) goto done;
    got = 5;
    if (n < 1) {
        PyErr_SetString(PyExc_ValueError, "tridiag_solve: an empty system");
        goto done;
    }
    double *cp = PyMem_Malloc(2 * (size_t)n * sizeof(double)); /* modified super, pivots */
    if (cp == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double *w = cp + n;
    w[0] = V1(v[1], 0);
    cp[0] = V1(v[2], 0) / w[0];
    for (Py_ssize_t i = 1; i < n; i++) {
        w[i] = V1(v[1], i) - V1(v[0], i) * cp[i - 1];
        cp[i] = V1(v[2], i) / w[i];
    }
    for (Py_ssize_t k = 0; k < v[3].n1; k++) {
        V2(v[4], 0, k) = V2(v[3], 0, k) / w[0];
        for (Py_ssize_t i = 1; i < n; i++)
            V2(v[4], i, k) = (V2(v[3], i, k) - V1(v[0], i) * V2(v[4], i - 1, k)) / w[i];
        for (Py_ssize_t i = n - 2; i >= 0; i--) V2(v[4], i, k) -= cp[i] * V2(v[4], i + 1, k);
    }
    PyMem_Free(cp);
    ok = 1;
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* state_ok(q, qd, lo, hi, vlim) -> bool: finite, |qd| <= vlim, lo <= q <= hi (the test
 * kinteach.sim.monitor.DivergenceMonitor.check makes; it tells the cause when this is False). */
static PyObject *py_state_ok(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "state_ok(q, qd, lo, hi, vlim) takes 5 arguments");
        return NULL;
    }
    Py_buffer b[5];
    view v[5];
    static const char *names[5] = {"q", "qd", "lo", "hi", "vlim"};
    int got = 0, ok = -1;
    if (get_view(args[0], &b[0], &v[0], 1, -1, -1, 0, "q") < 0) return NULL;
    got = 1;
    for (; got < 5; got++)
        if (get_view(args[got], &b[got], &v[got], 1, v[0].n0, -1, 0, names[got]) < 0) goto done;
    ok = 1;
    for (Py_ssize_t i = 0; i < v[0].n0; i++) {
        const double q = V1(v[0], i), qd = V1(v[1], i);
        if (!isfinite(q) || !isfinite(qd) || fabs(qd) > V1(v[4], i) || q < V1(v[2], i) ||
            q > V1(v[3], i)) {
            ok = 0;
            break;
        }
    }
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (ok < 0) return NULL;
    return PyBool_FromLong(ok);
}

/* apply_forces(xfrc (nbody, 6), site_xpos (nsite, 3), site_xmat (nsite, 9), xipos (nbody, 3),
 *              clear (tuple of body ids), rows (tuple of (body, site, o0, o1, o2, F0, F1, F2)),
 *              points (n, 3)):
 * zero xfrc[clear] and xfrc[body of each row], then for each row add the force F at the world
 * point c = site_xpos[site] + site_xmat[site] o, with the moment (c - xipos[body]) x F; the
 * points go into ``points`` (kinteach.sim.forces.ForceApplier.write). */
static PyObject *py_apply_forces(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError,
                        "apply_forces(xfrc, site_xpos, site_xmat, xipos, clear, rows, points) "
                        "takes 7 arguments");
        return NULL;
    }
    PyObject *clear = args[4], *rows = args[5];
    if (!PyTuple_Check(clear) || !PyTuple_Check(rows)) {
        PyErr_SetString(PyExc_TypeError, "apply_forces: clear and rows must be tuples");
        return NULL;
    }
    const Py_ssize_t n = PyTuple_GET_SIZE(rows);
    Py_buffer b[5];
    view xf, sx, sR, xi, pts;
    int got = 0, ok = 0;
    if (get_view(args[0], &b[got], &xf, 2, -1, 6, 1, "xfrc") < 0) goto done;
    got++;
    if (get_view(args[1], &b[got], &sx, 2, -1, 3, 0, "site_xpos") < 0) goto done;
    got++;
    if (get_view(args[2], &b[got], &sR, 2, sx.n0, 9, 0, "site_xmat") < 0) goto done;
    got++;
    if (get_view(args[3], &b[got], &xi, 2, xf.n0, 3, 0, "xipos") < 0) goto done;
    got++;
    if (get_view(args[6], &b[got], &pts, 2, n, 3, 1, "points") < 0) goto done;
    got++;
    for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(clear); i++) {
        const Py_ssize_t bd = PyLong_AsSsize_t(PyTuple_GET_ITEM(clear, i));
        if (bd < 0 || bd >= xf.n0) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_ValueError, "apply_forces: body %zd out of range", bd);
            goto done;
        }
        for (int j = 0; j < 6; j++) V2(xf, bd, j) = 0.0;
    }
    for (int pass = 0; pass < 2; pass++) { /* 0: check and zero the rows' bodies; 1: add */
        for (Py_ssize_t r = 0; r < n; r++) {
            PyObject *row = PyTuple_GET_ITEM(rows, r);
            if (!PyTuple_Check(row) || PyTuple_GET_SIZE(row) != 8) {
                PyErr_SetString(PyExc_ValueError,
                                "apply_forces: a row is (body, site, o0, o1, o2, F0, F1, F2)");
                goto done;
            }
            const Py_ssize_t bd = PyLong_AsSsize_t(PyTuple_GET_ITEM(row, 0));
            const Py_ssize_t st = PyLong_AsSsize_t(PyTuple_GET_ITEM(row, 1));
            if (PyErr_Occurred()) goto done;
            if (bd < 0 || bd >= xf.n0 || st < 0 || st >= sx.n0) {
                PyErr_Format(PyExc_ValueError, "apply_forces: body %zd or site %zd out of range",
                             bd, st);
                goto done;
            }
            if (pass == 0) {
                for (int j = 0; j < 6; j++) V2(xf, bd, j) = 0.0;
                continue;
            }
            double x[6];
            for (int j = 0; j < 6; j++) {
                x[j] = PyFloat_AsDouble(PyTuple_GET_ITEM(row, 2 + j));
                if (x[j] == -1.0 && PyErr_Occurred()) goto done;
            }
            const double o0 = x[0], o1 = x[1], o2 = x[2], F0 = x[3], F1 = x[4], F2 = x[5];
            double p0 = V2(sx, st, 0), p1 = V2(sx, st, 1), p2 = V2(sx, st, 2);
            if (!(o0 == 0.0 && o1 == 0.0 && o2 == 0.0)) { /* off the link origin */
                p0 = p0 + V2(sR, st, 0) * o0 + V2(sR, st, 1) * o1 + V2(sR, st, 2) * o2;
                p1 = p1 + V2(sR, st, 3) * o0 + V2(sR, st, 4) * o1 + V2(sR, st, 5) * o2;
                p2 = p2 + V2(sR, st, 6) * o0 + V2(sR, st, 7) * o1 + V2(sR, st, 8) * o2;
            }
            const double r0 = p0 - V2(xi, bd, 0), r1 = p1 - V2(xi, bd, 1),
                         r2 = p2 - V2(xi, bd, 2);
            V2(xf, bd, 0) += F0;
            V2(xf, bd, 1) += F1;
            V2(xf, bd, 2) += F2;
            V2(xf, bd, 3) += r1 * F2 - r2 * F1;
            V2(xf, bd, 4) += r2 * F0 - r0 * F2;
            V2(xf, bd, 5) += r0 * F1 - r1 * F0;
            V2(pts, r, 0) = p0, V2(pts, r, 1) = p1, V2(pts, r, 2) = p2;
        }
    }
    ok = 1;
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* ---- poses for the log ------------------------------------------------------------------ */

/* q = (x, y, z, w) of R, Eigen's Quaternion(Matrix3) algorithm step by step (what Pinocchio's
 * SE3ToXYZQUAT returns, so the C and Python logs hold the same quaternion sign). */
static void quat_of(const view R, double q[4]) {
    double t = V2(R, 0, 0) + V2(R, 1, 1) + V2(R, 2, 2);
    if (t > 0.0) {
        t = sqrt(t + 1.0);
        q[3] = 0.5 * t;
        t = 0.5 / t;
        q[0] = (V2(R, 2, 1) - V2(R, 1, 2)) * t;
        q[1] = (V2(R, 0, 2) - V2(R, 2, 0)) * t;
        q[2] = (V2(R, 1, 0) - V2(R, 0, 1)) * t;
    } else {
        int i = 0;
        if (V2(R, 1, 1) > V2(R, 0, 0)) i = 1;
        if (V2(R, 2, 2) > V2(R, i, i)) i = 2;
        const int j = (i + 1) % 3, k = (j + 1) % 3;
        t = sqrt(V2(R, i, i) - V2(R, j, j) - V2(R, k, k) + 1.0);
        q[i] = 0.5 * t;
        t = 0.5 / t;
        q[3] = (V2(R, k, j) - V2(R, j, k)) * t;
        q[j] = (V2(R, j, i) + V2(R, i, j)) * t;
        q[k] = (V2(R, k, i) + V2(R, i, k)) * t;
    }
}

/* poses_xyzquat(poses (tuple of (p (3,), R (3, 3))), out (n, 7)): out[i] = x y z qx qy qz qw
 * of each pose (pin.SE3ToXYZQUAT of data.oMf[...] from its translation and rotation views). */
static PyObject *py_poses_xyzquat(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 2 || !PyTuple_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "poses_xyzquat(poses: tuple, out) takes 2 arguments");
        return NULL;
    }
    const Py_ssize_t n = PyTuple_GET_SIZE(args[0]);
    Py_buffer bo;
    view out;
    if (get_view(args[1], &bo, &out, 2, n, 7, 1, "out") < 0) return NULL;
    int ok = 1;
    for (Py_ssize_t i = 0; i < n && ok; i++) {
        PyObject *pr = PyTuple_GET_ITEM(args[0], i);
        if (!PyTuple_Check(pr) || PyTuple_GET_SIZE(pr) != 2) {
            PyErr_SetString(PyExc_ValueError, "poses_xyzquat: each pose is (p, R)");
            ok = 0;
            break;
        }
        Py_buffer bp, bR;
        view p, R;
        if (get_view(PyTuple_GET_ITEM(pr, 0), &bp, &p, 1, 3, -1, 0, "p") < 0) {
            ok = 0;
            break;
        }
        if (get_view(PyTuple_GET_ITEM(pr, 1), &bR, &R, 2, 3, 3, 0, "R") < 0) {
            PyBuffer_Release(&bp);
            ok = 0;
            break;
        }
        double q[4];
        quat_of(R, q);
        V2(out, i, 0) = V1(p, 0), V2(out, i, 1) = V1(p, 1), V2(out, i, 2) = V1(p, 2);
        for (int c = 0; c < 4; c++) V2(out, i, 3 + c) = q[c];
        PyBuffer_Release(&bp);
        PyBuffer_Release(&bR);
    }
    PyBuffer_Release(&bo);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* ---- log records (kinteach.record.wire) -------------------------------------------------- */

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the log's float records are little-endian: this build would write them wrongly"
#endif

/* Count (out NULL) or write the float64s of one part: a number, a list/tuple of numbers, or a
 * C-contiguous float64 buffer. -1 with an exception if a value is not a number. ``out`` may be
 * unaligned (records follow JSON ones of any length): values go through memcpy. */
static Py_ssize_t part_floats(PyObject *o, char *out) {
    if (PyFloat_CheckExact(o)) {
        if (out) {
            const double v = PyFloat_AS_DOUBLE(o);
            memcpy(out, &v, 8);
        }
        return 1;
    }
    if (PyList_CheckExact(o) || PyTuple_CheckExact(o)) {
        const Py_ssize_t n = PySequence_Fast_GET_SIZE(o);
        PyObject **items = PySequence_Fast_ITEMS(o);
        if (out)
            for (Py_ssize_t i = 0; i < n; i++) {
                PyObject *x = items[i];
                const double v = PyFloat_CheckExact(x) ? PyFloat_AS_DOUBLE(x) : PyFloat_AsDouble(x);
                if (v == -1.0 && PyErr_Occurred()) return -1;
                memcpy(out + 8 * i, &v, 8);
            }
        return n;
    }
    if (PyObject_CheckBuffer(o)) {
        Py_buffer b;
        if (PyObject_GetBuffer(o, &b, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
        if (b.itemsize != 8 || (b.format != NULL && strcmp(b.format, "d") != 0)) {
            PyBuffer_Release(&b);
            PyErr_SetString(PyExc_TypeError, "pack_floats: a buffer part must be float64");
            return -1;
        }
        const Py_ssize_t n = b.len / 8;
        if (out) memcpy(out, b.buf, (size_t)b.len);
        PyBuffer_Release(&b);
        return n;
    }
    const double v = PyFloat_AsDouble(o); /* int, bool, numpy scalar, __float__ */
    if (v == -1.0 && PyErr_Occurred()) return -1;
    if (out) memcpy(out, &v, 8);
    return 1;
}

/* pack_floats(buf: bytearray, sid, parts: tuple) -> n: append the record <II (sid, 8 n) and the
 * n float64s of the parts to buf (kinteach.record.wire's float record). On an error buf is left
 * as it was. */
static PyObject *py_pack_floats(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 3 || !PyByteArray_Check(args[0]) || !PyTuple_Check(args[2])) {
        PyErr_SetString(PyExc_TypeError,
                        "pack_floats(buf: bytearray, sid: int, parts: tuple) takes 3 arguments");
        return NULL;
    }
    const long sid = PyLong_AsLong(args[1]);
    if (sid == -1 && PyErr_Occurred()) return NULL;
    if (sid < 0 || sid > 0x7fffffffL) {
        PyErr_SetString(PyExc_OverflowError, "pack_floats: sid out of range");
        return NULL;
    }
    PyObject *parts = args[2];
    const Py_ssize_t np_ = PyTuple_GET_SIZE(parts);
    Py_ssize_t n = 0;
    for (Py_ssize_t i = 0; i < np_; i++) {
        const Py_ssize_t k = part_floats(PyTuple_GET_ITEM(parts, i), NULL);
        if (k < 0) return NULL;
        n += k;
    }
    if (n > 0x0fffffff) {
        PyErr_SetString(PyExc_OverflowError, "pack_floats: record too long");
        return NULL;
    }
    PyObject *buf = args[0];
    const Py_ssize_t old = PyByteArray_GET_SIZE(buf);
    if (PyByteArray_Resize(buf, old + 8 + 8 * n) < 0) return NULL;
    char *p = PyByteArray_AS_STRING(buf) + old;
    const uint32_t hdr[2] = {(uint32_t)sid, (uint32_t)(8 * n)};
    memcpy(p, hdr, 8);
    Py_ssize_t off = 0;
    for (Py_ssize_t i = 0; i < np_; i++) {
        const Py_ssize_t k = part_floats(PyTuple_GET_ITEM(parts, i), p + 8 + 8 * off);
        if (k < 0) {
            PyByteArray_Resize(buf, old);
            return NULL;
        }
        off += k;
    }
    return PyLong_FromSsize_t(n);
}

/* pack_frames(buf, sid, t, views, refs, ref_Rs) -> n: append the /frames float record of
 * frames_flat to buf: t, then per frame (in the given order) x y z, the quaternion w x y z of
 * its rotation (Eigen's, as poses_xyzquat), the reference position (3,) if not None and the
 * reference rotation's quaternion w x y z if not None. views: tuple of (p (3,), R (3, 3));
 * refs: tuple of (3,) sequences or None; ref_Rs: tuple of (3, 3) or None. */
static PyObject *py_pack_frames(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 6 || !PyByteArray_Check(args[0]) || !PyTuple_Check(args[3]) ||
        !PyTuple_Check(args[4]) || !PyTuple_Check(args[5])) {
        PyErr_SetString(PyExc_TypeError,
                        "pack_frames(buf: bytearray, sid, t, views: tuple, refs: tuple, ref_Rs: "
                        "tuple) takes 6 arguments");
        return NULL;
    }
    const long sid = PyLong_AsLong(args[1]);
    if (sid == -1 && PyErr_Occurred()) return NULL;
    const double t = PyFloat_AsDouble(args[2]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    PyObject *views = args[3], *refs = args[4], *rRs = args[5];
    const Py_ssize_t m = PyTuple_GET_SIZE(views);
    if (PyTuple_GET_SIZE(refs) != m || PyTuple_GET_SIZE(rRs) != m || m > 256) {
        PyErr_SetString(PyExc_ValueError, "pack_frames: views, refs and ref_Rs differ in length");
        return NULL;
    }
    double vals[1 + 256 * 14];
    Py_ssize_t n = 0;
    vals[n++] = t;
    for (Py_ssize_t i = 0; i < m; i++) {
        PyObject *pr = PyTuple_GET_ITEM(views, i);
        if (!PyTuple_Check(pr) || PyTuple_GET_SIZE(pr) != 2) {
            PyErr_SetString(PyExc_ValueError, "pack_frames: each view is (p, R)");
            return NULL;
        }
        Py_buffer bp, bR;
        view pv, R;
        if (get_view(PyTuple_GET_ITEM(pr, 0), &bp, &pv, 1, 3, -1, 0, "p") < 0) return NULL;
        if (get_view(PyTuple_GET_ITEM(pr, 1), &bR, &R, 2, 3, 3, 0, "R") < 0) {
            PyBuffer_Release(&bp);
            return NULL;
        }
        double q[4];
        quat_of(R, q);
        vals[n++] = V1(pv, 0), vals[n++] = V1(pv, 1), vals[n++] = V1(pv, 2);
        vals[n++] = q[3], vals[n++] = q[0], vals[n++] = q[1], vals[n++] = q[2];
        PyBuffer_Release(&bp);
        PyBuffer_Release(&bR);
        PyObject *r = PyTuple_GET_ITEM(refs, i);
        if (r != Py_None) {
            const Py_ssize_t k = part_floats(r, NULL);
            if (k < 0) return NULL;
            if (k != 3) {
                PyErr_SetString(PyExc_ValueError, "pack_frames: a reference position has 3 values");
                return NULL;
            }
            if (part_floats(r, (char *)(vals + n)) < 0) return NULL;
            n += 3;
        }
        PyObject *Rr = PyTuple_GET_ITEM(rRs, i);
        if (Rr != Py_None) {
            Py_buffer bq;
            view Rq;
            if (get_view(Rr, &bq, &Rq, 2, 3, 3, 0, "ref_R") < 0) return NULL;
            quat_of(Rq, q);
            PyBuffer_Release(&bq);
            vals[n++] = q[3], vals[n++] = q[0], vals[n++] = q[1], vals[n++] = q[2];
        }
    }
    PyObject *buf = args[0];
    const Py_ssize_t old = PyByteArray_GET_SIZE(buf);
    if (PyByteArray_Resize(buf, old + 8 + 8 * (n - 0)) < 0) return NULL;
    char *out = PyByteArray_AS_STRING(buf) + old;
    const uint32_t hdr[2] = {(uint32_t)sid, (uint32_t)(8 * n)};
    memcpy(out, hdr, 8);
    memcpy(out + 8, vals, (size_t)(8 * n));
    return PyLong_FromSsize_t(n);
}

/* Larger kernels, each in its own file (included: one extension, one compile): each defines a
 * type and <name>_module_init(PyObject *m), which adds it to the module. */
#include "_contact_resolve.c"
#include "_ttc_core.c"

static PyMethodDef methods[] = {
    {"log3", (PyCFunction)(void (*)(void))py_log3, METH_FASTCALL,
     "log3(R, out): out <- log(R) (3,) [rad] of a rotation matrix R (3, 3)."},
    {"log3_of_product", (PyCFunction)(void (*)(void))py_log3_of_product, METH_FASTCALL,
     "log3_of_product(A, B, out): out <- log(A B^T) (3,) [rad]."},
    {"push_row", (PyCFunction)(void (*)(void))py_push_row, METH_FASTCALL,
     "push_row(J, r0, r1, r2, n0, n1, n2, out): out (1, nv) = [n; r x n]^T J (n^T J_C)."},
    {"symv_add", (PyCFunction)(void (*)(void))py_symv_add, METH_FASTCALL,
     "symv_add(y, alpha, M, x, x_prev): y += alpha M (x - x_prev), M's upper triangle."},
    {"impedance_tau", (PyCFunction)(void (*)(void))py_impedance_tau, METH_FASTCALL,
     "impedance_tau(J, q, qd, p, R, p_d, v_d, R_d, q_rest, g, S, D, K_r, D_r, K_n, D_n, lam2, "
     "tau, e_p[, lower]) -> info: the Cartesian impedance law of kinteach.control.impedance "
     "into tau (nv,) [Nm] and e_p (3,) [m]; info 1: J J^T + lam2 I not positive definite (tau NaN)."},
    {"prioritized_solve", (PyCFunction)(void (*)(void))py_prioritized_solve, METH_FASTCALL,
     "prioritized_solve(terms, damping, rank_tol, qdot): qdot (nv,) <- the joint velocity of "
     "the prioritized stack ((J, xdot), ...) (kinteach.control.prioritized)."},
    {"contact_force", (PyCFunction)(void (*)(void))py_contact_force, METH_FASTCALL,
     "contact_force(J, o, R, offset, tau_e, damping, p, f, J_C) -> residual: the link-end "
     "contact point, its force from tau_e = J_C^T f (damped) and the residual norm "
     "(kinteach.estimation.contact)."},
    {"tube_errors", (PyCFunction)(void (*)(void))py_tube_errors, METH_FASTCALL,
     "tube_errors(frames, k, w, state): every tube frame's wrench (eq. 8-10) into w (6m,) and "
     "its deviations into state (m, 10) (kinteach.control.tube_wrench)."},
    {"observer_step", (PyCFunction)(void (*)(void))py_observer_step, METH_FASTCALL,
     "observer_step(M, nle, qd, tau, D, M_prev, qd_prev, r, c, gain, a, kdt, have_prev): one "
     "step of the momentum observer in place (kinteach.estimation.observer)."},
    {"ttc_weights", (PyCFunction)(void (*)(void))py_ttc_weights, METH_FASTCALL,
     "ttc_weights(A_d, X, B_d, target, X_out, w): one step of TTC's weight dynamics "
     "([Saveriano2015] eq. 2, kinteach.control.ttc)."},
    {"servo_step", (PyCFunction)(void (*)(void))py_servo_step, METH_FASTCALL,
     "servo_step(g, Kp, Kd, q_d, qdot, q, qd, dt, q_min, q_max, tau, q_d_next): TTC's joint "
     "servo (kinteach.control.position.JointVelocityServo.step)."},
    {"clamp_into", (PyCFunction)(void (*)(void))py_clamp_into, METH_FASTCALL,
     "clamp_into(raw, limit, tau, ctrl): tau = ctrl = clip(raw, -limit, limit) (ctrl may be "
     "None); NaN stays NaN."},
    {"track_error", (PyCFunction)(void (*)(void))py_track_error, METH_FASTCALL,
     "track_error(P, k, p, acc): acc (6,) = [n, sum of squares, max square, p] updated with "
     "|p - P[min(k, K)]|^2 (kinteach.sim.stats.TrackingError)."},
    {"tridiag_solve", (PyCFunction)(void (*)(void))py_tridiag_solve, METH_FASTCALL,
     "tridiag_solve(a, b, c, d, x): x (n, D) <- the tridiagonal system's solution (sub a, "
     "diagonal b, super c (n,), right-hand sides d (n, D); kinteach.spline)."},
    {"state_ok", (PyCFunction)(void (*)(void))py_state_ok, METH_FASTCALL,
     "state_ok(q, qd, lo, hi, vlim) -> bool: finite, |qd| <= vlim and lo <= q <= hi."},
    {"apply_forces", (PyCFunction)(void (*)(void))py_apply_forces, METH_FASTCALL,
     "apply_forces(xfrc, site_xpos, site_xmat, xipos, clear, rows, points): the teacher's "
     "point forces into MjData.xfrc_applied (kinteach.sim.forces.ForceApplier.write)."},
    {"poses_xyzquat", (PyCFunction)(void (*)(void))py_poses_xyzquat, METH_FASTCALL,
     "poses_xyzquat(poses, out): out (n, 7) = x y z qx qy qz qw of each (p, R) view pair "
     "(pin.SE3ToXYZQUAT, Eigen's quaternion)."},
    {"pack_frames", (PyCFunction)(void (*)(void))py_pack_frames, METH_FASTCALL,
     "pack_frames(buf, sid, t, views, refs, ref_Rs) -> n: a /frames float record (poses from "
     "(p, R) views, Eigen's quaternions) appended to buf."},
    {"pack_floats", (PyCFunction)(void (*)(void))py_pack_floats, METH_FASTCALL,
     "pack_floats(buf, sid, parts) -> n: append a float record (<II sid, 8 n; n float64) of "
     "the parts (numbers, lists/tuples of numbers, float64 buffers) to the bytearray buf."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "The per-step control laws of kinteach's 1 kHz loop in C (see kinteach.native).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__kernels(void) {
    import_array(); /* numpy's C API (get_view); returns NULL with numpy's error on failure */
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    if (contact_resolve_module_init(m) < 0 || ttc_core_module_init(m) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}

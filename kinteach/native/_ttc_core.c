/* TTCCore: one step of Task Transition Control's velocity law in C (included by _kernels.c).
 *
 * The exact counterpart of kinteach.control.ttc_controller.TTCController's task assembly,
 * prioritized stacks, blend and speed limit ([Saveriano2015] eqs. 1, 6; the numpy reference is
 * that class with the kernels off). Built once per controller and Pinocchio Data; it holds the
 * buffers of that Data that change in place every step, so a step passes only what Python
 * decides (the weights, the active definitions, the primitive's reference):
 *
 *   TTCCore(J, ee, R0, ee_mask, ns, joints, definitions, along, gains, v_max)
 *     J          data.J (6, nv): world-frame spatial Jacobian columns [v at the world origin; w]
 *     ee         (translation (3,), rotation (3, 3)) views of data.oMf[fid] (T_ee's frame)
 *     R0         (3, 3) the EE orientation held
 *     ee_mask    (nv,) 1.0 for the dofs that move the EE frame (its parent joint's supports)
 *     ns         None, or (translation (3,) view of the null-space frame, mask (nv,),
 *                P (K+1, 3), V (K+1, 3)): T_ns's frame and its reference table
 *     joints     tuple indexed by joint id: None or (translation (3,), rotation (3, 3), mask
 *                (nv,)) views of data.oMi[j] (the joints a contact may be on)
 *     definitions  tuple of stacks, each a tuple of task codes (0 T_ee, 1 T_ic, 2 T_ns,
 *                3 T_ee.p: T_ee's position rows, 4 T_ee.R: its orientation rows; the
 *                orientation below the position)
 *     along      True: eq. 6 along the push (1 row), False: full (3 rows)
 *     gains      (K_p [1/s], K_o [1/s], e_max^2 [m^2], c [m/(N s)], damping, rank_tol,
 *                 direction_min [N])
 *     v_max      None or (nv,) joint speed limits [rad/s]
 *
 *   core.contact(j, point, f_e) -> ||f_e|| [N]     this step's estimate (j = -1: none; then the
 *                                                   stored point is kept in its joint's frame)
 *   core.step(w, active, p_ref, v_ref, k_ns, qdot) -> bound
 *     w (l,) weights, active: indices of the definitions to solve (ascending), p_ref / v_ref
 *     (3 numbers each, m and m/s), k_ns the null-space table row, qdot (nv,) out; returns
 *     max(max_j ||qdot^j||, ||qdot^0||) over what was solved (Theorem 1's bound).
 *   core.servo(g, M, Kp, Kd, q_min, q_max, dt, feedforward[, brake])   holds data.g, data.M
 *                                                   views and copies the servo's gains and
 *                                                   limits (brake > 0 [s]: a joint's speed toward
 *                                                   its limit at most (limit - q_d) / brake,
 *                                                   TTCController._brake, on the 12-argument
 *                                                   step); then
 *   core.step(w, active, p_ref, v_ref, k_ns, qdot, q, qd, q_d, qdot_prev, tau, q_d_next)
 *     also runs JointVelocityServo.step on this qdot (servo_step) and the acceleration
 *     feed-forward (symv_add): tau = g + Kp (q_d - q) + Kd (qdot - qd)
 *     [+ M (qdot - qdot_prev) / dt], q_d_next = clip(q_d + qdot dt, q_min, q_max).
 *
 * Frame Jacobians from the world one: column k of a point P fixed to a body moved by dof k is
 * [J_v,k + J_w,k x P; J_w,k] (LOCAL_WORLD_ALIGNED at P), zero for dofs that do not move it. */

#define TC_JMAX 64 /* joint ids */
#define TC_LMAX 8  /* definitions */
#define TC_TMAX 5  /* tasks per definition */
#define TC_CODES 5 /* task codes */

typedef struct {
    PyObject_HEAD
    PyObject *refs;            /* the constructor's arguments, kept alive */
    Py_buffer bufs[8 + 2 * TC_JMAX];
    int nbufs;
    Py_ssize_t nv;
    view J, p_ee, R_ee, p_ns, P_ns, V_ns;
    double R0[9];
    double ee_mask[NV_MAX], ns_mask[NV_MAX];
    int have_ns;
    Py_ssize_t kend;
    int njoints;
    view jo[TC_JMAX], jR[TC_JMAX];
    double *jmask; /* (njoints, nv), NULL rows for joints without views */
    int have_joint[TC_JMAX];
    int ndefs, deflen[TC_LMAX], defs[TC_LMAX][TC_TMAX];
    int along;
    double kp, ko, e_max2, c, damping, rank_tol, dmin;
    int have_vmax;
    double v_max[NV_MAX], inv_vmax[NV_MAX];
    /* contact state (TTCController._contact, _n) */
    int cj;               /* joint of the contact, -1: none yet */
    double local[3], d[3]; /* the point in the joint's frame; p - o (world) at the estimate */
    int have_d;
    double n[3];
    int have_n;
    double f[3];
    /* the joint servo (servo()): gains and limits copied, data.g and data.M held */
    int have_servo, ff;
    view g, M;
    double Kp[NV_MAX], Kd[NV_MAX], q_min[NV_MAX], q_max[NV_MAX], dt, inv_dt, brake;
} TTCCore;

static int tc_hold(TTCCore *self, PyObject *o, view *v, int ndim, Py_ssize_t n0, Py_ssize_t n1,
                   const char *name) {
    if (get_view(o, &self->bufs[self->nbufs], v, ndim, n0, n1, 0, name) < 0) return -1;
    self->nbufs++;
    return 0;
}

static int tc_mask(PyObject *o, double *out, Py_ssize_t nv, const char *name) {
    Py_buffer b;
    view v;
    if (get_view(o, &b, &v, 1, nv, -1, 0, name) < 0) return -1;
    for (Py_ssize_t c = 0; c < nv; c++) out[c] = V1(v, c) != 0.0 ? 1.0 : 0.0;
    PyBuffer_Release(&b);
    return 0;
}

static void TTCCore_dealloc(TTCCore *self) {
    for (int i = 0; i < self->nbufs; i++) PyBuffer_Release(&self->bufs[i]);
    PyMem_Free(self->jmask);
    Py_XDECREF(self->refs);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int tc_float_seq(PyObject *o, double *out, Py_ssize_t n, const char *name) {
    PyObject *seq = PySequence_Fast(o, name);
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s: %zd numbers are required", name, n);
        Py_DECREF(seq);
        return -1;
    }
    int bad = 0;
    for (Py_ssize_t i = 0; i < n; i++) out[i] = as_double(PySequence_Fast_GET_ITEM(seq, i), &bad);
    Py_DECREF(seq);
    return bad ? -1 : 0;
}

static PyObject *TTCCore_new(PyTypeObject *type, PyObject *args, PyObject *kwds) {
    PyObject *J, *ee, *R0, *ee_mask, *ns, *joints, *defs, *along, *gains, *vmax;
    if (kwds != NULL && PyDict_GET_SIZE(kwds) > 0) {
        PyErr_SetString(PyExc_TypeError, "TTCCore takes positional arguments only");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "OOOOOOOOOO:TTCCore", &J, &ee, &R0, &ee_mask, &ns, &joints, &defs,
                          &along, &gains, &vmax))
        return NULL;
    TTCCore *self = (TTCCore *)type->tp_alloc(type, 0);
    if (self == NULL) return NULL;
    self->refs = args;
    Py_INCREF(args);
    self->cj = -1;
    if (tc_hold(self, J, &self->J, 2, 6, -1, "J") < 0) goto fail;
    const Py_ssize_t nv = self->J.n1;
    self->nv = nv;
    if (nv < 1 || nv > NV_MAX) {
        PyErr_Format(PyExc_ValueError, "J: %zd columns; 1 to %d are allowed", nv, NV_MAX);
        goto fail;
    }
    if (!PyTuple_Check(ee) || PyTuple_GET_SIZE(ee) != 2) {
        PyErr_SetString(PyExc_TypeError, "ee: a (translation, rotation) tuple is required");
        goto fail;
    }
    if (tc_hold(self, PyTuple_GET_ITEM(ee, 0), &self->p_ee, 1, 3, -1, "ee translation") < 0 ||
        tc_hold(self, PyTuple_GET_ITEM(ee, 1), &self->R_ee, 2, 3, 3, "ee rotation") < 0)
        goto fail;
    {
        Py_buffer b;
        view v;
        if (get_view(R0, &b, &v, 2, 3, 3, 0, "R0") < 0) goto fail;
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++) self->R0[3 * i + k] = V2(v, i, k);
        PyBuffer_Release(&b);
    }
    if (tc_mask(ee_mask, self->ee_mask, nv, "ee_mask") < 0) goto fail;
    if (ns != Py_None) {
        if (!PyTuple_Check(ns) || PyTuple_GET_SIZE(ns) != 4) {
            PyErr_SetString(PyExc_TypeError, "ns: None or (translation, mask, P, V)");
            goto fail;
        }
        if (tc_hold(self, PyTuple_GET_ITEM(ns, 0), &self->p_ns, 1, 3, -1, "ns translation") < 0 ||
            tc_mask(PyTuple_GET_ITEM(ns, 1), self->ns_mask, nv, "ns mask") < 0 ||
            tc_hold(self, PyTuple_GET_ITEM(ns, 2), &self->P_ns, 2, -1, 3, "ns P") < 0 ||
            tc_hold(self, PyTuple_GET_ITEM(ns, 3), &self->V_ns, 2, self->P_ns.n0, 3, "ns V") < 0)
            goto fail;
        if (self->P_ns.n0 < 1) {
            PyErr_SetString(PyExc_ValueError, "ns P: at least one row is required");
            goto fail;
        }
        self->have_ns = 1;
        self->kend = self->P_ns.n0 - 1;
    }
    if (!PyTuple_Check(joints) || PyTuple_GET_SIZE(joints) > TC_JMAX) {
        PyErr_Format(PyExc_TypeError, "joints: a tuple of at most %d entries is required",
                     TC_JMAX);
        goto fail;
    }
    self->njoints = (int)PyTuple_GET_SIZE(joints);
    self->jmask = PyMem_Calloc((size_t)(self->njoints > 0 ? self->njoints : 1) * (size_t)nv,
                               sizeof(double));
    if (self->jmask == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    for (int j = 0; j < self->njoints; j++) {
        PyObject *e = PyTuple_GET_ITEM(joints, j);
        if (e == Py_None) continue;
        if (!PyTuple_Check(e) || PyTuple_GET_SIZE(e) != 3) {
            PyErr_SetString(PyExc_TypeError, "joints: each entry is None or (o, R, mask)");
            goto fail;
        }
        if (tc_hold(self, PyTuple_GET_ITEM(e, 0), &self->jo[j], 1, 3, -1, "joint origin") < 0 ||
            tc_hold(self, PyTuple_GET_ITEM(e, 1), &self->jR[j], 2, 3, 3, "joint rotation") < 0 ||
            tc_mask(PyTuple_GET_ITEM(e, 2), self->jmask + (Py_ssize_t)j * nv, nv, "joint mask") < 0)
            goto fail;
        self->have_joint[j] = 1;
    }
    if (!PyTuple_Check(defs) || PyTuple_GET_SIZE(defs) < 1 || PyTuple_GET_SIZE(defs) > TC_LMAX) {
        PyErr_Format(PyExc_ValueError, "definitions: 1 to %d stacks are allowed", TC_LMAX);
        goto fail;
    }
    self->ndefs = (int)PyTuple_GET_SIZE(defs);
    for (int j = 0; j < self->ndefs; j++) {
        PyObject *d = PyTuple_GET_ITEM(defs, j);
        if (!PyTuple_Check(d) || PyTuple_GET_SIZE(d) < 1 || PyTuple_GET_SIZE(d) > TC_TMAX) {
            PyErr_Format(PyExc_ValueError, "definitions: each stack has 1 to %d tasks", TC_TMAX);
            goto fail;
        }
        self->deflen[j] = (int)PyTuple_GET_SIZE(d);
        for (int k = 0; k < self->deflen[j]; k++) {
            const long code = PyLong_AsLong(PyTuple_GET_ITEM(d, k));
            if (code == -1 && PyErr_Occurred()) goto fail;
            if (code < 0 || code >= TC_CODES || (code == 2 && !self->have_ns)) {
                PyErr_Format(PyExc_ValueError,
                             "definitions: task code %ld; 0 (T_ee), 1 (T_ic), 2 (T_ns, with ns), "
                             "3 (T_ee.p), 4 (T_ee.R) are allowed",
                             code);
                goto fail;
            }
            self->defs[j][k] = (int)code;
        }
    }
    self->along = PyObject_IsTrue(along);
    if (self->along < 0) goto fail;
    {
        double g[7];
        if (tc_float_seq(gains, g, 7, "gains") < 0) goto fail;
        self->kp = g[0], self->ko = g[1], self->e_max2 = g[2], self->c = g[3];
        self->damping = g[4], self->rank_tol = g[5], self->dmin = g[6];
        if (!(self->damping > 0.0)) {
            PyErr_SetString(PyExc_ValueError, "gains: damping must be > 0");
            goto fail;
        }
    }
    if (vmax != Py_None) {
        Py_buffer b;
        view v;
        if (get_view(vmax, &b, &v, 1, nv, -1, 0, "v_max") < 0) goto fail;
        for (Py_ssize_t c = 0; c < nv; c++) {
            self->v_max[c] = V1(v, c);
            self->inv_vmax[c] = 1.0 / V1(v, c);
        }
        PyBuffer_Release(&b);
        self->have_vmax = 1;
    }
    return (PyObject *)self;
fail:
    Py_DECREF(self);
    return NULL;
}

/* Rows [rows0, rows0 + m) of the LOCAL_WORLD_ALIGNED Jacobian (6, nv) at the world point P of a
 * body moved by the dofs in mask, into out (m, nv) row-major. */
static void tc_point_jacobian(const TTCCore *s, const double *mask, const double P[3], int rows0,
                              int m, double *out) {
    const Py_ssize_t nv = s->nv;
    for (Py_ssize_t c = 0; c < nv; c++) {
        double col[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
        if (mask[c] != 0.0) {
            const double w0 = V2(s->J, 3, c), w1 = V2(s->J, 4, c), w2 = V2(s->J, 5, c);
            col[0] = V2(s->J, 0, c) + (w1 * P[2] - w2 * P[1]);
            col[1] = V2(s->J, 1, c) + (w2 * P[0] - w0 * P[2]);
            col[2] = V2(s->J, 2, c) + (w0 * P[1] - w1 * P[0]);
            col[3] = w0, col[4] = w1, col[5] = w2;
        }
        for (int i = 0; i < m; i++) out[i * nv + c] = col[rows0 + i];
    }
}

/* contact(j, point (3,) | None, f_e (3,) | None) -> ||f_e||: TTCController._contact_point and
 * the force of this step (j < 0: no estimate; f_e = 0 and the point is kept in its joint's
 * frame, p - o dropped). */
static PyObject *TTCCore_contact(TTCCore *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "contact(j, point, f_e) takes 3 arguments");
        return NULL;
    }
    const long j = PyLong_AsLong(args[0]);
    if (j == -1 && PyErr_Occurred()) return NULL;
    if (j < 0) {
        self->f[0] = self->f[1] = self->f[2] = 0.0;
        if (self->cj >= 0) self->have_d = 0;
        return PyFloat_FromDouble(0.0);
    }
    if (j >= self->njoints || !self->have_joint[j]) {
        PyErr_Format(PyExc_IndexError, "contact: joint %ld has no views", j);
        return NULL;
    }
    Py_buffer bp, bf;
    view p, f;
    if (get_view(args[1], &bp, &p, 1, 3, -1, 0, "point") < 0) return NULL;
    if (get_view(args[2], &bf, &f, 1, 3, -1, 0, "f_e") < 0) {
        PyBuffer_Release(&bp);
        return NULL;
    }
    const view o = self->jo[j], R = self->jR[j];
    const double d0 = V1(p, 0) - V1(o, 0), d1 = V1(p, 1) - V1(o, 1), d2 = V1(p, 2) - V1(o, 2);
    for (int i = 0; i < 3; i++) /* R^T (p - o), as point_in_frame */
        self->local[i] = V2(R, 0, i) * d0 + V2(R, 1, i) * d1 + V2(R, 2, i) * d2;
    self->d[0] = d0, self->d[1] = d1, self->d[2] = d2;
    self->have_d = 1;
    self->cj = (int)j;
    for (int i = 0; i < 3; i++) self->f[i] = V1(f, i);
    PyBuffer_Release(&bp);
    PyBuffer_Release(&bf);
    const double f0 = self->f[0], f1 = self->f[1], f2 = self->f[2];
    return PyFloat_FromDouble(sqrt(f0 * f0 + f1 * f1 + f2 * f2));
}

/* servo(g (nv,), M (nv, nv), Kp, Kd, q_min, q_max (nv,), dt, feedforward): see the header. */
static PyObject *TTCCore_servo(TTCCore *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 8 && nargs != 9) {
        PyErr_SetString(PyExc_TypeError,
                        "servo(g, M, Kp, Kd, q_min, q_max, dt, feedforward[, brake]) takes 8 or 9 "
                        "arguments");
        return NULL;
    }
    if (self->have_servo) {
        PyErr_SetString(PyExc_RuntimeError, "servo: already set");
        return NULL;
    }
    const Py_ssize_t nv = self->nv;
    int bad = 0;
    const double dt = as_double(args[6], &bad);
    const int ff = PyObject_IsTrue(args[7]);
    const double brake = nargs == 9 ? as_double(args[8], &bad) : 0.0;
    if (bad || ff < 0) return NULL;
    if (!(brake >= 0.0)) {
        PyErr_SetString(PyExc_ValueError, "servo: brake must be >= 0 s");
        return NULL;
    }
    if (!(dt > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "servo: dt must be > 0");
        return NULL;
    }
    double *dst[4] = {self->Kp, self->Kd, self->q_min, self->q_max};
    static const char *names[4] = {"Kp", "Kd", "q_min", "q_max"};
    for (int i = 0; i < 4; i++) {
        Py_buffer b;
        view v;
        if (get_view(args[2 + i], &b, &v, 1, nv, -1, 0, names[i]) < 0) return NULL;
        for (Py_ssize_t c = 0; c < nv; c++) dst[i][c] = V1(v, c);
        PyBuffer_Release(&b);
    }
    const int n0 = self->nbufs;
    if (tc_hold(self, args[0], &self->g, 1, nv, -1, "g") < 0) return NULL;
    if (tc_hold(self, args[1], &self->M, 2, nv, nv, "M") < 0) {
        PyBuffer_Release(&self->bufs[n0]);
        self->nbufs = n0;
        return NULL;
    }
    PyObject *refs = PyTuple_Pack(3, self->refs, args[0], args[1]);
    if (refs == NULL) return NULL;
    Py_SETREF(self->refs, refs);
    self->dt = dt, self->inv_dt = 1.0 / dt, self->ff = ff, self->brake = brake;
    self->have_servo = 1;
    Py_RETURN_NONE;
}

typedef struct {
    int m;
    double J[M_MAX * NV_MAX];
    double xdot[M_MAX];
} tc_task;

/* qdot^j of definition j: the prioritized stack of its tasks (prio_level, as
 * prioritized_solve). Returns 0, or -1 if an SVD did not converge. */
static int tc_solve_levels(const TTCCore *s, int j, int nlev, const tc_task *tasks,
                           double *qdot) {
    const Py_ssize_t nv = s->nv;
    double N[NV_MAX * NV_MAX];
    int have_N = 0;
    for (Py_ssize_t c = 0; c < nv; c++) qdot[c] = 0.0;
    for (int k = 0; k < nlev; k++) {
        const tc_task *t = &tasks[s->defs[j][k]];
        const view Jv = {(double *)t->J, nv, 1, t->m, nv};
        const view xv = {(double *)t->xdot, 1, 0, t->m, 1};
        if (prio_level(t->m, nv, Jv, xv, qdot, N, &have_N, s->damping, s->rank_tol,
                       k < nlev - 1) != 0)
            return -1;
    }
    return 0;
}

static int tc_solve(const TTCCore *s, int j, const tc_task *tasks, double *qdot) {
    return tc_solve_levels(s, j, s->deflen[j], tasks, qdot);
}

static double tc_norm(const double *x, Py_ssize_t n) {
    double s = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) s += x[i] * x[i];
    return sqrt(s);
}

/* The joint servo on this step's qdot (servo_step, then symv_add): args are (q, qd, q_d,
 * qdot_prev, tau, q_d_next). Returns 0, or -1 with an exception set. */
static int tc_servo_step(const TTCCore *self, PyObject *const *args, const double *qdot) {
    enum { S_Q, S_QD, S_QREF, S_QPREV, S_TAU, S_NEXT, S_N };
    static const char *names[S_N] = {"q", "qd", "q_d", "qdot_prev", "tau", "q_d_next"};
    const Py_ssize_t nv = self->nv;
    Py_buffer b[S_N];
    view v[S_N];
    int got = 0, ok = 0;
    for (; got < S_N; got++)
        if (get_view(args[got], &b[got], &v[got], 1, nv, -1, got >= S_TAU, names[got]) < 0)
            goto done;
    {
        const view g = self->g, M = self->M;
        double tau[NV_MAX], d[NV_MAX];
        for (Py_ssize_t i = 0; i < nv; i++) {
            const double qr = V1(v[S_QREF], i), w = qdot[i];
            tau[i] = V1(g, i) + self->Kp[i] * (qr - V1(v[S_Q], i)) +
                     self->Kd[i] * (w - V1(v[S_QD], i));
            double x = qr + w * self->dt;
            if (x < self->q_min[i]) x = self->q_min[i]; /* np.clip; NaN stays NaN */
            if (x > self->q_max[i]) x = self->q_max[i];
            V1(v[S_NEXT], i) = x;
            d[i] = w - V1(v[S_QPREV], i);
        }
        if (self->ff)
            for (Py_ssize_t i = 0; i < nv; i++) {
                double sum = 0.0;
                for (Py_ssize_t j = 0; j < nv; j++)
                    sum += (j >= i ? V2(M, i, j) : V2(M, j, i)) * d[j];
                tau[i] += self->inv_dt * sum;
            }
        for (Py_ssize_t i = 0; i < nv; i++) V1(v[S_TAU], i) = tau[i];
        ok = 1;
    }
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    return ok ? 0 : -1;
}

static PyObject *TTCCore_step(TTCCore *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 6 && nargs != 12) {
        PyErr_SetString(PyExc_TypeError,
                        "step(w, active, p_ref, v_ref, k_ns, qdot[, q, qd, q_d, qdot_prev, tau, "
                        "q_d_next]) takes 6 or 12 arguments");
        return NULL;
    }
    if (nargs == 12 && !self->have_servo) {
        PyErr_SetString(PyExc_RuntimeError, "step: call servo(...) before stepping the servo");
        return NULL;
    }
    const Py_ssize_t nv = self->nv;
    const int l = self->ndefs;
    int act[TC_LMAX], na = 0;
    double w[TC_LMAX], pr[3], vr[3];
    {
        Py_buffer b;
        view v;
        if (get_view(args[0], &b, &v, 1, l, -1, 0, "w") < 0) return NULL;
        for (int j = 0; j < l; j++) w[j] = V1(v, j);
        PyBuffer_Release(&b);
    }
    {
        PyObject *seq = PySequence_Fast(args[1], "active: a sequence of indices is required");
        if (seq == NULL) return NULL;
        na = (int)PySequence_Fast_GET_SIZE(seq);
        int bad = na < 1 || na > l;
        for (int i = 0; i < na && !bad; i++) {
            const long a = PyLong_AsLong(PySequence_Fast_GET_ITEM(seq, i));
            bad = a < 0 || a >= l || (i > 0 && a <= act[i - 1]);
            act[i] = (int)a;
        }
        Py_DECREF(seq);
        if (bad) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_ValueError,
                             "active: 1 to %d ascending indices in [0, %d) are required", l, l);
            return NULL;
        }
    }
    if (tc_float_seq(args[2], pr, 3, "p_ref") < 0 || tc_float_seq(args[3], vr, 3, "v_ref") < 0)
        return NULL;
    Py_ssize_t k_ns = PyLong_AsSsize_t(args[4]);
    if (k_ns == -1 && PyErr_Occurred()) return NULL;
    Py_buffer bq;
    view qv;
    if (get_view(args[5], &bq, &qv, 1, nv, -1, 1, "qdot") < 0) return NULL;

    tc_task tasks[TC_CODES]; /* by code: T_ee, T_ic, T_ns, T_ee.p, T_ee.R */
    int uses[TC_CODES] = {0, 0, 0, 0, 0};
    for (int i = 0; i < na; i++)
        for (int k = 0; k < self->deflen[act[i]]; k++) uses[self->defs[act[i]][k]] = 1;
    /* T_ee: xdot = [v_ref + K_p e (clipped); K_o vee(log(R0 R^T))] on the frame's Jacobian */
    if (uses[0] || uses[3] || uses[4]) {
        double P[3], e[3], E[9], wr[3];
        for (int i = 0; i < 3; i++) P[i] = V1(self->p_ee, i), e[i] = pr[i] - P[i];
        const double n2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
        if (n2 > self->e_max2) {
            const double k = sqrt(self->e_max2 / n2);
            e[0] *= k, e[1] *= k, e[2] *= k;
        }
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                E[3 * i + j] = self->R0[3 * i] * V2(self->R_ee, j, 0) +
                               self->R0[3 * i + 1] * V2(self->R_ee, j, 1) +
                               self->R0[3 * i + 2] * V2(self->R_ee, j, 2);
        const view Ev = {E, 3, 1, 3, 3};
        log3_c(Ev, wr);
        tc_task *t = &tasks[0];
        t->m = 6;
        for (int i = 0; i < 3; i++) {
            t->xdot[i] = vr[i] + self->kp * e[i];
            t->xdot[3 + i] = self->ko * wr[i];
        }
        tc_point_jacobian(self, self->ee_mask, P, 0, 6, t->J);
        for (int h = 0; h < 2; h++) { /* T_ee.p, T_ee.R: rows 0-2 and 3-5 */
            tc_task *u = &tasks[3 + h];
            u->m = 3;
            for (int i = 0; i < 3; i++) {
                u->xdot[i] = t->xdot[3 * h + i];
                for (Py_ssize_t c = 0; c < nv; c++) u->J[i * nv + c] = t->J[(3 * h + i) * nv + c];
            }
        }
    }
    /* T_ns: the null-space frame's position, v_ref + K_p e (clipped), 3 rows */
    if (uses[2]) {
        const Py_ssize_t k = k_ns < 0 ? 0 : (k_ns < self->kend ? k_ns : self->kend);
        double P[3], e[3];
        for (int i = 0; i < 3; i++) P[i] = V1(self->p_ns, i), e[i] = V2(self->P_ns, k, i) - P[i];
        const double n2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
        if (n2 > self->e_max2) {
            const double s = sqrt(self->e_max2 / n2);
            e[0] *= s, e[1] *= s, e[2] *= s;
        }
        tc_task *t = &tasks[2];
        t->m = 3;
        for (int i = 0; i < 3; i++)
            t->xdot[i] = (k < self->kend ? V2(self->V_ns, k, i) : 0.0) + self->kp * e[i];
        tc_point_jacobian(self, self->ns_mask, P, 0, 3, t->J);
    }
    /* T_ic: eq. 6 at the contact point (TTCController._ic_term) */
    if (uses[1]) {
        tc_task *t = &tasks[1];
        const int along = self->along;
        const double fx = self->f[0], fy = self->f[1], fz = self->f[2];
        if (along) {
            const double f2 = fx * fx + fy * fy + fz * fz;
            if (f2 >= self->dmin * self->dmin) {
                const double k = 1.0 / sqrt(f2);
                self->n[0] = fx * k, self->n[1] = fy * k, self->n[2] = fz * k;
                self->have_n = 1;
            }
        }
        t->m = along ? 1 : 3;
        if (self->cj < 0 || (along && !self->have_n)) { /* no row the IK can use */
            for (Py_ssize_t i = 0; i < t->m * nv; i++) t->J[i] = 0.0;
            for (int i = 0; i < t->m; i++) t->xdot[i] = 0.0;
        } else {
            const int j = self->cj;
            const view R = self->jR[j];
            double r[3], o[3], Jl[6 * NV_MAX];
            for (int i = 0; i < 3; i++) {
                o[i] = V1(self->jo[j], i);
                r[i] = self->have_d ? self->d[i]
                                    : V2(R, i, 0) * self->local[0] + V2(R, i, 1) * self->local[1] +
                                          V2(R, i, 2) * self->local[2];
            }
            tc_point_jacobian(self, self->jmask + (Py_ssize_t)j * nv, o, 0, 6, Jl); /* at o */
            const double rx = r[0], ry = r[1], rz = r[2];
            if (along) { /* n^T J_C = [n; r x n]^T J (push_row) */
                const double n0 = self->n[0], n1 = self->n[1], n2 = self->n[2];
                const double a[6] = {n0, n1, n2, ry * n2 - rz * n1, rz * n0 - rx * n2,
                                     rx * n1 - ry * n0};
                for (Py_ssize_t c = 0; c < nv; c++) {
                    double sum = 0.0;
                    for (int i = 0; i < 6; i++) sum += a[i] * Jl[i * nv + c];
                    t->J[c] = sum;
                }
                t->xdot[0] = self->c * (n0 * fx + n1 * fy + n2 * fz);
            } else { /* J_C = Jv - [r]x Jw (point_jacobian_rows) */
                for (Py_ssize_t c = 0; c < nv; c++) {
                    const double w0 = Jl[3 * nv + c], w1 = Jl[4 * nv + c], w2 = Jl[5 * nv + c];
                    t->J[c] = Jl[c] + (rz * w1 - ry * w2);
                    t->J[nv + c] = Jl[nv + c] + (-rz * w0 + rx * w2);
                    t->J[2 * nv + c] = Jl[2 * nv + c] + (ry * w0 - rx * w1);
                }
                t->xdot[0] = self->c * fx, t->xdot[1] = self->c * fy, t->xdot[2] = self->c * fz;
            }
        }
    }
    /* the stacks, eq. 1's blend and Theorem 1's bound */
    double qdots[TC_LMAX][NV_MAX], qdot[NV_MAX], bound = 0.0;
    int err = 0;
    for (Py_ssize_t c = 0; c < nv; c++) qdot[c] = 0.0;
    for (int i = 0; i < na && !err; i++) {
        const int j = act[i];
        err = tc_solve(self, j, tasks, qdots[j]);
        const double nj = tc_norm(qdots[j], nv);
        if (nj > bound) bound = nj;
        const double wj = w[j];
        if (na == 1 && wj == 1.0)
            for (Py_ssize_t c = 0; c < nv; c++) qdot[c] = qdots[j][c];
        else
            for (Py_ssize_t c = 0; c < nv; c++) qdot[c] += wj * qdots[j][c];
    }
    /* joint speed limits: the part beyond qdot^0 scaled (TTCController._speed_limit); every
     * definition holds T_ee (and T_ns), so definition 0's tasks are built */
    if (!err && self->have_vmax) {
        double ratio = 0.0;
        for (Py_ssize_t c = 0; c < nv; c++) {
            const double x = fabs(qdot[c] * self->inv_vmax[c]);
            if (x > ratio) ratio = x;
        }
        if (ratio > 1.0) {
            if (act[0] != 0) err = tc_solve(self, 0, tasks, qdots[0]);
            const double *q0 = qdots[0], *v = self->v_max;
            if (!err) {
                double alpha = 1.0;
                int inside = 1;
                for (Py_ssize_t c = 0; c < nv; c++) inside = inside && fabs(q0[c]) <= v[c];
                if (inside) {
                    for (Py_ssize_t c = 0; c < nv; c++) {
                        const double dc = qdot[c] - q0[c];
                        if (fabs(dc) > 1e-12) {
                            const double hi = (copysign(v[c], dc) - q0[c]) / dc; /* >= 0 */
                            if (hi < alpha) alpha = hi;
                        }
                    }
                } else {
                    alpha = 0.0;
                }
                for (Py_ssize_t c = 0; c < nv; c++) qdot[c] = q0[c] + alpha * (qdot[c] - q0[c]);
                const double n0 = tc_norm(q0, nv);
                if (n0 > bound) bound = n0;
                /* the orientation below the position yields first (_speed_limit): from the
                 * position level's qdot^p, the orientation's part scaled by beta */
                if (!inside && self->defs[0][0] == 3) {
                    double qp[NV_MAX];
                    err = tc_solve_levels(self, 0, 1, tasks, qp);
                    if (!err) {
                        int inside_p = 1;
                        for (Py_ssize_t c = 0; c < nv; c++) inside_p = inside_p && fabs(qp[c]) <= v[c];
                        double beta = 0.0;
                        if (inside_p) {
                            int any = 0;
                            beta = 1.0;
                            for (Py_ssize_t c = 0; c < nv; c++) {
                                const double dc = q0[c] - qp[c];
                                if (fabs(dc) > 1e-12) {
                                    const double hi = (copysign(v[c], dc) - qp[c]) / dc;
                                    if (!any || hi < beta) beta = hi < 1.0 ? hi : 1.0;
                                    any = 1;
                                }
                            }
                            if (!any) beta = 0.0;
                        }
                        for (Py_ssize_t c = 0; c < nv; c++) qdot[c] = qp[c] + beta * (q0[c] - qp[c]);
                        const double np_ = tc_norm(qp, nv);
                        if (np_ > bound) bound = np_;
                    }
                }
                double r2 = 0.0;
                for (Py_ssize_t c = 0; c < nv; c++) {
                    const double x = fabs(qdot[c] * self->inv_vmax[c]);
                    if (x > r2) r2 = x;
                }
                if (r2 > 1.0)
                    for (Py_ssize_t c = 0; c < nv; c++) qdot[c] /= r2;
            }
        }
    }
    if (!err && nargs == 12 && self->brake > 0.0) { /* TTCController._brake on q_d */
        Py_buffer bd;
        view qd_ref;
        if (get_view(args[8], &bd, &qd_ref, 1, nv, -1, 0, "q_d") < 0) {
            PyBuffer_Release(&bq);
            return NULL;
        }
        const double k = 1.0 / self->brake;
        for (Py_ssize_t c = 0; c < nv; c++) {
            const double lo = (self->q_min[c] - V1(qd_ref, c)) * k;
            const double hi = (self->q_max[c] - V1(qd_ref, c)) * k;
            if (qdot[c] < lo) qdot[c] = lo;
            if (qdot[c] > hi) qdot[c] = hi;
        }
        PyBuffer_Release(&bd);
    }
    if (!err)
        for (Py_ssize_t c = 0; c < nv; c++) V1(qv, c) = qdot[c];
    PyBuffer_Release(&bq);
    if (err) {
        PyErr_SetString(PyExc_ArithmeticError, "TTCCore.step: the SVD did not converge");
        return NULL;
    }
    if (nargs == 12 && tc_servo_step(self, args + 6, qdot) < 0) return NULL;
    return PyFloat_FromDouble(bound);
}

static PyMethodDef TTCCore_methods[] = {
    {"contact", (PyCFunction)(void (*)(void))TTCCore_contact, METH_FASTCALL,
     "contact(j, point, f_e) -> ||f_e|| [N]: this step's force estimate (j = -1: none)."},
    {"servo", (PyCFunction)(void (*)(void))TTCCore_servo, METH_FASTCALL,
     "servo(g, M, Kp, Kd, q_min, q_max, dt, feedforward): hold the joint servo's terms, so "
     "step(..., q, qd, q_d, qdot_prev, tau, q_d_next) also computes its torque."},
    {"step", (PyCFunction)(void (*)(void))TTCCore_step, METH_FASTCALL,
     "step(w, active, p_ref, v_ref, k_ns, qdot) -> bound: TTC's blended, speed-limited qdot "
     "(nv,) [rad/s] into qdot; returns max_j ||qdot^j|| (with ||qdot^0|| when limited)."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject TTCCoreType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "kinteach.native._kernels.TTCCore",
    .tp_basicsize = sizeof(TTCCore),
    .tp_dealloc = (destructor)TTCCore_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "TTCCore(J, ee, R0, ee_mask, ns, joints, definitions, along, gains, v_max): one "
              "step of TTC's velocity law ([Saveriano2015] eqs. 1, 6) on held Pinocchio views.",
    .tp_methods = TTCCore_methods,
    .tp_new = TTCCore_new,
};

static int ttc_core_module_init(PyObject *m) {
    if (PyType_Ready(&TTCCoreType) < 0) return -1;
    Py_INCREF(&TTCCoreType);
    if (PyModule_AddObject(m, "TTCCore", (PyObject *)&TTCCoreType) < 0) {
        Py_DECREF(&TTCCoreType);
        return -1;
    }
    return 0;
}

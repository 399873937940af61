/* Included by _kernels.c (see there): the force estimator's contact resolution in one call.
 *
 * ContactResolver(J, chains, thresholds, damping, residual_rel, axis_tol, tie_rel, owner=None)
 *   is built once per (ForceEstimator, pinocchio Data). It holds, for the object's lifetime,
 *   the buffers of
 *     J          (6, nv) data.J: the world-frame joint Jacobian columns [v at the world
 *                origin; w] (a zero-copy, column-major view into the Data; updated in place by
 *                computeAllTerms / computeJointJacobians),
 *     origins    per chain joint, data.oMi[j].translation (3,) (zero-copy, updated in place),
 *     rotations  per chain joint, data.oMi[j].rotation (3, 3) (zero-copy, column-major),
 *   and copies of the constants: each chain's dofs, link-end offsets (n, 3) [m] and supports
 *   (the dofs that move joint j: model.supports[j] -> idx_vs), the thresholds (nv,) [Nm], the
 *   force damping lambda [m] and kinteach.estimation.contact's RESIDUAL_REL, AXIS_TOL_M and
 *   TIE_REL (passed from Python: one source of truth). ``owner`` (the pinocchio Data) is kept
 *   referenced so the buffers stay valid.
 *   ``chains``: a sequence of (dofs, offsets, origins, rotations, supports) tuples, one per
 *   chain: dofs a sequence of n ints, offsets an (n, 3) float64 array, origins / rotations
 *   sequences of n float64 buffers (3,) / (3, 3), supports a sequence of n sequences of ints.
 *
 * resolve(tau_e (nv,), hint_chain, hint_index, p (3,), f (3,)) -> (chain, index) | None does
 *   what ForceEstimator.step does after the observer (the Python path stays the reference):
 *   - contact_index on every chain (the last joint with |tau_e| > threshold); the deepest index
 *     wins, an earlier chain keeps a tie (the Python loop's strict ">"); None: no contact;
 *   - the hint (the previous step's (chain, index), -1 for none) counts when it names that chain;
 *   - resolve_contact: tolerance residual_rel |tau_e|; the hint first, then the threshold
 *     rule's link, then the distal links whose end lies within axis_tol of the axes of the
 *     joints in between, each needing a residual below the best by tie_rel of the tolerance;
 *   - each candidate is _candidate's kernel path operation for operation: p = R offset + o, the
 *     joint's LOCAL_WORLD_ALIGNED columns (v - o x w; w), as pinocchio's getJointJacobian
 *     forms them (bit-identical, measured), then contact_force's J_C = Jv - [p - o]x Jw, damped
 *     solve by cofactors and residual. Columns of dofs not supporting the joint are zero.
 *   p, f receive the chosen contact point [m, world] and force [N, world].
 candidate(tau_e, chain, index, p, f, J_C | None) -> residual: one link end's point, force,
 *   residual and J_C, as contact._candidate gives them (the tests compare the two).
 * No allocation per call (the (chain, index) result tuple aside); ValueError/TypeError on bad
 * arguments.
 */

#define CR_J_ROWS 6

typedef struct {
    Py_ssize_t n;        /* joints on the chain */
    Py_ssize_t *dof;     /* (n,) velocity index of each joint */
    double *off;         /* (n, 3) the link end in the joint's frame [m] */
    view *o, *R;         /* (n,) oMi[j].translation (3,), oMi[j].rotation (3, 3) */
    Py_buffer *bo, *bR;  /* their buffers, held */
    Py_ssize_t *sup0;    /* (n + 1,) start of each joint's supporting dofs in sup */
    Py_ssize_t *sup;     /* supporting dofs, concatenated */
} cr_chain;

typedef struct {
    PyObject_HEAD
    Py_ssize_t nv, nchains;
    view J;
    Py_buffer bJ;
    double thr[NV_MAX];
    double damping, residual_rel, axis_tol, tie_rel;
    cr_chain *chains;
    PyObject *keep; /* (J, chains, owner): the buffers' exporters stay alive */
} ContactResolverObject;

static void cr_free_chains(ContactResolverObject *s) {
    if (s->chains == NULL) return;
    for (Py_ssize_t c = 0; c < s->nchains; c++) {
        cr_chain *ch = &s->chains[c];
        for (Py_ssize_t i = 0; i < ch->n; i++) {
            if (ch->bo) PyBuffer_Release(&ch->bo[i]);
            if (ch->bR) PyBuffer_Release(&ch->bR[i]);
        }
        PyMem_Free(ch->dof);
        PyMem_Free(ch->off);
        PyMem_Free(ch->o);
        PyMem_Free(ch->R);
        PyMem_Free(ch->bo);
        PyMem_Free(ch->bR);
        PyMem_Free(ch->sup0);
        PyMem_Free(ch->sup);
    }
    PyMem_Free(s->chains);
    s->chains = NULL;
}

static void cr_dealloc(ContactResolverObject *s) {
    cr_free_chains(s);
    PyBuffer_Release(&s->bJ);
    Py_XDECREF(s->keep);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

/* An int in [0, nv) from a Python object; -1 with an exception set. */
static Py_ssize_t cr_dof(PyObject *o, Py_ssize_t nv, const char *what) {
    const Py_ssize_t k = PyNumber_AsSsize_t(o, PyExc_OverflowError);
    if (k == -1 && PyErr_Occurred()) {
        PyErr_Format(PyExc_TypeError, "%s: an int is required", what);
        return -1;
    }
    if (k < 0 || k >= nv) {
        PyErr_Format(PyExc_ValueError, "%s: dof %zd outside [0, %zd)", what, k, nv);
        return -1;
    }
    return k;
}

/* Fill chain ``ch`` from the tuple (dofs, offsets, origins, rotations, supports). */
static int cr_chain_init(cr_chain *ch, PyObject *spec, Py_ssize_t nv) {
    if (!PyTuple_Check(spec) || PyTuple_GET_SIZE(spec) != 5) {
        PyErr_SetString(PyExc_TypeError,
                        "chains: each chain is a tuple (dofs, offsets, origins, rotations, "
                        "supports)");
        return -1;
    }
    PyObject *seq[5] = {NULL, NULL, NULL, NULL, NULL};
    static const char *names[5] = {"dofs", "offsets", "origins", "rotations", "supports"};
    int rc = -1;
    Py_buffer boff = {0};
    for (int k = 0; k < 5; k++) {
        if (k == 1) continue; /* offsets: a buffer */
        seq[k] = PySequence_Fast(PyTuple_GET_ITEM(spec, k), "");
        if (seq[k] == NULL) {
            PyErr_Format(PyExc_TypeError, "chains: %s must be a sequence", names[k]);
            goto done;
        }
    }
    const Py_ssize_t n = PySequence_Fast_GET_SIZE(seq[0]);
    if (n < 1 || n > NV_MAX) {
        PyErr_Format(PyExc_ValueError, "chains: dofs has %zd joints; 1 to %d are allowed", n,
                     NV_MAX);
        goto done;
    }
    for (int k = 2; k < 5; k++)
        if (PySequence_Fast_GET_SIZE(seq[k]) != n) {
            PyErr_Format(PyExc_ValueError, "chains: %s has %zd entries where %zd are required",
                         names[k], PySequence_Fast_GET_SIZE(seq[k]), n);
            goto done;
        }
    ch->dof = PyMem_Calloc((size_t)n, sizeof(Py_ssize_t));
    ch->off = PyMem_Calloc((size_t)(3 * n), sizeof(double));
    ch->o = PyMem_Calloc((size_t)n, sizeof(view));
    ch->R = PyMem_Calloc((size_t)n, sizeof(view));
    ch->bo = PyMem_Calloc((size_t)n, sizeof(Py_buffer));
    ch->bR = PyMem_Calloc((size_t)n, sizeof(Py_buffer));
    ch->sup0 = PyMem_Calloc((size_t)(n + 1), sizeof(Py_ssize_t));
    if (!ch->dof || !ch->off || !ch->o || !ch->R || !ch->bo || !ch->bR || !ch->sup0) {
        PyErr_NoMemory();
        goto done;
    }
    ch->n = n; /* from here on cr_free_chains releases what was acquired (obj NULL: no-op) */
    view off;
    if (get_view(PyTuple_GET_ITEM(spec, 1), &boff, &off, 2, n, 3, 0, "offsets") < 0) goto done;
    Py_ssize_t nsup = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        ch->dof[i] = cr_dof(PySequence_Fast_GET_ITEM(seq[0], i), nv, "dofs");
        if (ch->dof[i] < 0) goto done;
        for (int a = 0; a < 3; a++) ch->off[3 * i + a] = V2(off, i, a);
        if (get_view(PySequence_Fast_GET_ITEM(seq[2], i), &ch->bo[i], &ch->o[i], 1, 3, -1, 0,
                     "origins") < 0 ||
            get_view(PySequence_Fast_GET_ITEM(seq[3], i), &ch->bR[i], &ch->R[i], 2, 3, 3, 0,
                     "rotations") < 0)
            goto done;
        const Py_ssize_t m = PySequence_Size(PySequence_Fast_GET_ITEM(seq[4], i));
        if (m < 0) {
            PyErr_Format(PyExc_TypeError, "chains: supports[%zd] must be a sequence of dofs", i);
            goto done;
        }
        if (m > nv) {
            PyErr_Format(PyExc_ValueError, "chains: supports[%zd] has %zd dofs; at most %zd",
                         i, m, nv);
            goto done;
        }
        nsup += m;
        ch->sup0[i + 1] = nsup;
    }
    ch->sup = PyMem_Calloc((size_t)(nsup > 0 ? nsup : 1), sizeof(Py_ssize_t));
    if (!ch->sup) {
        PyErr_NoMemory();
        goto done;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *s = PySequence_Fast(PySequence_Fast_GET_ITEM(seq[4], i), "supports");
        if (s == NULL) goto done;
        for (Py_ssize_t k = 0; k < ch->sup0[i + 1] - ch->sup0[i]; k++) {
            const Py_ssize_t d = cr_dof(PySequence_Fast_GET_ITEM(s, k), nv, "supports");
            if (d < 0) {
                Py_DECREF(s);
                goto done;
            }
            ch->sup[ch->sup0[i] + k] = d;
        }
        Py_DECREF(s);
    }
    rc = 0;
done:
    PyBuffer_Release(&boff);
    for (int k = 0; k < 5; k++) Py_XDECREF(seq[k]);
    return rc;
}

static PyObject *cr_new(PyTypeObject *type, PyObject *args, PyObject *kw) {
    static char *kwlist[] = {"J", "chains", "thresholds", "damping", "residual_rel", "axis_tol",
                             "tie_rel", "owner", NULL};
    PyObject *oJ, *ochains, *othr, *owner = Py_None;
    double damping, residual_rel, axis_tol, tie_rel;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOdddd|O:ContactResolver", kwlist, &oJ,
                                     &ochains, &othr, &damping, &residual_rel, &axis_tol,
                                     &tie_rel, &owner))
        return NULL;
    if (!(damping >= 0.0) || !(residual_rel >= 0.0) || !(axis_tol >= 0.0) || !(tie_rel >= 0.0)) {
        PyErr_SetString(PyExc_ValueError,
                        "ContactResolver: damping, residual_rel, axis_tol and tie_rel must be "
                        ">= 0");
        return NULL;
    }
    ContactResolverObject *s = (ContactResolverObject *)type->tp_alloc(type, 0);
    if (s == NULL) return NULL; /* tp_alloc zeroes: bJ.obj NULL, chains NULL */
    s->damping = damping, s->residual_rel = residual_rel, s->axis_tol = axis_tol;
    s->tie_rel = tie_rel;
    PyObject *chains = NULL;
    if (get_view(oJ, &s->bJ, &s->J, 2, CR_J_ROWS, -1, 0, "J") < 0) goto fail;
    s->nv = s->J.n1;
    if (s->nv < 1 || s->nv > NV_MAX) {
        PyErr_Format(PyExc_ValueError, "J: %zd columns; 1 to %d are allowed", s->nv, NV_MAX);
        goto fail;
    }
    {
        Py_buffer bt;
        view t;
        if (get_view(othr, &bt, &t, 1, s->nv, -1, 0, "thresholds") < 0) goto fail;
        for (Py_ssize_t k = 0; k < s->nv; k++) s->thr[k] = V1(t, k);
        PyBuffer_Release(&bt);
    }
    chains = PySequence_Fast(ochains, "chains: a sequence of chain tuples is required");
    if (chains == NULL) goto fail;
    const Py_ssize_t nc = PySequence_Fast_GET_SIZE(chains);
    if (nc < 1) {
        PyErr_SetString(PyExc_ValueError, "chains: at least one chain is required");
        goto fail;
    }
    s->chains = PyMem_Calloc((size_t)nc, sizeof(cr_chain));
    if (s->chains == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    s->nchains = nc;
    for (Py_ssize_t c = 0; c < nc; c++)
        if (cr_chain_init(&s->chains[c], PySequence_Fast_GET_ITEM(chains, c), s->nv) < 0)
            goto fail;
    s->keep = PyTuple_Pack(3, oJ, chains, owner);
    if (s->keep == NULL) goto fail;
    Py_DECREF(chains);
    return (PyObject *)s;
fail:
    Py_XDECREF(chains);
    Py_DECREF(s);
    return NULL;
}

/* The contact at the end of link c of ch: p (3,) [m, world] and J_C (3, nv) [m/rad], as
 * contact_point + getJointJacobian(LOCAL_WORLD_ALIGNED) + contact_force form them, operation
 * for operation. */
static void cr_point_jacobian(const ContactResolverObject *s, const cr_chain *ch, Py_ssize_t c,
                              double JC[3][NV_MAX], double p[3]) {
    const view J = s->J, o = ch->o[c], R = ch->R[c];
    const double *off = ch->off + 3 * c;
    const double o0 = V1(o, 0), o1 = V1(o, 1), o2 = V1(o, 2);
    double r[3];
    for (int i = 0; i < 3; i++) {
        p[i] = V2(R, i, 0) * off[0] + V2(R, i, 1) * off[1] + V2(R, i, 2) * off[2] + V1(o, i);
        r[i] = p[i] - V1(o, i);
    }
    for (Py_ssize_t k = 0; k < s->nv; k++) JC[0][k] = JC[1][k] = JC[2][k] = 0.0;
    for (Py_ssize_t m = ch->sup0[c]; m < ch->sup0[c + 1]; m++) {
        const Py_ssize_t k = ch->sup[m];
        const double w0 = V2(J, 3, k), w1 = V2(J, 4, k), w2 = V2(J, 5, k);
        /* LOCAL_WORLD_ALIGNED linear part: v - o x w (pinocchio's getJointJacobian) */
        const double l0 = V2(J, 0, k) - (o1 * w2 - o2 * w1);
        const double l1 = V2(J, 1, k) - (o2 * w0 - o0 * w2);
        const double l2 = V2(J, 2, k) - (o0 * w1 - o1 * w0);
        /* J_C = Jv - [r]x Jw (contact_force) */
        JC[0][k] = l0 - (-r[2] * w1 + r[1] * w2);
        JC[1][k] = l1 - (r[2] * w0 - r[0] * w2);
        JC[2][k] = l2 - (-r[1] * w0 + r[0] * w1);
    }
}

/* The damped force and residual of J_C (force_of_jc in _kernels.c, contact_force's). */
static double cr_force(const ContactResolverObject *s, double JC[3][NV_MAX], const view tau,
                       double f[3]) {
    return force_of_jc(JC, s->nv, tau, s->damping, f);
}

/* _on_axes: every joint of ch at positions [lo, hi] within axis_tol of the point (J_C's column
 * norms are the point's distances to the axes). */
static int cr_on_axes(const ContactResolverObject *s, const cr_chain *ch, double JC[3][NV_MAX],
                      Py_ssize_t lo, Py_ssize_t hi) {
    const double tol2 = s->axis_tol * s->axis_tol;
    for (Py_ssize_t k = lo; k <= hi; k++) {
        const Py_ssize_t d = ch->dof[k];
        const double cx = JC[0][d], cy = JC[1][d], cz = JC[2][d];
        if (cx * cx + cy * cy + cz * cz > tol2) return 0;
    }
    return 1;
}

/* resolve_contact on chain ch from the threshold rule's index i; the chosen index. */
static Py_ssize_t cr_resolve_chain(const ContactResolverObject *s, const cr_chain *ch,
                                   Py_ssize_t i, Py_ssize_t hint, const view tau, double p[3],
                                   double f[3]) {
    double JC[3][NV_MAX], tt = 0.0;
    for (Py_ssize_t k = 0; k < s->nv; k++) tt += V1(tau, k) * V1(tau, k);
    const double tol = s->residual_rel * sqrt(tt);
    if (hint >= 0 && hint > i && hint < ch->n) {
        cr_point_jacobian(s, ch, hint, JC, p);
        if (cr_force(s, JC, tau, f) <= tol) return hint;
    }
    cr_point_jacobian(s, ch, i, JC, p);
    const double res = cr_force(s, JC, tau, f);
    if (res <= tol) return i;
    double best = res, bp[3], bf[3];
    Py_ssize_t best_c = i;
    const double margin = s->tie_rel * tol;
    for (Py_ssize_t c = i + 1; c < ch->n; c++) {
        double pc[3], fc[3];
        cr_point_jacobian(s, ch, c, JC, pc);
        if (!cr_on_axes(s, ch, JC, i + 1, c)) continue; /* not a hidden contact */
        const double rc = cr_force(s, JC, tau, fc);
        if (rc < best - margin) { /* ties (coinciding link ends) keep the proximal link */
            best = rc, best_c = c;
            memcpy(bp, pc, sizeof bp);
            memcpy(bf, fc, sizeof bf);
        }
    }
    if (best_c != i && best <= tol) {
        memcpy(p, bp, sizeof bp);
        memcpy(f, bf, sizeof bf);
        return best_c;
    }
    return i; /* p, f still hold link i's candidate: the distal ones went to pc, fc */
}

static PyObject *cr_resolve(ContactResolverObject *s, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError,
                        "resolve(tau_e, hint_chain, hint_index, p, f) takes 5 arguments");
        return NULL;
    }
    const Py_ssize_t hc = PyNumber_AsSsize_t(args[1], PyExc_OverflowError);
    if (hc == -1 && PyErr_Occurred()) return NULL;
    const Py_ssize_t hi = PyNumber_AsSsize_t(args[2], PyExc_OverflowError);
    if (hi == -1 && PyErr_Occurred()) return NULL;
    Py_buffer bt, bp, bf;
    view tau, vp, vf;
    if (get_view(args[0], &bt, &tau, 1, s->nv, -1, 0, "tau_e") < 0) return NULL;
    if (get_view(args[3], &bp, &vp, 1, 3, -1, 1, "p") < 0) {
        PyBuffer_Release(&bt);
        return NULL;
    }
    if (get_view(args[4], &bf, &vf, 1, 3, -1, 1, "f") < 0) {
        PyBuffer_Release(&bt);
        PyBuffer_Release(&bp);
        return NULL;
    }
    /* contact_index per chain: the deepest wins, an earlier chain keeps a tie */
    Py_ssize_t best = -1, best_i = -1;
    for (Py_ssize_t c = 0; c < s->nchains; c++) {
        const cr_chain *ch = &s->chains[c];
        for (Py_ssize_t i = ch->n - 1; i >= 0; i--) {
            const Py_ssize_t d = ch->dof[i];
            if (fabs(V1(tau, d)) > s->thr[d]) {
                if (i > best_i) best = c, best_i = i;
                break;
            }
        }
    }
    PyObject *out;
    if (best < 0) {
        out = Py_NewRef(Py_None);
    } else {
        double p[3], f[3];
        const Py_ssize_t i = cr_resolve_chain(s, &s->chains[best], best_i, hc == best ? hi : -1,
                                              tau, p, f);
        for (int a = 0; a < 3; a++) V1(vp, a) = p[a], V1(vf, a) = f[a];
        out = Py_BuildValue("(nn)", best, i);
    }
    PyBuffer_Release(&bt);
    PyBuffer_Release(&bp);
    PyBuffer_Release(&bf);
    return out;
}

/* candidate(tau_e, chain, index, p, f, J_C | None) -> residual: one link end's point, force
 * and residual (and its J_C (3, nv)), as contact._candidate gives them (for tests). */
static PyObject *cr_candidate(ContactResolverObject *s, PyObject *const *args,
                              Py_ssize_t nargs) {
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError,
                        "candidate(tau_e, chain, index, p, f, J_C) takes 6 arguments");
        return NULL;
    }
    const Py_ssize_t c = PyNumber_AsSsize_t(args[1], PyExc_OverflowError);
    if (c == -1 && PyErr_Occurred()) return NULL;
    const Py_ssize_t i = PyNumber_AsSsize_t(args[2], PyExc_OverflowError);
    if (i == -1 && PyErr_Occurred()) return NULL;
    if (c < 0 || c >= s->nchains) {
        PyErr_Format(PyExc_ValueError, "chain: %zd outside [0, %zd)", c, s->nchains);
        return NULL;
    }
    if (i < 0 || i >= s->chains[c].n) {
        PyErr_Format(PyExc_ValueError, "index: %zd outside [0, %zd)", i, s->chains[c].n);
        return NULL;
    }
    Py_buffer b[4] = {{0}};
    view v[4];
    PyObject *out = NULL;
    if (get_view(args[0], &b[0], &v[0], 1, s->nv, -1, 0, "tau_e") < 0 ||
        get_view(args[3], &b[1], &v[1], 1, 3, -1, 1, "p") < 0 ||
        get_view(args[4], &b[2], &v[2], 1, 3, -1, 1, "f") < 0 ||
        (args[5] != Py_None && get_view(args[5], &b[3], &v[3], 2, 3, s->nv, 1, "J_C") < 0))
        goto done;
    double JC[3][NV_MAX], p[3], f[3];
    cr_point_jacobian(s, &s->chains[c], i, JC, p);
    const double res = cr_force(s, JC, v[0], f);
    for (int a = 0; a < 3; a++) V1(v[1], a) = p[a], V1(v[2], a) = f[a];
    if (args[5] != Py_None)
        for (int a = 0; a < 3; a++)
            for (Py_ssize_t k = 0; k < s->nv; k++) V2(v[3], a, k) = JC[a][k];
    out = PyFloat_FromDouble(res);
done:
    for (int k = 0; k < 4; k++) PyBuffer_Release(&b[k]);
    return out;
}

static PyMethodDef cr_methods[] = {
    {"resolve", (PyCFunction)(void (*)(void))cr_resolve, METH_FASTCALL,
     "resolve(tau_e, hint_chain, hint_index, p, f) -> (chain, index) or None: the contact "
     "link of ForceEstimator.step (threshold rule over the chains, hint, hidden distal "
     "contacts); p (3,) [m] and f (3,) [N] receive its point and force."},
    {"candidate", (PyCFunction)(void (*)(void))cr_candidate, METH_FASTCALL,
     "candidate(tau_e, chain, index, p, f, J_C) -> residual [Nm]: the contact at the end of "
     "link index of chain: point p (3,) [m], force f (3,) [N], J_C (3, nv) (or None)."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject ContactResolverType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "kinteach.native._kernels.ContactResolver",
    .tp_basicsize = sizeof(ContactResolverObject),
    .tp_dealloc = (destructor)cr_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "ContactResolver(J, chains, thresholds, damping, residual_rel, axis_tol, tie_rel, "
              "owner=None): ForceEstimator's contact resolution over zero-copy views of a "
              "pinocchio Data (kinteach.estimation.contact.contact_resolver builds it).",
    .tp_methods = cr_methods,
    .tp_new = cr_new,
};

static int contact_resolve_module_init(PyObject *m) {
    if (PyType_Ready(&ContactResolverType) < 0) return -1;
    return PyModule_AddObjectRef(m, "ContactResolver", (PyObject *)&ContactResolverType);
}

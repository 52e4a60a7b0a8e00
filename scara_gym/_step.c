/* The 1 kHz step of Scara-Track-v0 in C: action check and clip -> mj_step -> observation, reward, info.
 *
 * It computes exactly what ScaraTrackEnv's Python step computes (same expressions, same order, same libm
 * calls, no FMA contraction), so both give bit-identical episodes; tests/test_step_kernel.py checks that.
 * It serves every env without measurement noise or rendering, with or without an inner controller (a Python
 * callable, called at every physics step as in the Python step); the env uses the Python step for the rest and
 * when this module is not built.
 *
 * It needs no MuJoCo header: the env hands over the address of mj_step in the already-loaded libmujoco and
 * the addresses of the mjData buffers it reads and writes (qpos, qvel, ctrl, warning[BADQACC].number), and the
 * kernel keeps the MjModel/MjData Python objects alive.
 *
 * mj_step is called directly, outside the Python bindings' error interception: an mju_error inside it would abort
 * the process instead of raising. This model (no contacts, a fixed arena use) raises none; MuJoCo's warnings (a bad
 * acceleration) are read from mjData.warning, as in the Python step.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#define NOBS 41
#define NBUF 45
#define NREF 25

typedef void (*mj_step_fn)(const void *m, void *d);

typedef struct {
    PyObject_HEAD
    PyObject *owner;      /* (model, data): keeps the buffers below alive */
    PyObject *action_fn;  /* the env's _action(action) -> list of 4 floats, raising ValueError */
    PyObject *inner;      /* the inner controller u(t, q, qd), or NULL */
    mj_step_fn mj_step;
    const void *m;
    void *d;
    double *qpos, *qvel, *ctrl;
    int *warning;
    int substeps;
    double effort[4];
    double a1, a2, d0, w_pos, inv_sp, w_ori, inv_so, max_pos, max_ori, vlim[4];
    double w_eff, control_dt, physics_dt;
    double residual[4];   /* ρ·τ_max: the action's scale under an inner controller */
    float obs_low[NOBS], obs_high[NOBS];
    /* episode */
    PyArrayObject *ref;   /* (n + 1, 25) float64, C-contiguous */
    double t0;
    long k, n_steps, clip_count;
    int bad_qacc, has_reset;
    double tau[4];
    PyObject *payload, *friction;  /* floats */
} Kernel;

static PyObject *S_t, *S_q, *S_qd, *S_q_true, *S_qd_true, *S_x, *S_x_ref, *S_reference, *S_error,
    *S_position_error, *S_orientation_error, *S_tau, *S_reward_position, *S_reward_orientation, *S_reward_effort,
    *S_clipped, *S_clip_count, *S_saturated, *S_payload_mass, *S_friction_scale, *S_diverged, *S_termination;
static PyObject *T_none, *T_diverged, *T_position, *T_orientation, *T_velocity;

/* Python's float %: the result takes the sign of the divisor (Objects/floatobject.c, float_rem). */
static double py_mod(double vx, double wx) {
    double mod = fmod(vx, wx);
    if (mod) {
        if ((wx < 0) != (mod < 0)) mod += wx;
    } else {
        mod = copysign(0.0, wx);
    }
    return mod;
}

static void *address(PyObject *value, const char *name) {
    void *p = PyLong_AsVoidPtr(value);
    if (p == NULL && !PyErr_Occurred()) PyErr_Format(PyExc_ValueError, "%s must be a non-null address", name);
    return p;
}

static int read_doubles(PyObject *seq, double *out, Py_ssize_t n, const char *name) {
    PyObject *fast = PySequence_Fast(seq, name);
    if (fast == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        Py_DECREF(fast);
        PyErr_Format(PyExc_ValueError, "%s must have %zd entries", name, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
}

/* GC support: an inner controller may hold the env, which holds the kernel. */
static int Kernel_traverse(Kernel *self, visitproc visit, void *arg) {
    Py_VISIT(self->owner);
    Py_VISIT(self->action_fn);
    Py_VISIT(self->inner);
    Py_VISIT(self->ref);
    Py_VISIT(self->payload);
    Py_VISIT(self->friction);
    return 0;
}

static int Kernel_clear(Kernel *self) {
    Py_CLEAR(self->owner);  /* a cleared kernel refuses to step: its addresses are no longer held */
    Py_CLEAR(self->action_fn);
    Py_CLEAR(self->inner);
    Py_CLEAR(self->ref);
    Py_CLEAR(self->payload);
    Py_CLEAR(self->friction);
    return 0;
}

static void Kernel_dealloc(Kernel *self) {
    PyObject_GC_UnTrack(self);
    Kernel_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Kernel(owner, action_fn, addresses, substeps, effort, hot, w_eff, control_dt, obs_low, obs_high,
 *        inner=None, residual=(0, 0, 0, 0), physics_dt=0.001)
 * addresses = (mj_step, model, data, qpos, qvel, ctrl, warning); hot = the env's _hot tuple (13 floats). */
static int Kernel_init(Kernel *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"owner", "action_fn", "addresses", "substeps", "effort", "hot", "w_eff", "control_dt",
                             "obs_low", "obs_high", "inner", "residual", "physics_dt", NULL};
    PyObject *owner, *action_fn, *addrs, *effort, *hot, *low, *high, *inner = Py_None, *residual = NULL;
    int substeps;
    double w_eff, control_dt, physics_dt = 0.001;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOOiOOddOO|OOd", kwlist, &owner, &action_fn, &addrs, &substeps,
                                     &effort, &hot, &w_eff, &control_dt, &low, &high, &inner, &residual,
                                     &physics_dt))
        return -1;
    if (inner != Py_None && !PyCallable_Check(inner)) {
        PyErr_SetString(PyExc_ValueError, "inner must be None or callable");
        return -1;
    }
    double res[4] = {0.0, 0.0, 0.0, 0.0};
    if (residual != NULL && read_doubles(residual, res, 4, "residual") < 0) return -1;
    if (!PyCallable_Check(action_fn)) {
        PyErr_SetString(PyExc_ValueError, "action_fn must be callable");
        return -1;
    }
    if (!PyTuple_Check(addrs) || PyTuple_GET_SIZE(addrs) != 7) {
        PyErr_SetString(PyExc_ValueError, "addresses must be a tuple of 7 addresses");
        return -1;
    }
    if (substeps < 1) {
        PyErr_SetString(PyExc_ValueError, "substeps must be >= 1");
        return -1;
    }
    void *p[7];
    static const char *names[7] = {"mj_step", "model", "data", "qpos", "qvel", "ctrl", "warning"};
    for (int i = 0; i < 7; i++) {
        p[i] = address(PyTuple_GET_ITEM(addrs, i), names[i]);
        if (p[i] == NULL) return -1;
    }
    double h[13], lo[NOBS], hi[NOBS];
    if (read_doubles(effort, self->effort, 4, "effort") < 0 || read_doubles(hot, h, 13, "hot") < 0 ||
        read_doubles(low, lo, NOBS, "obs_low") < 0 || read_doubles(high, hi, NOBS, "obs_high") < 0)
        return -1;
    self->mj_step = (mj_step_fn)p[0];
    self->m = p[1];
    self->d = p[2];
    self->qpos = (double *)p[3];
    self->qvel = (double *)p[4];
    self->ctrl = (double *)p[5];
    self->warning = (int *)p[6];
    self->substeps = substeps;
    self->a1 = h[0], self->a2 = h[1], self->d0 = h[2], self->w_pos = h[3], self->inv_sp = h[4];
    self->w_ori = h[5], self->inv_so = h[6], self->max_pos = h[7], self->max_ori = h[8];
    for (int i = 0; i < 4; i++) self->vlim[i] = h[9 + i];
    self->w_eff = w_eff;
    self->control_dt = control_dt;
    self->physics_dt = physics_dt;
    for (int i = 0; i < 4; i++) self->residual[i] = res[i];
    Py_XSETREF(self->inner, inner == Py_None ? NULL : Py_NewRef(inner));
    for (int i = 0; i < NOBS; i++) self->obs_low[i] = (float)lo[i], self->obs_high[i] = (float)hi[i];
    Py_INCREF(owner);
    Py_XSETREF(self->owner, owner);
    Py_INCREF(action_fn);
    Py_XSETREF(self->action_fn, action_fn);
    self->has_reset = 0;
    self->k = self->n_steps = self->clip_count = 0;
    return 0;
}

/* A read-only float64 view [start, stop) of buf. */
static PyObject *view(PyObject *buf, npy_intp start, npy_intp stop) {
    npy_intp n = stop - start;
    double *data = (double *)PyArray_DATA((PyArrayObject *)buf) + start;
    PyObject *v = PyArray_New(&PyArray_Type, 1, &n, NPY_DOUBLE, NULL, data, 0, NPY_ARRAY_C_CONTIGUOUS |
                              NPY_ARRAY_ALIGNED, NULL);
    if (v == NULL) return NULL;
    Py_INCREF(buf);
    if (PyArray_SetBaseObject((PyArrayObject *)v, buf) < 0) {
        Py_DECREF(v);
        return NULL;
    }
    return v;
}

static int set_item(PyObject *dict, PyObject *key, PyObject *value) {
    if (value == NULL) return -1;
    int rc = PyDict_SetItem(dict, key, value);
    Py_DECREF(value);
    return rc;
}

/* (obs, info, terminated) for the current state; mirrors ScaraTrackEnv._observe without noise. */
static int observe(Kernel *self, long clipped, long saturated, double effort_term, int diverged, PyObject **obs_out,
                   PyObject **info_out, int *terminated_out, double *reward_out) {
    double q[4], qd[4], x[4];
    for (int i = 0; i < 4; i++) q[i] = self->qpos[i], qd[i] = self->qvel[i];
    const double *row = (const double *)PyArray_GETPTR1(self->ref, self->k);
    if (!isfinite(q[0] + q[1] + q[2] + q[3] + qd[0] + qd[1] + qd[2] + qd[3])) diverged = 1;
    if (diverged) {
        for (int i = 0; i < 4; i++) {
            if (!isfinite(q[i])) q[i] = 0.0;
            if (!isfinite(qd[i])) qd[i] = 0.0;
        }
    }
    double t1 = q[0], t12 = t1 + q[1];
    x[0] = self->a1 * cos(t1) + self->a2 * cos(t12);
    x[1] = self->a1 * sin(t1) + self->a2 * sin(t12);
    x[2] = self->d0 - q[2];
    x[3] = t12 - q[3];
    double ex = row[0] - x[0], ey = row[1] - x[1], ez = row[2] - x[2];
    double ephi = py_mod(row[3] - x[3] + M_PI, 2.0 * M_PI) - M_PI;
    double pos_err = sqrt(ex * ex + ey * ey + ez * ez);
    double ori_err = fabs(ephi);
    double r_pos = self->w_pos * exp(-pos_err * self->inv_sp);
    double r_ori = self->w_ori * exp(-ori_err * self->inv_so);

    PyObject *termination = T_none;
    if (diverged)
        termination = T_diverged;
    else if (pos_err > self->max_pos)
        termination = T_position;
    else if (ori_err > self->max_ori)
        termination = T_orientation;
    else if (fabs(qd[0]) > self->vlim[0] || fabs(qd[1]) > self->vlim[1] || fabs(qd[2]) > self->vlim[2] ||
             fabs(qd[3]) > self->vlim[3])
        termination = T_velocity;
    int terminated = termination != T_none;

    npy_intp nbuf = NBUF, nobs = NOBS;
    PyObject *buf = PyArray_SimpleNew(1, &nbuf, NPY_DOUBLE);
    if (buf == NULL) return -1;
    double *b = (double *)PyArray_DATA((PyArrayObject *)buf);
    for (int i = 0; i < 4; i++) b[i] = q[i], b[4 + i] = qd[i], b[8 + i] = x[i], b[41 + i] = self->tau[i];
    for (int i = 0; i < NREF; i++) b[12 + i] = row[i];
    b[37] = ex, b[38] = ey, b[39] = ez, b[40] = ephi;
    PyArray_CLEARFLAGS((PyArrayObject *)buf, NPY_ARRAY_WRITEABLE);

    PyObject *obs = PyArray_SimpleNew(1, &nobs, NPY_FLOAT32);
    if (obs == NULL) {
        Py_DECREF(buf);
        return -1;
    }
    float *o = (float *)PyArray_DATA((PyArrayObject *)obs);
    for (int i = 0; i < NOBS; i++) o[i] = (float)b[i];
    if (terminated) {  /* np.clip(obs, low, high) = minimum(maximum(obs, low), high) */
        for (int i = 0; i < NOBS; i++) {
            float v = o[i] < self->obs_low[i] ? self->obs_low[i] : o[i];
            o[i] = v > self->obs_high[i] ? self->obs_high[i] : v;
        }
    }

    PyObject *info = PyDict_New();
    PyObject *qv = view(buf, 0, 4), *qdv = view(buf, 4, 8);
    int bad = info == NULL || qv == NULL || qdv == NULL ||
              set_item(info, S_t, PyFloat_FromDouble(self->t0 + (double)self->k * self->control_dt)) ||
              PyDict_SetItem(info, S_q, qv) || PyDict_SetItem(info, S_qd, qdv) ||
              PyDict_SetItem(info, S_q_true, qv) || PyDict_SetItem(info, S_qd_true, qdv) ||
              set_item(info, S_x, view(buf, 8, 12)) || set_item(info, S_x_ref, view(buf, 12, 16)) ||
              set_item(info, S_reference, view(buf, 12, 37)) || set_item(info, S_error, view(buf, 37, 41)) ||
              set_item(info, S_position_error, PyFloat_FromDouble(pos_err)) ||
              set_item(info, S_orientation_error, PyFloat_FromDouble(ori_err)) ||
              set_item(info, S_tau, view(buf, 41, 45)) ||
              set_item(info, S_reward_position, PyFloat_FromDouble(r_pos)) ||
              set_item(info, S_reward_orientation, PyFloat_FromDouble(r_ori)) ||
              set_item(info, S_reward_effort, PyFloat_FromDouble(effort_term)) ||
              set_item(info, S_clipped, PyLong_FromLong(clipped)) ||
              set_item(info, S_clip_count, PyLong_FromLong(self->clip_count)) ||
              set_item(info, S_saturated, PyLong_FromLong(saturated)) ||
              PyDict_SetItem(info, S_payload_mass, self->payload) ||
              PyDict_SetItem(info, S_friction_scale, self->friction) ||
              PyDict_SetItem(info, S_diverged, diverged ? Py_True : Py_False) ||
              PyDict_SetItem(info, S_termination, termination);
    Py_XDECREF(qv);
    Py_XDECREF(qdv);
    Py_DECREF(buf);
    if (bad) {
        Py_XDECREF(info);
        Py_DECREF(obs);
        return -1;
    }
    *reward_out = r_pos + r_ori + effort_term;
    *obs_out = obs;
    *info_out = info;
    *terminated_out = terminated;
    return 0;
}

/* reset(reference, t0, n_steps, payload_mass, friction_scale) -> (obs, info), after the env reset mjData. */
static PyObject *Kernel_reset(Kernel *self, PyObject *args) {
    PyObject *ref, *payload, *friction;
    double t0;
    long n_steps;
    if (!PyArg_ParseTuple(args, "O!dlO!O!", &PyArray_Type, &ref, &t0, &n_steps, &PyFloat_Type, &payload,
                          &PyFloat_Type, &friction))
        return NULL;
    if (self->owner == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Kernel.__init__ was not called");
        return NULL;
    }
    PyArrayObject *r = (PyArrayObject *)ref;
    if (PyArray_NDIM(r) != 2 || PyArray_DIM(r, 1) != NREF || PyArray_TYPE(r) != NPY_DOUBLE ||
        !PyArray_IS_C_CONTIGUOUS(r) || PyArray_DIM(r, 0) != n_steps + 1 || n_steps < 0) {
        PyErr_SetString(PyExc_ValueError, "reference must be a C-contiguous float64 array of shape (n_steps + 1, 25)");
        return NULL;
    }
    Py_INCREF(ref);
    Py_XSETREF(self->ref, r);
    Py_INCREF(payload);
    Py_XSETREF(self->payload, payload);
    Py_INCREF(friction);
    Py_XSETREF(self->friction, friction);
    self->t0 = t0;
    self->k = 0;
    self->n_steps = n_steps;
    self->clip_count = 0;
    self->bad_qacc = *self->warning;
    for (int i = 0; i < 4; i++) self->tau[i] = 0.0;
    self->has_reset = 1;
    PyObject *obs, *info;
    int terminated;
    double reward;
    if (observe(self, 0, 0, 0.0, 0, &obs, &info, &terminated, &reward) < 0) return NULL;
    return Py_BuildValue("(NN)", obs, info);
}

/* The action as 4 doubles: the fast path for a float32/float64 ndarray of shape (4,) with a finite sum,
 * else the env's _action (which raises ValueError for a wrong shape or a non-finite entry). */
static int read_action(Kernel *self, PyObject *action, double *a) {
    if (Py_IS_TYPE(action, &PyArray_Type)) {
        PyArrayObject *arr = (PyArrayObject *)action;
        int type = PyArray_TYPE(arr);
        if (PyArray_NDIM(arr) == 1 && PyArray_DIM(arr, 0) == 4 && (type == NPY_FLOAT32 || type == NPY_FLOAT64) &&
            PyArray_ISNOTSWAPPED(arr) && PyArray_ISALIGNED(arr)) {
            const char *p = PyArray_BYTES(arr);
            npy_intp s = PyArray_STRIDE(arr, 0);
            for (int i = 0; i < 4; i++)
                a[i] = type == NPY_FLOAT32 ? (double)*(const float *)(p + i * s) : *(const double *)(p + i * s);
            if (isfinite(a[0] + a[1] + a[2] + a[3])) return 0;
        }
    }
    PyObject *list = PyObject_CallOneArg(self->action_fn, action);
    if (list == NULL) return -1;
    int rc = read_doubles(list, a, 4, "action");
    Py_DECREF(list);
    return rc;
}

/* A fresh float64 (4,) array holding p[0..3]. */
static PyObject *copy4(const double *p) {
    npy_intp n = 4;
    PyObject *arr = PyArray_SimpleNew(1, &n, NPY_DOUBLE);
    if (arr != NULL) memcpy(PyArray_DATA((PyArrayObject *)arr), p, 4 * sizeof(double));
    return arr;
}

/* The physics steps of one control period with the inner controller: τ = u(t, q, q̇) + a·ρ·τ_max, clipped to
 * ±τ_max, at every physics step; mirrors ScaraTrackEnv._step_inner. Returns the saturated steps, or -1. */
static long step_inner(Kernel *self, const double *a) {
    double res[4], tau[4];
    for (int i = 0; i < 4; i++) res[i] = a[i] * self->residual[i];
    double base = self->t0 + (double)self->k * self->control_dt;
    long saturated = 0;
    for (int sub = 0; sub < self->substeps; sub++) {
        PyObject *t = PyFloat_FromDouble(base + (double)sub * self->physics_dt);
        PyObject *q = copy4(self->qpos), *qd = copy4(self->qvel);
        PyObject *u = (t && q && qd) ? PyObject_CallFunctionObjArgs(self->inner, t, q, qd, NULL) : NULL;
        Py_XDECREF(t);
        Py_XDECREF(q);
        Py_XDECREF(qd);
        if (u == NULL) return -1;
        for (int i = 0; i < 4; i++) {  /* float(u[i]) */
            PyObject *item = PySequence_GetItem(u, i);
            double v = item == NULL ? -1.0 : PyFloat_AsDouble(item);
            Py_XDECREF(item);
            if (v == -1.0 && PyErr_Occurred()) {
                Py_DECREF(u);
                return -1;
            }
            tau[i] = v + res[i];
        }
        Py_DECREF(u);
        int hit = 0;
        for (int i = 0; i < 4; i++) {
            if (tau[i] > self->effort[i]) {
                tau[i] = self->effort[i], hit = 1;
            } else if (tau[i] < -self->effort[i]) {
                tau[i] = -self->effort[i], hit = 1;
            }
        }
        saturated += hit;
        for (int i = 0; i < 4; i++) self->ctrl[i] = tau[i];
        self->mj_step(self->m, self->d);
    }
    for (int i = 0; i < 4; i++) self->tau[i] = tau[i];
    return saturated;
}

/* step(action) -> (obs, reward, terminated, truncated, info); mirrors ScaraTrackEnv.step. */
static PyObject *Kernel_step(Kernel *self, PyObject *action) {
    if (self->owner == NULL || self->ref == NULL) {
        PyErr_SetString(PyExc_RuntimeError, self->owner == NULL ? "Kernel.__init__ was not called"
                                                                : "call reset() before step()");
        return NULL;
    }
    if (self->k >= self->n_steps) {
        PyErr_SetString(PyExc_RuntimeError, self->has_reset ? "the episode is over (truncated/terminated): call reset()"
                                                            : "call reset() before step()");
        return NULL;
    }
    double a[4];
    if (read_action(self, action, a) < 0) return NULL;
    long clipped = 0;
    for (int i = 0; i < 4; i++) clipped += (a[i] > 1.0 || a[i] < -1.0);
    if (clipped) {
        for (int i = 0; i < 4; i++) {
            double v = a[i] > -1.0 ? a[i] : -1.0;
            a[i] = v < 1.0 ? v : 1.0;
        }
        self->clip_count += clipped;
    }
    long saturated;
    if (self->inner != NULL) {
        if ((saturated = step_inner(self, a)) < 0) return NULL;
    } else {
        for (int i = 0; i < 4; i++) {
            self->tau[i] = a[i] * self->effort[i];
            self->ctrl[i] = self->tau[i];
        }
        int substeps = self->substeps;
        if (substeps == 1) {
            self->mj_step(self->m, self->d);
        } else {
            Py_BEGIN_ALLOW_THREADS
            for (int i = 0; i < substeps; i++) self->mj_step(self->m, self->d);
            Py_END_ALLOW_THREADS
        }
        int at_limit = 0;
        for (int i = 0; i < 4; i++) at_limit |= (a[i] == 1.0 || a[i] == -1.0);
        saturated = (clipped || at_limit) ? substeps : 0;
    }
    self->k += 1;
    double effort_term = -self->w_eff * 0.25 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]);
    int diverged = *self->warning != self->bad_qacc;
    PyObject *obs, *info;
    int terminated;
    double reward;
    if (observe(self, clipped, saturated, effort_term, diverged, &obs, &info, &terminated, &reward) < 0)
        return NULL;
    int truncated = !terminated && self->k >= self->n_steps;
    if (terminated) self->n_steps = self->k;
    return Py_BuildValue("(NdOON)", obs, reward, terminated ? Py_True : Py_False,
                         truncated ? Py_True : Py_False, info);
}

/* get_state() / set_state(state): the episode counters, for pickling the env. */
static PyObject *Kernel_get_state(Kernel *self, PyObject *Py_UNUSED(ignored)) {
    return Py_BuildValue("(llliddddi)", self->k, self->n_steps, self->clip_count, self->bad_qacc, self->tau[0],
                         self->tau[1], self->tau[2], self->tau[3], self->has_reset);
}

static PyObject *Kernel_set_state(Kernel *self, PyObject *state) {
    long k, n_steps, clip_count;
    int bad_qacc, has_reset;
    double tau[4];
    if (!PyTuple_Check(state)) {
        PyErr_SetString(PyExc_ValueError, "state must be a tuple from get_state()");
        return NULL;
    }
    if (!PyArg_ParseTuple(state, "llliddddi", &k, &n_steps, &clip_count, &bad_qacc, &tau[0], &tau[1], &tau[2],
                          &tau[3], &has_reset))
        return NULL;
    /* k indexes the reference table: never past its last row */
    npy_intp rows = self->ref == NULL ? 0 : PyArray_DIM(self->ref, 0);
    if (k < 0 || k > n_steps || n_steps > rows - 1 || clip_count < 0 || !has_reset) {
        PyErr_SetString(PyExc_ValueError, "state: need 0 <= k <= n_steps < reference rows after a reset");
        return NULL;
    }
    self->k = k, self->n_steps = n_steps, self->clip_count = clip_count, self->bad_qacc = bad_qacc;
    for (int i = 0; i < 4; i++) self->tau[i] = tau[i];
    Py_RETURN_NONE;
}

static PyMethodDef Kernel_methods[] = {
    {"reset", (PyCFunction)Kernel_reset, METH_VARARGS, "reset(reference, t0, n_steps, payload, friction) -> (obs, info)"},
    {"step", (PyCFunction)Kernel_step, METH_O, "step(action) -> (obs, reward, terminated, truncated, info)"},
    {"get_state", (PyCFunction)Kernel_get_state, METH_NOARGS, "the episode counters as a tuple"},
    {"set_state", (PyCFunction)Kernel_set_state, METH_O, "restore the counters from get_state()"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "scara_gym._step.Kernel",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_doc = "The compiled step of Scara-Track-v0 (see scara_gym/env.py).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Kernel_init,
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_traverse = (traverseproc)Kernel_traverse,
    .tp_clear = (inquiry)Kernel_clear,
    .tp_methods = Kernel_methods,
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_step", "The compiled step of Scara-Track-v0.", -1, NULL};

PyMODINIT_FUNC PyInit__step(void) {
    import_array();
    if (PyType_Ready(&KernelType) < 0) return NULL;
    PyObject **keys[] = {&S_t, &S_q, &S_qd, &S_q_true, &S_qd_true, &S_x, &S_x_ref, &S_reference, &S_error,
                         &S_position_error, &S_orientation_error, &S_tau, &S_reward_position, &S_reward_orientation,
                         &S_reward_effort, &S_clipped, &S_clip_count, &S_saturated, &S_payload_mass,
                         &S_friction_scale, &S_diverged, &S_termination};
    static const char *names[] = {"t", "q", "qd", "q_true", "qd_true", "x", "x_ref", "reference", "error",
                                  "position_error", "orientation_error", "tau", "reward_position",
                                  "reward_orientation", "reward_effort", "clipped", "clip_count", "saturated",
                                  "payload_mass", "friction_scale", "diverged", "termination"};
    for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++)
        if ((*keys[i] = PyUnicode_InternFromString(names[i])) == NULL) return NULL;
    if ((T_none = PyUnicode_InternFromString("")) == NULL ||
        (T_diverged = PyUnicode_InternFromString("diverged")) == NULL ||
        (T_position = PyUnicode_InternFromString("position_error")) == NULL ||
        (T_orientation = PyUnicode_InternFromString("orientation_error")) == NULL ||
        (T_velocity = PyUnicode_InternFromString("velocity")) == NULL)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(m, "Kernel", (PyObject *)&KernelType) < 0) {
        Py_DECREF(&KernelType);
        Py_DECREF(m);
        return NULL;
    }
    PyModule_AddIntConstant(m, "NBUF", NBUF);
    return m;
}

/*
 * dualquat._core._kernels: the hot kernels as numpy generalized ufuncs.
 *
 * Each ufunc has a float32 and a float64 loop (float32 first, so that numpy's
 * type resolution keeps float32 input in float32 and sends everything else to
 * float64).  Broadcasting, out=, strides and casting come from numpy itself.
 * The Python layer (quaternion.py, dual_quaternion.py) validates arguments and
 * words the errors; these loops only compute.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#define NPY_NO_DEPRECATED_API NPY_1_9_API_VERSION
#include <numpy/ndarraytypes.h>
#include <numpy/ufuncobject.h>

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)

#define T float
#define SUF f
#define SQRT sqrtf
#define FABS fabsf
#define SIN sinf
#define COS cosf
#define ATAN2 atan2f
#include "kernels_impl.h"
#undef T
#undef SUF
#undef SQRT
#undef FABS
#undef SIN
#undef COS
#undef ATAN2

#define T double
#define SUF d
#define SQRT sqrt
#define FABS fabs
#define SIN sin
#define COS cos
#define ATAN2 atan2
#include "kernels_impl.h"
#undef T
#undef SUF
#undef SQRT
#undef FABS
#undef SIN
#undef COS
#undef ATAN2

#include "handeye_impl.h"

#define MAXARGS 4

typedef struct {
    const char *name;
    const char *signature;
    int nin;
    int nout;
    PyUFuncGenericFunction funcs[2];
    char types[2 * MAXARGS];
    const char *doc;
} ufunc_spec;

#define SPEC(NAME, SIG, NIN, NOUT, DOC) \
    {#NAME, SIG, NIN, NOUT, {NAME##_loop_f, NAME##_loop_d}, {0}, DOC}

static ufunc_spec specs[] = {
    SPEC(qmul, "(4),(4)->(4)", 2, 1, "Hamilton product p * q of quaternions (w, x, y, z)."),
    SPEC(qconj, "(4)->(4)", 1, 1, "Quaternion conjugate (w, -x, -y, -z)."),
    SPEC(qrotate, "(4),(3)->(3)", 2, 1, "Vector part of q (0, v) q*; R(q) v for a unit q."),
    SPEC(qtomat, "(4)->(3,3)", 1, 1, "The seed's R(q): matrix of v -> q v q*."),
    SPEC(mattoq, "(3,3)->(4)", 1, 1,
         "Rotation matrix -> unit quaternion with w >= 0 (Shepperd's method, normalized)."),
    SPEC(rotdefect, "(3,3)->()", 1, 1,
         "max(|R^T R - I|_max, |det R - 1|); NaN if R holds NaN or inf."),
    SPEC(qunitdefect, "(4)->()", 1, 1, "| |q|^2 - 1 |."),
    SPEC(dqmul, "(8),(8)->(8)", 2, 1, "Dual-quaternion product (A + eps B)(C + eps D)."),
    SPEC(dqconj, "(8)->(8)", 1, 1, "Quaternion conjugate of both parts (the seed's dqconj)."),
    SPEC(dqtrans, "(8)->(3)", 1, 1, "Translation 2 vec(q' q*) of a unit dual quaternion."),
    SPEC(dqfromrt, "(4),(3)->(8)", 2, 1, "q + eps 1/2 (0, t) q."),
    SPEC(dqtomat, "(8)->(4,4)", 1, 1, "Unit dual quaternion -> 4 x 4 homogeneous transform."),
    SPEC(mattodq, "(4,4)->(8)", 1, 1, "4 x 4 rigid transform -> unit dual quaternion, real w >= 0."),
    SPEC(rigiddefect, "(4,4)->()", 1, 1,
         "Rotation defect of the 3 x 3 block and of the bottom row; NaN if T holds NaN or inf."),
    SPEC(dqtransform, "(8),(3)->(3)", 2, 1, "R p + t for a unit dual quaternion."),
    SPEC(dqnormalize, "(8)->(8)", 1, 1, "Divide by the dual norm: |q| = 1 and q . q' = 0."),
    SPEC(dqunitdefect, "(8)->()", 1, 1, "max(| |q|^2 - 1 |, |q . q'| / max(1, |q'|))."),
    SPEC(dqexp, "(6)->(8)", 1, 1, "Twist (omega, v), rotation first -> unit dual quaternion."),
    SPEC(dqlog, "(8)->(6)", 1, 1, "Unit dual quaternion -> shortest twist (omega, v), |omega| <= pi."),
    SPEC(dqpow, "(8),()->(8)", 2, 1, "Screw power exp(t log dq)."),
    SPEC(sclerp, "(8),(8),()->(8)", 3, 1, "ScLERP a (a* b)^t along the shortest path."),
    SPEC(dqline, "(8),(3,2)->(3,2)", 2, 1, "Transform a Pluecker line (l, m): (R l, R m + t x R l)."),
};

static void *null_data[2] = {NULL, NULL};

/* float64-only ufuncs of the hand-eye refinement (handeye_impl.h) */
#define HE_MAXARGS 8

typedef struct {
    const char *name;
    const char *signature;
    int nin;
    int nout;
    PyUFuncGenericFunction funcs[1];
    const char *doc;
} he_spec;

static he_spec he_specs[] = {
    {"he_residual_eih", "(4,4),(4,4),(4,4),(4,4)->(6),(6,12),(6,6)", 4, 3, {residual_eih_loop},
     "Eye-in-hand pose residual, its Jacobian in (alpha, a, beta, b) and the robot-noise Jacobian."},
    {"he_residual_eth", "(4,4),(4,4),(4,4),(4,4)->(6),(6,12),(6,6)", 4, 3, {residual_eth_loop},
     "Eye-to-hand pose residual, its Jacobian in (alpha, a, beta, b) and the robot-noise Jacobian."},
    {"he_residual_only_eih", "(4,4),(4,4),(4,4),(4,4)->(6)", 4, 1, {residual_only_eih_loop},
     "Eye-in-hand pose residual (log(R^T R_C), t_C - t^)."},
    {"he_residual_only_eth", "(4,4),(4,4),(4,4),(4,4)->(6)", 4, 1, {residual_only_eth_loop},
     "Eye-to-hand pose residual (log(R^T R_C), t_C - t^)."},
    {"he_whiten", "(6,n),(6,6),(3)->(6,n)", 3, 1, {whiten_loop},
     "L^-1 a, L the Cholesky factor of the residual covariance from Jg and (v_rc, v_t, v_rg)."},
    {"he_noise_nll", "(6),(6,6),(3)->(),(3),(3,3)", 3, 3, {noise_nll_loop},
     "log det S + r^T S^-1 r of one pose, its gradient and Hessian in the log-variances."},
};

static void *he_null_data[1] = {NULL};
static char he_types[HE_MAXARGS];

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "Generalized ufuncs of dualquat (float32 and float64 loops).", -1, NULL,
};

/* Create one generalized ufunc and add it to the module; -1 (exception set) on failure. */
static int add_ufunc(PyObject *m, PyUFuncGenericFunction *funcs, void **data, const char *types, int ntypes,
                     int nin, int nout, const char *name, const char *doc, const char *signature,
                     int maxargs)
{
    if (nin + nout < 1 || nin + nout > maxargs) {
        PyErr_SetString(PyExc_SystemError, "ufunc spec with too many operands");
        return -1;
    }
    PyObject *uf = PyUFunc_FromFuncAndDataAndSignature(funcs, data, (char *)types, ntypes, nin, nout,
                                                       PyUFunc_None, name, doc, 0, signature);
    if (uf == NULL) return -1;
    if (PyModule_AddObject(m, name, uf) < 0) {
        Py_DECREF(uf);
        return -1;
    }
    return 0;
}

PyMODINIT_FUNC PyInit__kernels(void)
{
    PyObject *m = PyModule_Create(&moduledef);
    if (m == NULL) return NULL;
    import_array();
    import_umath();
    for (size_t i = 0; i < sizeof(specs) / sizeof(specs[0]); i++) {
        ufunc_spec *s = &specs[i];
        const int nargs = s->nin + s->nout;
        for (int k = 0; k < nargs && k < MAXARGS; k++) {
            s->types[k] = NPY_FLOAT;
            s->types[nargs + k] = NPY_DOUBLE;
        }
        if (add_ufunc(m, s->funcs, null_data, s->types, 2, s->nin, s->nout, s->name, s->doc, s->signature,
                      MAXARGS) < 0) {
            Py_DECREF(m);
            return NULL;
        }
    }
    for (int k = 0; k < HE_MAXARGS; k++) he_types[k] = NPY_DOUBLE;
    for (size_t i = 0; i < sizeof(he_specs) / sizeof(he_specs[0]); i++) {
        he_spec *s = &he_specs[i];
        if (add_ufunc(m, s->funcs, he_null_data, he_types, 1, s->nin, s->nout, s->name, s->doc, s->signature,
                      HE_MAXARGS) < 0) {
            Py_DECREF(m);
            return NULL;
        }
    }
    return m;
}

/*
 * Hand-eye kernels of the maximum-likelihood refinement (float64 only), included
 * by kernels.c after the float64 instantiation of kernels_impl.h (they call its
 * mattoq_d).  The model and every formula are those documented in
 * dualquat/handeye/model/residuals.py and model/noise.py; the Python code there is the reference these loops
 * are tested against.
 *
 * Matrices are row-major: a 4 x 4 pose T has R = T[0:3, 0:3], t = T[0:3, 3].
 */

/* ------------------------------------------------------------ 3 x 3 helpers */

/* C = A B */
static inline void he_mm(const double *A, const double *B, double *C)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

/* C = A^T B */
static inline void he_mtm(const double *A, const double *B, double *C)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
}

/* r = A v */
static inline void he_mv(const double *A, const double *v, double *r)
{
    for (int i = 0; i < 3; i++) r[i] = A[3 * i] * v[0] + A[3 * i + 1] * v[1] + A[3 * i + 2] * v[2];
}

/* r = A^T v */
static inline void he_mtv(const double *A, const double *v, double *r)
{
    for (int i = 0; i < 3; i++) r[i] = A[i] * v[0] + A[3 + i] * v[1] + A[6 + i] * v[2];
}

static inline void he_skew(const double *v, double *K)
{
    K[0] = 0;     K[1] = -v[2]; K[2] = v[1];
    K[3] = v[2];  K[4] = 0;     K[5] = -v[0];
    K[6] = -v[1]; K[7] = v[0];  K[8] = 0;
}

static inline void he_split(const double *T, double *R, double *t)
{
    for (int i = 0; i < 3; i++) {
        R[3 * i] = T[4 * i]; R[3 * i + 1] = T[4 * i + 1]; R[3 * i + 2] = T[4 * i + 2];
        t[i] = T[4 * i + 3];
    }
}

/* Rotation vector (angle in [0, pi]) of a rotation matrix, through its quaternion. */
static inline void he_rotvec(const double *R, double *v)
{
    double q[4];
    mattoq_d(R, q);
    const double n = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double scale = n < 1e-8 ? 2.0 / fmax(q[0], 1e-300) : 2.0 * atan2(n, q[0]) / n;
    v[0] = q[1] * scale; v[1] = q[2] * scale; v[2] = q[3] * scale;
}

/* J_l^-1(phi) of SO(3): log(Exp(d) Exp(phi)) = phi + J_l^-1(phi) d + O(d^2). */
static inline void he_left_jacobian_inv(const double *phi, double *Jl)
{
    const double theta = sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]);
    double K[9], K2[9];
    he_skew(phi, K);
    he_mm(K, K, K2);
    const double coef = theta < 1e-4 ? 1.0 / 12 + theta * theta / 720
                                     : 1 / (theta * theta) - (1 + cos(theta)) / (2 * theta * sin(theta));
    for (int k = 0; k < 9; k++) Jl[k] = -0.5 * K[k] + coef * K2[k];
    Jl[0] += 1; Jl[4] += 1; Jl[8] += 1;
}

/* ------------------------------------------------------------ pose residual */

/*
 * Residual r (6) of one pose, its Jacobian J (6 x 12) with respect to
 * (alpha, a, beta, b) and the robot-noise Jacobian Jg (6 x 6); J and Jg may be
 * NULL.  eye-in-hand: C^ = X^-1 G^-1 Y; eye-to-hand: C^ = X^-1 G Y.
 */
static void he_pose_residual(int eye_in_hand, const double *X, const double *Y, const double *G,
                             const double *C, double *r, double *J, double *Jg)
{
    double RX[9], tX[3], RY[9], tY[3], RG[9], tG[3], RC[9], tC[3];
    he_split(X, RX, tX);
    he_split(Y, RY, tY);
    he_split(G, RG, tG);
    he_split(C, RC, tC);
    double Q[9], XQ[9], R_hat[9], t_hat[3], d[3], u[3];
    if (eye_in_hand) {
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) Q[3 * i + j] = RG[3 * j + i];
        for (int i = 0; i < 3; i++) u[i] = tY[i] - tG[i];
        he_mv(Q, u, d); /* target position in the gripper frame */
        for (int i = 0; i < 3; i++) u[i] = d[i] - tX[i];
    }
    else {
        for (int k = 0; k < 9; k++) Q[k] = RG[k];
        he_mv(RG, tY, d);
        for (int i = 0; i < 3; i++) u[i] = d[i] + tG[i] - tX[i];
    }
    he_mtm(RX, Q, XQ); /* R_X^T Q */
    he_mm(XQ, RY, R_hat);
    he_mtv(RX, u, t_hat);
    double E[9];
    he_mtm(R_hat, RC, E);
    he_rotvec(E, r);
    for (int i = 0; i < 3; i++) r[3 + i] = tC[i] - t_hat[i];
    if (J != NULL) {
        double Jl[9], A[9], K[9];
        he_left_jacobian_inv(r, Jl);
        /* A = Jl R_hat^T */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                A[3 * i + j] = Jl[3 * i] * R_hat[3 * j] + Jl[3 * i + 1] * R_hat[3 * j + 1]
                               + Jl[3 * i + 2] * R_hat[3 * j + 2];
        he_skew(t_hat, K);
        for (int k = 0; k < 72; k++) J[k] = 0;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                J[12 * i + j] = A[3 * i + j];
                J[12 * i + 6 + j] = -Jl[3 * i + j];
                J[12 * (3 + i) + j] = -K[3 * i + j];
                J[12 * (3 + i) + 3 + j] = RX[3 * j + i];
                J[12 * (3 + i) + 9 + j] = -XQ[3 * i + j];
            }
    }
    if (Jg != NULL) {
        double top[9], low[9], K[9];
        if (eye_in_hand) {
            he_mtm(RY, RG, top); /* (Q R_Y)^T = R_Y^T R_G */
            he_skew(d, K);
            he_mtm(RX, K, low);
            for (int k = 0; k < 9; k++) low[k] = -low[k];
        }
        else {
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) top[3 * i + j] = -RY[3 * j + i];
            he_skew(tY, K);
            he_mm(XQ, K, low);
        }
        for (int k = 0; k < 36; k++) Jg[k] = 0;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                Jg[6 * i + j] = top[3 * i + j];
                Jg[6 * (3 + i) + j] = low[3 * i + j];
                Jg[6 * (3 + i) + 3 + j] = eye_in_hand ? XQ[3 * i + j] : -RX[3 * j + i];
            }
    }
}

/* --------------------------------------------------- residual covariance */

/*
 * Lower Cholesky factor L (6 x 6) of S = diag(v_rc I, v_t I) + v_rg Jr Jr^T, with
 * Jr the first three columns of the robot-noise Jacobian Jg (6 x 6) and
 * var = (v_rc, v_t, v_rg).  Returns 0 if S is not positive definite.
 */
static int he_covariance_cholesky(const double *Jg, const double *var, double *L)
{
    double S[36];
    for (int i = 0; i < 6; i++)
        for (int j = 0; j <= i; j++) {
            double s = 0;
            for (int c = 0; c < 3; c++) s += Jg[6 * i + c] * Jg[6 * j + c];
            S[6 * i + j] = var[2] * s;
        }
    for (int i = 0; i < 3; i++) {
        S[7 * i] += var[0];
        S[7 * (i + 3)] += var[1];
    }
    for (int j = 0; j < 6; j++) {
        double s = S[7 * j];
        for (int k = 0; k < j; k++) s -= L[6 * j + k] * L[6 * j + k];
        if (!(s > 0)) return 0;
        const double ljj = sqrt(s);
        L[7 * j] = ljj;
        for (int i = j + 1; i < 6; i++) {
            double v = S[6 * i + j];
            for (int k = 0; k < j; k++) v -= L[6 * i + k] * L[6 * j + k];
            L[6 * i + j] = v / ljj;
        }
        for (int i = 0; i < j; i++) L[6 * i + j] = 0;
    }
    return 1;
}

/* x = L^-1 b in place (forward substitution), b of 6 entries at stride s. */
static inline void he_forward(const double *L, double *b)
{
    for (int i = 0; i < 6; i++) {
        double v = b[i];
        for (int k = 0; k < i; k++) v -= L[6 * i + k] * b[k];
        b[i] = v / L[7 * i];
    }
}

/* x = L^-T b in place (back substitution). */
static inline void he_backward(const double *L, double *b)
{
    for (int i = 5; i >= 0; i--) {
        double v = b[i];
        for (int k = i + 1; k < 6; k++) v -= L[6 * k + i] * b[k];
        b[i] = v / L[7 * i];
    }
}

/*
 * Per-pose term of the noise likelihood, f = log det S + r^T S^-1 r, with
 * S = sum_k v_k M_k (M_0 = diag(I, 0), M_1 = diag(0, I), M_2 = Jr Jr^T), and its
 * gradient and Hessian in the log-variances theta_k = log v_k.  With A = S^-1 and
 * u = A r:
 *     df/dv_k        = tr(A M_k) - u^T M_k u,
 *     d2f/dv_k dv_l  = -tr(A M_k A M_l) + 2 (M_k u)^T A (M_l u),
 *     df/dtheta_k    = v_k df/dv_k,
 *     d2f/dtheta_k dtheta_l = v_k v_l d2f/dv_k dv_l + [k = l] df/dtheta_k.
 * A non-positive-definite S gives f = inf, gradient and Hessian 0.
 */
static void he_noise_nll(const double *r, const double *Jg, const double *var, double *nll, double *grad,
                         double *hess)
{
    double L[36];
    if (!he_covariance_cholesky(Jg, var, L)) {
        *nll = INFINITY;
        for (int k = 0; k < 3; k++) grad[k] = 0;
        for (int k = 0; k < 9; k++) hess[k] = 0;
        return;
    }
    double u[6], logdet = 0, m2 = 0;
    for (int i = 0; i < 6; i++) u[i] = r[i];
    he_forward(L, u);
    for (int i = 0; i < 6; i++) {
        m2 += u[i] * u[i];
        logdet += 2 * log(L[7 * i]);
    }
    he_backward(L, u); /* u = A r */
    double A[36]; /* A = S^-1, column by column (symmetric) */
    for (int c = 0; c < 6; c++) {
        double e[6] = {0, 0, 0, 0, 0, 0};
        e[c] = 1;
        he_forward(L, e);
        he_backward(L, e);
        for (int i = 0; i < 6; i++) A[6 * i + c] = e[i];
    }
    double B[18]; /* B = A Jr (6 x 3) */
    for (int i = 0; i < 6; i++)
        for (int c = 0; c < 3; c++) {
            double v = 0;
            for (int k = 0; k < 6; k++) v += A[6 * i + k] * Jg[6 * k + c];
            B[3 * i + c] = v;
        }
    double JAJ[9]; /* Jr^T A Jr */
    for (int c = 0; c < 3; c++)
        for (int d = 0; d < 3; d++) {
            double v = 0;
            for (int k = 0; k < 6; k++) v += Jg[6 * k + c] * B[3 * k + d];
            JAJ[3 * c + d] = v;
        }
    double tr[3] = {0, 0, JAJ[0] + JAJ[4] + JAJ[8]};
    for (int i = 0; i < 3; i++) {
        tr[0] += A[7 * i];
        tr[1] += A[7 * (i + 3)];
    }
    /* tr(A M_k A M_l) */
    double T[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            const double a2 = A[6 * i + j] * A[6 * i + j];
            T[3 * (i >= 3) + (j >= 3)] += a2;
        }
    for (int i = 0; i < 6; i++)
        for (int c = 0; c < 3; c++) T[3 * (i >= 3) + 2] += B[3 * i + c] * B[3 * i + c];
    T[6] = T[2]; T[7] = T[5];
    T[8] = 0;
    for (int k = 0; k < 9; k++) T[8] += JAJ[k] * JAJ[k];
    /* z_k = M_k u and A z_k */
    double z[3][6], Az[3][6];
    for (int i = 0; i < 6; i++) {
        z[0][i] = i < 3 ? u[i] : 0;
        z[1][i] = i < 3 ? 0 : u[i];
    }
    double p[3];
    for (int c = 0; c < 3; c++) {
        p[c] = 0;
        for (int i = 0; i < 6; i++) p[c] += Jg[6 * i + c] * u[i];
    }
    for (int i = 0; i < 6; i++) z[2][i] = Jg[6 * i] * p[0] + Jg[6 * i + 1] * p[1] + Jg[6 * i + 2] * p[2];
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 6; i++) {
            double v = 0;
            for (int j = 0; j < 6; j++) v += A[6 * i + j] * z[k][j];
            Az[k][i] = v;
        }
    double q[3];
    for (int k = 0; k < 3; k++) {
        q[k] = 0;
        for (int i = 0; i < 6; i++) q[k] += z[k][i] * u[i];
    }
    *nll = logdet + m2;
    for (int k = 0; k < 3; k++) grad[k] = var[k] * (tr[k] - q[k]);
    for (int k = 0; k < 3; k++)
        for (int l = 0; l < 3; l++) {
            double zAz = 0;
            for (int i = 0; i < 6; i++) zAz += z[k][i] * Az[l][i];
            hess[3 * k + l] = var[k] * var[l] * (-T[3 * k + l] + 2 * zAz) + (k == l ? grad[k] : 0);
        }
}

/* ------------------------------------------------------------------ loops */

#define HE_LOAD(dst, p, s0, s1, nr, nc) \
    for (int i_ = 0; i_ < (nr); i_++) \
        for (int j_ = 0; j_ < (nc); j_++) (dst)[i_ * (nc) + j_] = *(const double *)((p) + i_ * (s0) + j_ * (s1))
#define HE_STORE(src, p, s0, s1, nr, nc) \
    for (int i_ = 0; i_ < (nr); i_++) \
        for (int j_ = 0; j_ < (nc); j_++) *(double *)((p) + i_ * (s0) + j_ * (s1)) = (src)[i_ * (nc) + j_]

/*
 * (4,4),(4,4),(4,4),(4,4)->(6),(6,12),(6,6) with the Jacobians, or ->(6) without:
 * operands X, Y, G, C, r[, J, Jg], then their core strides.
 */
static void he_residual_loop(int eye_in_hand, int jacobians, char **args, npy_intp const *dims,
                             npy_intp const *steps)
{
    const int nargs = jacobians ? 7 : 5;
    const npy_intp *cs = steps + nargs; /* core strides */
    char *p[7];
    for (int a = 0; a < nargs; a++) p[a] = args[a];
    for (npy_intp n = 0; n < dims[0]; n++) {
        double X[16], Y[16], G[16], C[16], r[6], J[72], Jg[36];
        HE_LOAD(X, p[0], cs[0], cs[1], 4, 4);
        HE_LOAD(Y, p[1], cs[2], cs[3], 4, 4);
        HE_LOAD(G, p[2], cs[4], cs[5], 4, 4);
        HE_LOAD(C, p[3], cs[6], cs[7], 4, 4);
        he_pose_residual(eye_in_hand, X, Y, G, C, r, jacobians ? J : NULL, jacobians ? Jg : NULL);
        HE_STORE(r, p[4], cs[8], 0, 6, 1);
        if (jacobians) {
            HE_STORE(J, p[5], cs[9], cs[10], 6, 12);
            HE_STORE(Jg, p[6], cs[11], cs[12], 6, 6);
        }
        for (int a = 0; a < nargs; a++) p[a] += steps[a];
    }
}

static void residual_eih_loop(char **args, npy_intp const *dims, npy_intp const *steps, void *NPY_UNUSED(data))
{
    he_residual_loop(1, 1, args, dims, steps);
}

static void residual_eth_loop(char **args, npy_intp const *dims, npy_intp const *steps, void *NPY_UNUSED(data))
{
    he_residual_loop(0, 1, args, dims, steps);
}

static void residual_only_eih_loop(char **args, npy_intp const *dims, npy_intp const *steps,
                                   void *NPY_UNUSED(data))
{
    he_residual_loop(1, 0, args, dims, steps);
}

static void residual_only_eth_loop(char **args, npy_intp const *dims, npy_intp const *steps,
                                   void *NPY_UNUSED(data))
{
    he_residual_loop(0, 0, args, dims, steps);
}

/* (6,n),(6,6),(3)->(6,n): L^-1 applied to n columns; NaN where S is not positive definite.
 * The distinct core dimensions of the signature are 6, n, 3, so n is dims[2]. */
static void whiten_loop(char **args, npy_intp const *dims, npy_intp const *steps, void *NPY_UNUSED(data))
{
    char *pa = args[0], *pg = args[1], *pv = args[2], *po = args[3];
    const npy_intp ncol = dims[2];
    const npy_intp a0 = steps[4], a1 = steps[5], g0 = steps[6], g1 = steps[7], v0 = steps[8];
    const npy_intp o0 = steps[9], o1 = steps[10];
    for (npy_intp n = 0; n < dims[0]; n++) {
        double Jg[36], var[3], L[36];
        HE_LOAD(Jg, pg, g0, g1, 6, 6);
        HE_LOAD(var, pv, v0, 0, 3, 1);
        const int ok = he_covariance_cholesky(Jg, var, L);
        for (npy_intp c = 0; c < ncol; c++) {
            double b[6];
            for (int i = 0; i < 6; i++) b[i] = *(const double *)(pa + i * a0 + c * a1);
            if (ok) he_forward(L, b);
            else for (int i = 0; i < 6; i++) b[i] = NAN;
            for (int i = 0; i < 6; i++) *(double *)(po + i * o0 + c * o1) = b[i];
        }
        pa += steps[0]; pg += steps[1]; pv += steps[2]; po += steps[3];
    }
}

/* (6),(6,6),(3)->(),(3),(3,3) */
static void noise_nll_loop(char **args, npy_intp const *dims, npy_intp const *steps, void *NPY_UNUSED(data))
{
    char *pr = args[0], *pg = args[1], *pv = args[2], *pn = args[3], *pd = args[4], *ph = args[5];
    const npy_intp r0 = steps[6], g0 = steps[7], g1 = steps[8], v0 = steps[9], d0 = steps[10];
    const npy_intp h0 = steps[11], h1 = steps[12];
    for (npy_intp n = 0; n < dims[0]; n++) {
        double r[6], Jg[36], var[3], nll, grad[3], hess[9];
        HE_LOAD(r, pr, r0, 0, 6, 1);
        HE_LOAD(Jg, pg, g0, g1, 6, 6);
        HE_LOAD(var, pv, v0, 0, 3, 1);
        he_noise_nll(r, Jg, var, &nll, grad, hess);
        *(double *)pn = nll;
        HE_STORE(grad, pd, d0, 0, 3, 1);
        HE_STORE(hess, ph, h0, h1, 3, 3);
        pr += steps[0]; pg += steps[1]; pv += steps[2]; pn += steps[3]; pd += steps[4]; ph += steps[5];
    }
}

#undef HE_LOAD
#undef HE_STORE

/*
 * Element kernels and their generalized-ufunc inner loops, written once for a
 * floating type T.  kernels.c includes this file twice: T = float (SUF f) and
 * T = double (SUF d).
 *
 * Conventions (docs/conventions.md): quaternion (w, x, y, z), Hamilton product;
 * dual quaternion (rw, rx, ry, rz, dw, dx, dy, dz) = real + eps * dual with
 * dual = 1/2 (0, t) * real; matrices row-major as numpy gives them.
 *
 * Every loop copies its operands into locals before computing, so out= may
 * alias an input.
 */

/* ---------------------------------------------------------------- kernels */

static inline void CAT(qmul_, SUF)(const T *p, const T *q, T *r)
{
    T w = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3];
    T x = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2];
    T y = p[0] * q[2] + p[2] * q[0] + p[3] * q[1] - p[1] * q[3];
    T z = p[0] * q[3] + p[3] * q[0] + p[1] * q[2] - p[2] * q[1];
    r[0] = w; r[1] = x; r[2] = y; r[3] = z;
}

static inline void CAT(qconj_, SUF)(const T *q, T *r)
{
    r[0] = q[0]; r[1] = -q[1]; r[2] = -q[2]; r[3] = -q[3];
}

/* q (0, v) q*: (w^2 - u.u) v + 2 (u.v) u + 2 w (u x v); exact for any q. */
static inline void CAT(qrotate_, SUF)(const T *q, const T *v, T *r)
{
    const T w = q[0], ux = q[1], uy = q[2], uz = q[3];
    const T uu = ux * ux + uy * uy + uz * uz;
    const T uv = ux * v[0] + uy * v[1] + uz * v[2];
    const T a = w * w - uu;
    const T cx = uy * v[2] - uz * v[1];
    const T cy = uz * v[0] - ux * v[2];
    const T cz = ux * v[1] - uy * v[0];
    r[0] = a * v[0] + 2 * (uv * ux + w * cx);
    r[1] = a * v[1] + 2 * (uv * uy + w * cy);
    r[2] = a * v[2] + 2 * (uv * uz + w * cz);
}

/* The seed's R(q), row-major; for a unit q the rotation matrix. */
static inline void CAT(qtomat_, SUF)(const T *q, T *R)
{
    const T w = q[0], x = q[1], y = q[2], z = q[3];
    const T ww = w * w, xx = x * x, yy = y * y, zz = z * z;
    R[0] = ww + xx - yy - zz;
    R[1] = 2 * (x * y - w * z);
    R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);
    R[4] = ww + yy - xx - zz;
    R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);
    R[7] = 2 * (y * z + w * x);
    R[8] = ww + zz - xx - yy;
}

/*
 * Rotation matrix -> unit quaternion with w >= 0 (Shepperd's method: divide by
 * the largest of the four diagonal combinations, so no branch loses digits),
 * then normalized so that a matrix within tolerance of SO(3) gives a unit q.
 */
static inline void CAT(mattoq_, SUF)(const T *R, T *q)
{
    const T r00 = R[0], r01 = R[1], r02 = R[2];
    const T r10 = R[3], r11 = R[4], r12 = R[5];
    const T r20 = R[6], r21 = R[7], r22 = R[8];
    const T tr = r00 + r11 + r22;
    T w, x, y, z, s;
    if (tr >= r00 && tr >= r11 && tr >= r22) {
        w = (T)0.5 * SQRT(1 + tr);
        s = (T)0.25 / w;
        x = (r21 - r12) * s; y = (r02 - r20) * s; z = (r10 - r01) * s;
    }
    else if (r00 >= r11 && r00 >= r22) {
        x = (T)0.5 * SQRT(1 + r00 - r11 - r22);
        s = (T)0.25 / x;
        w = (r21 - r12) * s; y = (r01 + r10) * s; z = (r02 + r20) * s;
    }
    else if (r11 >= r22) {
        y = (T)0.5 * SQRT(1 - r00 + r11 - r22);
        s = (T)0.25 / y;
        w = (r02 - r20) * s; x = (r01 + r10) * s; z = (r12 + r21) * s;
    }
    else {
        z = (T)0.5 * SQRT(1 - r00 - r11 + r22);
        s = (T)0.25 / z;
        w = (r10 - r01) * s; x = (r02 + r20) * s; y = (r12 + r21) * s;
    }
    T n = SQRT(w * w + x * x + y * y + z * z);
    if (w < 0) n = -n;
    q[0] = w / n; q[1] = x / n; q[2] = y / n; q[3] = z / n;
}

/* max(|R^T R - I|_max, |det R - 1|); NaN if any entry is NaN or inf. */
static inline T CAT(rotdefect_, SUF)(const T *R)
{
    T err = 0, sum = 0;
    for (int i = 0; i < 3; i++) {
        for (int j = i; j < 3; j++) {
            T d = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j] - (i == j ? 1 : 0);
            d = FABS(d);
            if (d > err) err = d;
        }
    }
    const T det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6])
                + R[2] * (R[3] * R[7] - R[4] * R[6]);
    const T dd = FABS(det - 1);
    if (dd > err) err = dd;
    for (int i = 0; i < 9; i++) sum += R[i];
    return err + 0 * sum;
}

static inline void CAT(dqmul_, SUF)(const T *a, const T *b, T *r)
{
    T rr[4], rd1[4], rd2[4];
    CAT(qmul_, SUF)(a, b, rr);
    CAT(qmul_, SUF)(a, b + 4, rd1);
    CAT(qmul_, SUF)(a + 4, b, rd2);
    for (int k = 0; k < 4; k++) { r[k] = rr[k]; r[4 + k] = rd1[k] + rd2[k]; }
}

static inline void CAT(dqconj_, SUF)(const T *a, T *r)
{
    r[0] = a[0]; r[1] = -a[1]; r[2] = -a[2]; r[3] = -a[3];
    r[4] = a[4]; r[5] = -a[5]; r[6] = -a[6]; r[7] = -a[7];
}

/* t = 2 vec(d r*) = 2 (rw dv - dw ru + ru x dv). */
static inline void CAT(dqtrans_, SUF)(const T *a, T *t)
{
    const T rw = a[0], rx = a[1], ry = a[2], rz = a[3];
    const T dw = a[4], dx = a[5], dy = a[6], dz = a[7];
    t[0] = 2 * (rw * dx - dw * rx + ry * dz - rz * dy);
    t[1] = 2 * (rw * dy - dw * ry + rz * dx - rx * dz);
    t[2] = 2 * (rw * dz - dw * rz + rx * dy - ry * dx);
}

/* 1/2 (0, t) q = 1/2 (-t.u, w t + t x u): the seed's dq(T). */
static inline void CAT(dqfromrt_, SUF)(const T *q, const T *t, T *r)
{
    const T w = q[0], ux = q[1], uy = q[2], uz = q[3];
    const T tx = t[0], ty = t[1], tz = t[2];
    r[0] = w; r[1] = ux; r[2] = uy; r[3] = uz;
    r[4] = (T)-0.5 * (tx * ux + ty * uy + tz * uz);
    r[5] = (T)0.5 * (w * tx + ty * uz - tz * uy);
    r[6] = (T)0.5 * (w * ty + tz * ux - tx * uz);
    r[7] = (T)0.5 * (w * tz + tx * uy - ty * ux);
}

static inline void CAT(dqtomat_, SUF)(const T *a, T *M)
{
    T R[9], t[3];
    CAT(qtomat_, SUF)(a, R);
    CAT(dqtrans_, SUF)(a, t);
    for (int i = 0; i < 3; i++) {
        M[4 * i + 0] = R[3 * i + 0];
        M[4 * i + 1] = R[3 * i + 1];
        M[4 * i + 2] = R[3 * i + 2];
        M[4 * i + 3] = t[i];
    }
    M[12] = 0; M[13] = 0; M[14] = 0; M[15] = 1;
}

static inline void CAT(mattodq_, SUF)(const T *M, T *a)
{
    T R[9], q[4], t[3];
    for (int i = 0; i < 3; i++) {
        R[3 * i + 0] = M[4 * i + 0];
        R[3 * i + 1] = M[4 * i + 1];
        R[3 * i + 2] = M[4 * i + 2];
        t[i] = M[4 * i + 3];
    }
    CAT(mattoq_, SUF)(R, q);
    CAT(dqfromrt_, SUF)(q, t, a);
}

/* Rotation defect of the 3 x 3 block, bottom row against (0 0 0 1), NaN-propagating. */
static inline T CAT(rigiddefect_, SUF)(const T *M)
{
    T R[9];
    for (int i = 0; i < 3; i++) {
        R[3 * i + 0] = M[4 * i + 0];
        R[3 * i + 1] = M[4 * i + 1];
        R[3 * i + 2] = M[4 * i + 2];
    }
    T err = CAT(rotdefect_, SUF)(R);
    const T b[4] = {FABS(M[12]), FABS(M[13]), FABS(M[14]), FABS(M[15] - 1)};
    for (int k = 0; k < 4; k++) if (b[k] > err) err = b[k];
    /* NaN or inf anywhere gives NaN; x - x (not 0 * sum) so that large finite translations cannot overflow. */
    return err + ((M[3] - M[3]) + (M[7] - M[7]) + (M[11] - M[11]) + (M[12] - M[12]) + (M[13] - M[13])
                  + (M[14] - M[14]) + (M[15] - M[15]));
}

/* R(r) p + t for a unit dual quaternion. */
static inline void CAT(dqtransform_, SUF)(const T *a, const T *p, T *r)
{
    T t[3], rp[3];
    CAT(dqtrans_, SUF)(a, t);
    CAT(qrotate_, SUF)(a, p, rp);
    r[0] = rp[0] + t[0]; r[1] = rp[1] + t[1]; r[2] = rp[2] + t[2];
}

/*
 * Divide by the dual norm |r| + eps (r.d)/|r|: real r/|r|, dual d/|r| - q (q.d)/|r|
 * with q = r/|r|, so that |q| = 1 and q.q' = 0 to rounding.  The caller rejects
 * a zero real part.
 */
static inline void CAT(dqnormalize_, SUF)(const T *a, T *r)
{
    /* Scale by the largest |real component| first: no overflow or underflow in |q|^2. */
    T s = 0;
    for (int k = 0; k < 4; k++) if (FABS(a[k]) > s) s = FABS(a[k]);
    T q[4], n2 = 0, qd = 0;
    for (int k = 0; k < 4; k++) { q[k] = a[k] / s; n2 += q[k] * q[k]; }
    const T ns = SQRT(n2), n = ns * s;
    for (int k = 0; k < 4; k++) { q[k] /= ns; qd += q[k] * a[4 + k]; }
    for (int k = 0; k < 4; k++) { r[k] = q[k]; r[4 + k] = (a[4 + k] - q[k] * qd) / n; }
}

/* | |q|^2 - 1 |, NaN-propagating. */
static inline T CAT(qunitdefect_, SUF)(const T *q)
{
    return FABS(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1);
}

/* max(| |r|^2 - 1 |, |r.d| / max(1, |d|)): the second term is unit-free. */
static inline T CAT(dqunitdefect_, SUF)(const T *a)
{
    const T e1 = CAT(qunitdefect_, SUF)(a);
    const T rd = a[0] * a[4] + a[1] * a[5] + a[2] * a[6] + a[3] * a[7];
    const T dn = SQRT(a[4] * a[4] + a[5] * a[5] + a[6] * a[6] + a[7] * a[7]);
    const T e2 = FABS(rd) / (dn > 1 ? dn : 1);
    return (e1 > e2 ? e1 : e2) + 0 * (e1 + e2);
}

/* ----------------------------------------------- screw exp / log / ScLERP */

/*
 * With theta = |omega| and s(theta) = sin(theta/2) / theta, the unit dual quaternion
 * of the twist (omega, v) is
 *     real = (cos(theta/2), s omega)
 *     dual = (-(p/2) s, s v + p g omega),   p = omega . v,  g = s'(theta) / theta,
 * (dual-number evaluation of cos and sin of the dual angle theta + eps d, d = p / theta).
 * s has no cancellation; g = (theta/2 cos(theta/2) - sin(theta/2)) / theta^3 does, so
 * it is a Taylor series below theta = 1 (terms to theta^16: full precision).
 */
static inline T CAT(sinc_half_, SUF)(T theta)
{
    return theta == 0 ? (T)0.5 : SIN(theta / 2) / theta;
}

static inline T CAT(gfun_, SUF)(T theta)
{
    if (theta < 1) {
        /* sum_{k>=1} (-1)^k 2k theta^(2k-2) / (2^(2k+1) (2k+1)!) */
        const T x = theta * theta;
        T r = (T)(18.0 / (524288.0 * 121645100408832000.0));      /* k = 9 */
        r = (T)(-16.0 / (131072.0 * 355687428096000.0)) + x * r;  /* k = 8 */
        r = (T)(14.0 / (32768.0 * 1307674368000.0)) + x * r;      /* k = 7 */
        r = (T)(-12.0 / (8192.0 * 6227020800.0)) + x * r;        /* k = 6 */
        r = (T)(10.0 / (2048.0 * 39916800.0)) + x * r;            /* k = 5 */
        r = (T)(-8.0 / (512.0 * 362880.0)) + x * r;              /* k = 4 */
        r = (T)(6.0 / (128.0 * 5040.0)) + x * r;                  /* k = 3 */
        r = (T)(-4.0 / (32.0 * 120.0)) + x * r;                   /* k = 2 */
        r = (T)(2.0 / (8.0 * 6.0)) + x * r;                      /* k = 1 */
        return -r;
    }
    return ((theta / 2) * COS(theta / 2) - SIN(theta / 2)) / (theta * theta * theta);
}

/*
 * +1 or -1: the sign that makes the first non-zero component of q (in w, x, y, z
 * order) positive, so that q and -q (including w = +0 / -0 at a half turn) map to
 * the same representative.
 */
static inline T CAT(canon_sign_, SUF)(const T *q)
{
    for (int k = 0; k < 4; k++) {
        if (q[k] != 0) return q[k] < 0 ? -1 : 1;
    }
    return 1;
}

/* twist (omega, v), rotation first -> unit dual quaternion */
static inline void CAT(dqexp_, SUF)(const T *xi, T *r)
{
    const T wx = xi[0], wy = xi[1], wz = xi[2], vx = xi[3], vy = xi[4], vz = xi[5];
    const T theta = SQRT(wx * wx + wy * wy + wz * wz);
    const T s = CAT(sinc_half_, SUF)(theta), g = CAT(gfun_, SUF)(theta);
    const T p = wx * vx + wy * vy + wz * vz;
    r[0] = COS(theta / 2);
    r[1] = s * wx; r[2] = s * wy; r[3] = s * wz;
    r[4] = -(p / 2) * s;
    r[5] = s * vx + p * g * wx; r[6] = s * vy + p * g * wy; r[7] = s * vz + p * g * wz;
}

/* unit dual quaternion -> twist, the shortest one (theta in [0, pi]): -dq gives the same */
static inline void CAT(dqlog_, SUF)(const T *a, T *xi)
{
    const T sg = CAT(canon_sign_, SUF)(a);
    const T w = sg * a[0], ux = sg * a[1], uy = sg * a[2], uz = sg * a[3];
    const T dw = sg * a[4], dx = sg * a[5], dy = sg * a[6], dz = sg * a[7];
    const T n = SQRT(ux * ux + uy * uy + uz * uz);
    const T theta = 2 * ATAN2(n, w);
    const T s = CAT(sinc_half_, SUF)(theta), g = CAT(gfun_, SUF)(theta);
    const T wx = ux / s, wy = uy / s, wz = uz / s;
    const T p = -2 * dw / s;
    xi[0] = wx; xi[1] = wy; xi[2] = wz;
    xi[3] = (dx - p * g * wx) / s;
    xi[4] = (dy - p * g * wy) / s;
    xi[5] = (dz - p * g * wz) / s;
}

/* dq^t = exp(t log dq): the screw motion scaled along its axis */
static inline void CAT(dqpow_, SUF)(const T *a, const T *t, T *r)
{
    T xi[6];
    CAT(dqlog_, SUF)(a, xi);
    for (int k = 0; k < 6; k++) xi[k] *= t[0];
    CAT(dqexp_, SUF)(xi, r);
}

/* ScLERP a (a* b)^t along the shortest path (b's sign chosen so that a.b >= 0) */
static inline void CAT(sclerp_, SUF)(const T *a, const T *b, const T *t, T *r)
{
    T ac[8], bb[8], rel[8], step[8];
    const T dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    const T sg = dot < 0 ? -1 : 1;
    for (int k = 0; k < 8; k++) bb[k] = sg * b[k];
    CAT(dqconj_, SUF)(a, ac);
    CAT(dqmul_, SUF)(ac, bb, rel);
    CAT(dqpow_, SUF)(rel, t, step);
    CAT(dqmul_, SUF)(a, step, r);
}

/* Pluecker line (l, m) as a (3, 2) dual vector -> (R l, R m + t x R l) */
static inline void CAT(dqline_, SUF)(const T *a, const T *line, T *r)
{
    T l[3] = {line[0], line[2], line[4]}, m[3] = {line[1], line[3], line[5]};
    T rl[3], rm[3], t[3];
    CAT(qrotate_, SUF)(a, l, rl);
    CAT(qrotate_, SUF)(a, m, rm);
    CAT(dqtrans_, SUF)(a, t);
    r[0] = rl[0]; r[2] = rl[1]; r[4] = rl[2];
    r[1] = rm[0] + t[1] * rl[2] - t[2] * rl[1];
    r[3] = rm[1] + t[2] * rl[0] - t[0] * rl[2];
    r[5] = rm[2] + t[0] * rl[1] - t[1] * rl[0];
}

/* ------------------------------------------------------------ loop shapes */

#define LOADV(dst, p, s, n) \
    for (int k_ = 0; k_ < (n); k_++) (dst)[k_] = *(const T *)((p) + k_ * (s))
#define STOREV(src, p, s, n) \
    for (int k_ = 0; k_ < (n); k_++) *(T *)((p) + k_ * (s)) = (src)[k_]
#define LOADM(dst, p, s0, s1, nr, nc) \
    for (int i_ = 0; i_ < (nr); i_++) \
        for (int j_ = 0; j_ < (nc); j_++) (dst)[i_ * (nc) + j_] = *(const T *)((p) + i_ * (s0) + j_ * (s1))
#define STOREM(src, p, s0, s1, nr, nc) \
    for (int i_ = 0; i_ < (nr); i_++) \
        for (int j_ = 0; j_ < (nc); j_++) *(T *)((p) + i_ * (s0) + j_ * (s1)) = (src)[i_ * (nc) + j_]

/* (n) -> (m) */
#define LOOP_V_V(NAME, N, M)                                                              \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *o = args[1];                                                  \
        const npy_intp sa = steps[0], so = steps[1], ca = steps[2], co = steps[3];        \
        const npy_intp e = (npy_intp)sizeof(T);                                           \
        if (ca == e && co == e) { /* contiguous elements: constant strides */             \
            for (npy_intp i = 0; i < dims[0]; i++, a += sa, o += so) {                    \
                T x[N], r[M];                                                             \
                LOADV(x, a, e, N);                                                        \
                CAT(NAME##_, SUF)(x, r);                                                  \
                STOREV(r, o, e, M);                                                       \
            }                                                                             \
            return;                                                                       \
        }                                                                                 \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, o += so) {                        \
            T x[N], r[M];                                                                 \
            LOADV(x, a, ca, N);                                                           \
            CAT(NAME##_, SUF)(x, r);                                                      \
            STOREV(r, o, co, M);                                                          \
        }                                                                                 \
    }

/* (n),(m) -> (k) */
#define LOOP_VV_V(NAME, N, M, K)                                                          \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *b = args[1], *o = args[2];                                    \
        const npy_intp sa = steps[0], sb = steps[1], so = steps[2];                       \
        const npy_intp ca = steps[3], cb = steps[4], co = steps[5];                       \
        const npy_intp e = (npy_intp)sizeof(T);                                           \
        if (ca == e && cb == e && co == e) { /* contiguous elements: constant strides */  \
            for (npy_intp i = 0; i < dims[0]; i++, a += sa, b += sb, o += so) {           \
                T x[N], y[M], r[K];                                                       \
                LOADV(x, a, e, N);                                                        \
                LOADV(y, b, e, M);                                                        \
                CAT(NAME##_, SUF)(x, y, r);                                               \
                STOREV(r, o, e, K);                                                       \
            }                                                                             \
            return;                                                                       \
        }                                                                                 \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, b += sb, o += so) {               \
            T x[N], y[M], r[K];                                                           \
            LOADV(x, a, ca, N);                                                           \
            LOADV(y, b, cb, M);                                                           \
            CAT(NAME##_, SUF)(x, y, r);                                                   \
            STOREV(r, o, co, K);                                                          \
        }                                                                                 \
    }

/* (r,c) -> (m) */
#define LOOP_M_V(NAME, NR, NC, M)                                                         \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *o = args[1];                                                  \
        const npy_intp sa = steps[0], so = steps[1];                                      \
        const npy_intp c0 = steps[2], c1 = steps[3], co = steps[4];                       \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, o += so) {                        \
            T x[NR * NC], r[M];                                                           \
            LOADM(x, a, c0, c1, NR, NC);                                                  \
            CAT(NAME##_, SUF)(x, r);                                                      \
            STOREV(r, o, co, M);                                                          \
        }                                                                                 \
    }

/* (n) -> (r,c) */
#define LOOP_V_M(NAME, N, NR, NC)                                                         \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *o = args[1];                                                  \
        const npy_intp sa = steps[0], so = steps[1];                                      \
        const npy_intp ca = steps[2], o0 = steps[3], o1 = steps[4];                       \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, o += so) {                        \
            T x[N], r[NR * NC];                                                           \
            LOADV(x, a, ca, N);                                                           \
            CAT(NAME##_, SUF)(x, r);                                                      \
            STOREM(r, o, o0, o1, NR, NC);                                                 \
        }                                                                                 \
    }

/* (r,c) -> () */
#define LOOP_M_S(NAME, NR, NC)                                                            \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *o = args[1];                                                  \
        const npy_intp sa = steps[0], so = steps[1], c0 = steps[2], c1 = steps[3];        \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, o += so) {                        \
            T x[NR * NC];                                                                 \
            LOADM(x, a, c0, c1, NR, NC);                                                  \
            *(T *)o = CAT(NAME##_, SUF)(x);                                               \
        }                                                                                 \
    }

/* (n) -> () */
#define LOOP_V_S(NAME, N)                                                                 \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *o = args[1];                                                  \
        const npy_intp sa = steps[0], so = steps[1], ca = steps[2];                       \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, o += so) {                        \
            T x[N];                                                                       \
            LOADV(x, a, ca, N);                                                           \
            *(T *)o = CAT(NAME##_, SUF)(x);                                               \
        }                                                                                 \
    }

LOOP_VV_V(qmul, 4, 4, 4)
LOOP_V_V(qconj, 4, 4)
LOOP_VV_V(qrotate, 4, 3, 3)
LOOP_V_M(qtomat, 4, 3, 3)
LOOP_M_V(mattoq, 3, 3, 4)
LOOP_M_S(rotdefect, 3, 3)
LOOP_V_S(qunitdefect, 4)
LOOP_VV_V(dqmul, 8, 8, 8)
LOOP_V_V(dqconj, 8, 8)
LOOP_V_V(dqtrans, 8, 3)
LOOP_VV_V(dqfromrt, 4, 3, 8)
LOOP_V_M(dqtomat, 8, 4, 4)
LOOP_M_V(mattodq, 4, 4, 8)
LOOP_M_S(rigiddefect, 4, 4)
LOOP_VV_V(dqtransform, 8, 3, 3)
LOOP_V_V(dqnormalize, 8, 8)
LOOP_V_S(dqunitdefect, 8)

/* (n),(m),(k) -> (j): a scalar third operand has k = 1 and no core stride */
#define LOOP_VVS_V(NAME, N, M, K)                                                         \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *b = args[1], *c = args[2], *o = args[3];                      \
        const npy_intp sa = steps[0], sb = steps[1], sc = steps[2], so = steps[3];        \
        const npy_intp ca = steps[4], cb = steps[5], co = steps[6];                       \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, b += sb, c += sc, o += so) {      \
            T x[N], y[M], z[1], r[K];                                                     \
            LOADV(x, a, ca, N);                                                           \
            LOADV(y, b, cb, M);                                                           \
            z[0] = *(const T *)c;                                                         \
            CAT(NAME##_, SUF)(x, y, z, r);                                                \
            STOREV(r, o, co, K);                                                          \
        }                                                                                 \
    }

/* (n),() -> (k) */
#define LOOP_VS_V(NAME, N, K)                                                             \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *c = args[1], *o = args[2];                                    \
        const npy_intp sa = steps[0], sc = steps[1], so = steps[2];                       \
        const npy_intp ca = steps[3], co = steps[4];                                      \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, c += sc, o += so) {               \
            T x[N], z[1], r[K];                                                           \
            LOADV(x, a, ca, N);                                                           \
            z[0] = *(const T *)c;                                                         \
            CAT(NAME##_, SUF)(x, z, r);                                                   \
            STOREV(r, o, co, K);                                                          \
        }                                                                                 \
    }

/* (n),(r,c) -> (r,c) */
#define LOOP_VM_M(NAME, N, NR, NC)                                                        \
    static void CAT(NAME##_loop_, SUF)(char **args, npy_intp const *dims,                  \
                                       npy_intp const *steps, void *NPY_UNUSED(data))       \
    {                                                                                     \
        char *a = args[0], *b = args[1], *o = args[2];                                    \
        const npy_intp sa = steps[0], sb = steps[1], so = steps[2];                       \
        const npy_intp ca = steps[3], b0 = steps[4], b1 = steps[5];                       \
        const npy_intp o0 = steps[6], o1 = steps[7];                                      \
        for (npy_intp i = 0; i < dims[0]; i++, a += sa, b += sb, o += so) {               \
            T x[N], y[NR * NC], r[NR * NC];                                               \
            LOADV(x, a, ca, N);                                                           \
            LOADM(y, b, b0, b1, NR, NC);                                                  \
            CAT(NAME##_, SUF)(x, y, r);                                                   \
            STOREM(r, o, o0, o1, NR, NC);                                                 \
        }                                                                                 \
    }

LOOP_V_V(dqexp, 6, 8)
LOOP_V_V(dqlog, 8, 6)
LOOP_VS_V(dqpow, 8, 8)
LOOP_VVS_V(sclerp, 8, 8, 8)
LOOP_VM_M(dqline, 8, 3, 2)

#undef LOOP_VVS_V
#undef LOOP_VS_V
#undef LOOP_VM_M

#undef LOOP_V_V
#undef LOOP_VV_V
#undef LOOP_M_V
#undef LOOP_V_M
#undef LOOP_M_S
#undef LOOP_V_S
#undef LOADV
#undef STOREV
#undef LOADM
#undef STOREM

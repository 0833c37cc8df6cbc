/* The linearly implicit obstacle SBDF2 step of the bead chain, in C (issue 14).
 *
 * wavefamily.chain.obstacles.ImplicitObstacleSBDF2._step_general followed by the contact check of
 * ContactCheckedStepper.step, n times in one call: the optional accelerator of the obstacle flow
 * map (wavefamily.chain.obstacles.CObstacleStep, loaded by wavefamily.chain.accel.load_obstacle).
 * The numpy path is the reference: the same formulas in the same order of operations where it is
 * cheap to keep it (the pair order of the cell-list search, the order of np.add.at), so that the
 * two agree to rounding (tests/test_obstacle_kernel.py); the band Cholesky and the triangular
 * solves follow LAPACK's reference dpbtf2/dpbtrs (OpenBLAS may fuse multiply-adds: rounding).
 *
 * The projection onto the links, the tridiagonal solve and the banded solve of the constant
 * operator are the fixed step's own (_sbdf2_kernel.c, included here: one copy of that code).
 *
 * Per step (state r, r_old, d = links(r), d_old, lam, lam_old, g_old = W^-1 (forces but bending)
 * + flow at r_old):
 *   lam_hat = 2 lam - lam_old, e_hat = 2 d - d_old, g = W^-1 (motor + wall + repulsion)(r) + v_s k,
 *   rhs = (4 r - r_old) + 2 dt ((2 g - g_old) + W^-1 G(e_hat)^T lam_hat),
 *   no bead in range:  (3 W + 2 dt K) x = W rhs       (the constant factor, from Python),
 *   else (3 W + 2 dt (K + S)) x = W rhs + 2 dt S (2 r - r_old)   (interleaved band, kd = 2 D),
 *   then the projection (c = 2 dt / 3), then the contact check of the new state.
 * S = sum over the pairs in range of -f'(s) n n^T (ObstacleSet.normal_stiffness); the repulsion
 * f = A (l / s - 1)^p along the outward normal (ObstacleSet.add_force).
 */
#include "_sbdf2_kernel.c"

/* y^p with numpy's fast paths (y ** 2.0 is square, y ** 1.0 a copy) */
static double powp(double y, double p)
{
    if (p == 2.0) return y * y;
    if (p == 1.0) return y;
    return pow(y, p);
}

typedef struct {
    int N, D, ng, has_wall, max_iter;
    const long long *gi;     /* per group 6: p, Kc, M, shape[0..2] */
    const double *gd;        /* per group 13: cutoff, lo[0..2], P (p x D, row-major, 3 x 3 room) */
    const long long *const *gcand; /* per group: cand ((cells + 1) x Kc) */
    const double *const *gcent;    /* per group: centres padded ((M + 1) x p) */
    const double *const *grad;     /* per group: radii (M) */
    double rep_A, rep_l, rep_p;
} obstacles;

/* The pairs within the cutoff of r (ObstacleSet._pairs, cells), per group in bead order, and of those
 * within the range: their force vectors (pv, (np, D)) and beads (pb), and the normal stiffness summed
 * per bead into S (N x D x D, zeroed here) with mask[i] = 1 for a bead that has one.  Returns 3 on
 * contact (a pair within the cutoff with gap s <= 0), else 0.  *npairs: the pairs in range. */
static int pairs_eval(const obstacles *o, const double *r, int *pb, double *pv, int *npairs, double *S,
                      char *mask, int want_S)
{
    const int N = o->N, D = o->D;
    int n = 0;
    if (want_S) {
        memset(S, 0, sizeof(double) * N * D * D);
        memset(mask, 0, N);
    }
    const double A = o->rep_A, l = o->rep_l, p = o->rep_p;
    for (int gr = 0; gr < o->ng; gr++) {
        const long long *gi = o->gi + 6 * gr;
        const double *gd = o->gd + 13 * gr;
        const int pd = (int)gi[0], Kc = (int)gi[1], M = (int)gi[2];
        const double cutoff = gd[0];
        const double *lo = gd + 1, *P = gd + 4;
        const long long *cand = o->gcand[gr];
        const double *C = o->gcent[gr], *R = o->grad[gr];
        long long ncells = 1;
        for (int k = 0; k < pd; k++) ncells *= gi[3 + k];
        for (int i = 0; i < N; i++) {
            double q[3];
            for (int k = 0; k < pd; k++) {
                double s = 0.0;
                for (int j = 0; j < D; j++) s += r[i * D + j] * P[k * D + j];
                q[k] = s;
            }
            long long flat = 0;
            int inside = 1;
            for (int k = 0; k < pd; k++) {
                double c = floor((q[k] - lo[k]) / cutoff);
                if (!(c >= 0.0 && c < (double)gi[3 + k])) { inside = 0; break; }
                flat = flat * gi[3 + k] + (long long)c;
            }
            if (!inside) flat = ncells;
            const long long *row = cand + flat * Kc;
            for (int col = 0; col < Kc; col++) {
                const long long jj = row[col];
                if (jj >= M) continue;
                double off[3], ss = 0.0;
                for (int k = 0; k < pd; k++) {
                    off[k] = q[k] - C[jj * pd + k];
                    ss += off[k] * off[k];
                }
                const double dist = sqrt(ss);
                if (!(dist < cutoff)) continue;
                const double s = dist - R[jj];
                if (s <= 0.0) return 3;
                if (!(s < l)) continue;
                /* the force: A y^p / dist along off (y = max(l / s - 1, 0)), in the bead's space */
                double y = l / s - 1.0;
                if (y < 0.0) y = 0.0;
                const double f = (A * powp(y, p)) / dist;
                double *v = pv + (size_t)n * D;
                for (int j = 0; j < D; j++) {
                    double t = 0.0;
                    for (int k = 0; k < pd; k++) t += (off[k] * f) * P[k * D + j];
                    v[j] = t;
                }
                pb[n++] = i;
                if (want_S) {
                    double y1 = l / s - 1.0;
                    double kn = A * p * powp(y1, p - 1.0) * l / (s * s);
                    double nv[3];
                    for (int j = 0; j < D; j++) {
                        double t = 0.0;
                        for (int k = 0; k < pd; k++) t += (off[k] / dist) * P[k * D + j];
                        nv[j] = t;
                    }
                    double *Sb = S + (size_t)i * D * D;
                    for (int a = 0; a < D; a++)
                        for (int b = 0; b < D; b++) Sb[a * D + b] += (kn * nv[a]) * nv[b];
                    mask[i] = 1;
                }
            }
        }
    }
    *npairs = n;
    return 0;
}

/* g = W^-1 (motor + wall + the pair forces) + v_s k at r (ChainModel.nonstiff_velocity); 2: wall. */
static int nonstiff(const obstacles *o, const double *r, const double *w, double half_fk, double v_s,
                    double wall_A, double wall_l, const int *pb, const double *pv, int np, double *g)
{
    const int N = o->N, D = o->D;
    int i, k;
    for (k = 0; k < D; k++) {
        for (i = 1; i < N - 1; i++) g[i * D + k] = 0.0 - half_fk * (r[(i + 1) * D + k] - r[(i - 1) * D + k]);
        if (N > 1) {
            g[k] = 0.0 - half_fk * r[D + k];
            g[(N - 1) * D + k] = 0.0 - half_fk * (r[(N - 1) * D + k] - r[(N - 2) * D + k]);
        } else {
            g[k] = 0.0 - half_fk * (r[k] - 0.0); /* (N = 1: out[0] and out[-1] are one bead) */
        }
    }
    if (o->has_wall) {
        for (i = 0; i < N; i++) {
            double y = r[i * D] / wall_l;
            if (y <= -1.0) return 2;
            double in = y < 0.0 ? y : 0.0;
            g[i * D] += wall_A * (in * in) / ((in + 1.0) * (in + 1.0));
        }
    }
    for (int m = 0; m < np; m++)
        for (k = 0; k < D; k++) g[pb[m] * D + k] += pv[(size_t)m * D + k];
    for (i = 0; i < N; i++)
        for (k = 0; k < D; k++) g[i * D + k] /= w[i];
    if (v_s != 0.0)
        for (i = 0; i < N; i++) g[i * D + D - 1] += v_s;
    return 0;
}

/* LAPACK dpbtf2 (upper, bandwidth kd) on ab ((kd + 1) x n, ab[(kd + i - j) n + j] = A[i, j]); 1 if not
 * positive definite. */
static int pbtf2_kd(int n, int kd, double *ab)
{
    for (int j = 0; j < n; j++) {
        double ajj = ab[kd * n + j];
        if (!(ajj > 0.0)) return 1;
        ajj = sqrt(ajj);
        ab[kd * n + j] = ajj;
        int kn = n - 1 - j < kd ? n - 1 - j : kd;
        if (kn > 0) {
            double rc = 1.0 / ajj;
            for (int m = 1; m <= kn; m++) ab[(kd - m) * n + j + m] *= rc; /* A[j, j + m] */
            for (int cc = 1; cc <= kn; cc++) {                            /* dsyr, upper */
                double xc = ab[(kd - cc) * n + j + cc];
                if (xc == 0.0) continue;
                double temp = -xc;
                for (int ii = 1; ii <= cc; ii++)
                    ab[(kd + ii - cc) * n + j + cc] += ab[(kd - ii) * n + j + ii] * temp;
            }
        }
    }
    return 0;
}

/* (U^T U) x = b in place (LAPACK dpbtrs: dtbsv upper transposed, then upper). */
static void pbtrs_kd(int n, int kd, const double *ab, double *b)
{
    for (int j = 0; j < n; j++) {
        double t = b[j];
        for (int i = j - kd < 0 ? 0 : j - kd; i < j; i++) t -= ab[(kd + i - j) * n + j] * b[i];
        b[j] = t / ab[kd * n + j];
    }
    for (int j = n - 1; j >= 0; j--) {
        if (b[j] != 0.0) {
            b[j] /= ab[kd * n + j];
            double t = b[j];
            for (int i = j - 1; i >= (j - kd < 0 ? 0 : j - kd); i--) b[i] -= t * ab[(kd + i - j) * n + j];
        }
    }
}

/* p (pointers): 0 r, 1 r_old, 2 d, 3 d_old (N, D), 4 lam, 5 lam_old (N), 6 g_old (N, D) -- the state,
 * updated in place to the last good step --, 7 w (N), 8 chol ((3, N): the factor of 3 W + 2 dt K,
 * Python's dpbtrf), 9 k0 (N), 10 k1 (N - 1), 11 k2 (N - 2) (K's bands), 12 ndw, 13 offw, 14 cw (the
 * projection's scaled inverse drags at c = 2 dt / 3), 15 work (doubles, obstacle_work_size), 16 iwork
 * (ints, N + pair capacity), 17 gi, 18 gd, 19 gcand, 20 gcent, 21 grad (the groups, as obstacles).
 * ip: 0 N, 1 D, 2 has_wall, 3 max_iter, 4 steps asked, 5 g_old given (1) or to evaluate at r_old (0),
 * 6 groups, 7 pair capacity (the most pairs within the range at once: N times the sum of Kc).
 * par: 0 2 dt, 1 f_k / 2, 2 v_s, 3 wall strength, 4 wall width, 5 b^2, 6 the projection's tolerance on
 * |d|^2 - b^2, 7 repulsion strength A, 8 range l, 9 exponent p.
 * cnt (out, int64): 0 steps taken, 1 Newton iterations, 2 force evaluations (rhs), 3 implicit steps
 * (a bead in range), 4 the code of the step that failed (0: none), 5 whether g_old (p[6]) is valid.
 * Codes: 1 projection or the implicit operator failed, 2 wall singularity, 3 a bead at an obstacle's
 * core (at r_old, r or the new state).  The state is always the last good one. */
int obstacle_run(double *const *p, const int *ip, const double *par, long long *cnt)
{
    const int N = ip[0], D = ip[1], ND = N * D, nsteps = ip[4], cap = ip[7];
    const int kd = 2 * D, nb = ND;
    double *r = p[0], *r_old = p[1], *d = p[2], *d_old = p[3], *lam = p[4], *lam_old = p[5], *g_old = p[6];
    const double *w = p[7], *chol = p[8], *k0 = p[9], *k1 = p[10], *k2 = p[11];
    const double *ndw = p[12], *offw = p[13], *cw = p[14];
    obstacles o = {N, D, ip[6], ip[2], ip[3], (const long long *)p[17], p[18], (const long long *const *)p[19],
                   (const double *const *)p[20], (const double *const *)p[21], par[7], par[8], par[9]};
    const double two_dt = par[0], half_fk = par[1], v_s = par[2], wall_A = par[3], wall_l = par[4];
    const double b2 = par[5], lim = par[6];
    double *wk = p[15];
    double *e = wk, *rs = e + ND, *E0 = rs + ND, *E1 = E0 + ND, *E2 = E1 + ND, *g = E2 + ND;
    double *r_new = g + ND, *d_new = r_new + ND, *tmp = d_new + ND;
    double *S = tmp + ND, *S_new = S + ND * D;
    double *pv = S_new + ND * D, *pv_new = pv + (size_t)cap * D;
    double *lam_hat = pv_new + (size_t)cap * D, *lam_new = lam_hat + N, *tg = lam_new + N, *dl = tg + N,
           *dg = dl + N, *du = dg + N;
    double *ab = du + N; /* (kd + 1) x ND */
    int *pb = (int *)p[16], *pb_new = pb + cap;
    char *mask = (char *)(pb_new + cap), *mask_new = mask + N;
    int np = 0, np_new = 0, have_g = ip[5], i, k, code = 0;
    long long steps = 0, newton = 0, rhs_n = 0, impl = 0;

    /* the pairs at r (the force g and the stiffness S of the first step) */
    code = pairs_eval(&o, r, pb, pv, &np, S, mask, 1);
    for (int st = 0; st < nsteps && !code; st++) {
        int it = 0;
        if (!have_g) {
            int np_old;
            code = pairs_eval(&o, r_old, pb_new, pv_new, &np_old, NULL, NULL, 0);
            if (code) break;
            code = nonstiff(&o, r_old, w, half_fk, v_s, wall_A, wall_l, pb_new, pv_new, np_old, g_old);
            if (code) break;
            rhs_n++;
            have_g = 1;
        }
        code = nonstiff(&o, r, w, half_fk, v_s, wall_A, wall_l, pb, pv, np, g);
        if (code) break;
        for (i = 0; i < N; i++) {
            lam_hat[i] = 2.0 * lam[i] - lam_old[i];
            for (k = 0; k < D; k++) e[i * D + k] = 2.0 * d[i * D + k] - d_old[i * D + k];
        }
        /* rhs = (4 r - r_old) + 2 dt ((2 g - g_old) + W^-1 G(e_hat)^T lam_hat), then z = W rhs */
        for (i = 0; i < N; i++) {
            for (k = 0; k < D; k++) {
                double t = -(lam_hat[i] * e[i * D + k]);
                if (i + 1 < N) t += lam_hat[i + 1] * e[(i + 1) * D + k];
                double s = (2.0 * g[i * D + k] - g_old[i * D + k]) + t / w[i];
                rs[i * D + k] = w[i] * ((4.0 * r[i * D + k] - r_old[i * D + k]) + two_dt * s);
            }
        }
        int any = 0;
        for (i = 0; i < N; i++) any |= mask[i];
        if (!any) {
            pbtrs(N, D, chol, rs);
        } else {
            /* z[rows] += 2 dt S (2 r - r_old); (3 W + 2 dt (K + S)) in interleaved band storage */
            for (i = 0; i < N; i++) {
                if (!mask[i]) continue;
                const double *Sb = S + (size_t)i * D * D;
                double v[3];
                for (k = 0; k < D; k++) v[k] = 2.0 * r[i * D + k] - r_old[i * D + k];
                for (int a = 0; a < D; a++) {
                    double t = 0.0;
                    for (int b = 0; b < D; b++) t += Sb[a * D + b] * v[b];
                    rs[i * D + a] += two_dt * t;
                }
            }
            memset(ab, 0, sizeof(double) * (kd + 1) * nb);
            for (i = 0; i < N; i++) {
                for (int al = 0; al < D; al++) {
                    ab[kd * nb + i * D + al] = 3.0 * w[i] + two_dt * k0[i];
                    if (i >= 1) ab[(kd - D) * nb + i * D + al] = two_dt * k1[i - 1];
                    if (i >= 2) ab[(kd - 2 * D) * nb + i * D + al] = two_dt * k2[i - 2];
                }
            }
            for (i = 0; i < N; i++) {
                if (!mask[i]) continue;
                const double *Sb = S + (size_t)i * D * D;
                for (int al = 0; al < D; al++)
                    for (int be = al; be < D; be++) ab[(kd + al - be) * nb + i * D + be] += two_dt * Sb[al * D + be];
            }
            if (pbtf2_kd(nb, kd, ab)) { code = 1; break; }
            pbtrs_kd(nb, kd, ab, rs);
            impl++;
        }
        if (project(N, D, e, rs, ndw, offw, cw, lam_hat, b2, lim, o.max_iter, E0, E1, E2, tg, dl, dg, du,
                    r_new, d_new, lam_new, &it)) { code = 1; break; }
        /* the contact check of the new state (its pairs are the next step's) */
        code = pairs_eval(&o, r_new, pb_new, pv_new, &np_new, S_new, mask_new, 1);
        if (code) break;
        for (i = 0; i < ND; i++) {
            if (!isfinite(r_new[i])) { code = 1; break; }
        }
        if (code) break;
        /* commit: the new state, and g at r becomes the next step's g_old */
        memcpy(r_old, r, sizeof(double) * ND);
        memcpy(r, r_new, sizeof(double) * ND);
        memcpy(d_old, d, sizeof(double) * ND);
        memcpy(d, d_new, sizeof(double) * ND);
        memcpy(lam_old, lam, sizeof(double) * N);
        memcpy(lam, lam_new, sizeof(double) * N);
        memcpy(g_old, g, sizeof(double) * ND);
        { int *t = pb; pb = pb_new; pb_new = t; }
        { double *t = pv; pv = pv_new; pv_new = t; }
        { double *t = S; S = S_new; S_new = t; }
        { char *t = mask; mask = mask_new; mask_new = t; }
        np = np_new;
        steps++;
        newton += it;
        rhs_n++;
    }
    (void)tmp;
    cnt[0] = steps;
    cnt[1] = newton;
    cnt[2] = rhs_n;
    cnt[3] = impl;
    cnt[4] = code;
    cnt[5] = have_g;
    return code;
}

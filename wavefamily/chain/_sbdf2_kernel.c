/* One SBDF2 step of the bead chain (wavefamily.chain.integrators.SBDF2.step, fast path), in C.
 *
 * The optional accelerator of wavefamily.chain.accel: the same arithmetic, in the same order
 * where it matters, as the numpy path (the reference; tests/test_chain_accel.py checks that
 * they agree to rounding), without numpy's per-call overhead, which is the whole cost of the
 * numpy step at N <= 1000.  Arrays are C-contiguous doubles; r, d, u are (N, D).
 *
 * Returns 0 on success, 1 if the projection failed (singular tridiagonal system, a non-finite
 * multiplier or no convergence in max_iter Newton iterations), 2 if a bead reached the wall
 * singularity.  On 1 or 2 the Python caller redoes the step through the numpy path, which
 * raises the package's own exception with its message.  *iters receives the Newton iterations.
 */
#include <math.h>
#include <string.h>

/* LAPACK dgtsv's algorithm (Gaussian elimination with partial pivoting), one right-hand side;
 * dl (n-1), d (n), du (n-1), b (n) are overwritten; b returns the solution. */
static int gtsv(int n, double *dl, double *d, double *du, double *b)
{
    int i;
    for (i = 0; i < n - 1; i++) {
        if (fabs(d[i]) >= fabs(dl[i])) {
            if (d[i] == 0.0) return 1;
            double fact = dl[i] / d[i];
            d[i + 1] -= fact * du[i];
            b[i + 1] -= fact * b[i];
            dl[i] = 0.0;
        } else {
            double fact = d[i] / dl[i];
            d[i] = dl[i];
            double temp = d[i + 1];
            d[i + 1] = du[i] - fact * temp;
            if (i < n - 2) {
                dl[i] = du[i + 1];
                du[i + 1] = -fact * dl[i];
            }
            du[i] = temp;
            temp = b[i];
            b[i] = b[i + 1];
            b[i + 1] = temp - fact * b[i + 1];
        }
    }
    if (d[n - 1] == 0.0) return 1;
    b[n - 1] /= d[n - 1];
    if (n > 1) b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2];
    for (i = n - 3; i >= 0; i--) b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i];
    return 0;
}

/* (U^T U) x = z in place, U upper banded (bandwidth 2) as LAPACK dpbtrf leaves it in ab (3, n):
 * U[i,i] = ab[2,i], U[i-1,i] = ab[1,i], U[i-2,i] = ab[0,i].  z is (n, D). */
static void pbtrs(int n, int D, const double *ab, double *z)
{
    const double *a0 = ab, *a1 = ab + n, *a2 = ab + 2 * n;
    for (int k = 0; k < D; k++) {
        for (int i = 0; i < n; i++) {
            double s = z[i * D + k];
            if (i >= 1) s -= a1[i] * z[(i - 1) * D + k];
            if (i >= 2) s -= a0[i] * z[(i - 2) * D + k];
            z[i * D + k] = s / a2[i];
        }
        for (int i = n - 1; i >= 0; i--) {
            double s = z[i * D + k];
            if (i + 1 < n) s -= a1[i + 1] * z[(i + 1) * D + k];
            if (i + 2 < n) s -= a0[i + 2] * z[(i + 2) * D + k];
            z[i * D + k] = s / a2[i];
        }
    }
}

/* u (N, D) holds -f_k/2 d_i per link on entry: the motor force on bead i is the half-links on
 * both sides of it (u_i + u_{i+1}, the last bead one half-link); then the wall force of
 * Eq. wallforce on the normal (first) coordinate.  2 if a bead reached the wall singularity,
 * else 0.  Shared by both steps. */
static int motor_and_wall(int N, int D, const double *r, int has_wall, double wall_A, double wall_l, double *u)
{
    int i, k;
    for (i = 0; i < N - 1; i++)
        for (k = 0; k < D; k++) u[i * D + k] += u[(i + 1) * D + k];
    if (has_wall) {
        for (i = 0; i < N; i++) {
            double y = r[i * D] / wall_l;
            if (y <= -1.0) return 2;
            double in = y < 0.0 ? y : 0.0;
            u[i * D] += wall_A * (in * in) / ((in + 1.0) * (in + 1.0));
        }
    }
    return 0;
}

/* The projection onto |d_i| = b along the links e (ChainModel._project), shared by both steps:
 * Newton on the link lengths from r_new = rs with the tridiagonal Jacobian whose bands are the
 * links e scaled by ndw (diagonal) and offw (off-diagonal) -- the inverse drags times the step
 * factor -- and the position update scaled by cw.  lam_new returns lam_hat + the correction.
 * Work: E0, E1, E2 (N, D); g, dl, dg, du (N).  0 on success (*iters Newton iterations), 1 if
 * it failed (singular system, a non-finite value, or no convergence in max_iter). */
static int project(int N, int D, const double *e, const double *rs, const double *ndw, const double *offw,
                   const double *cw, const double *lam_hat, double b2, double lim, int max_iter,
                   double *E0, double *E1, double *E2, double *g, double *dl, double *dg, double *du,
                   double *r_new, double *d_new, double *lam_new, int *iters)
{
    const int ND = N * D;
    int i, k, it;
    for (i = 0; i < N; i++) {
        for (k = 0; k < D; k++) {
            E0[i * D + k] = e[i * D + k] * ndw[i];
            E1[i * D + k] = i + 1 < N ? e[(i + 1) * D + k] * offw[i] : 0.0;
            E2[i * D + k] = i >= 1 ? e[(i - 1) * D + k] * offw[i - 1] : 0.0;
        }
        lam_new[i] = 0.0;
    }
    memcpy(r_new, rs, sizeof(double) * ND);
    for (it = 1; it <= max_iter + 1; it++) {
        double gmax = 0.0;
        for (i = 0; i < N; i++) {
            double s = 0.0;
            for (k = 0; k < D; k++) {
                double v = i == 0 ? r_new[k] : r_new[i * D + k] - r_new[(i - 1) * D + k];
                d_new[i * D + k] = v;
                s += v * v;
            }
            g[i] = s - b2;
            if (fabs(g[i]) > gmax) gmax = fabs(g[i]);
        }
        if (!(gmax == gmax)) return 1; /* NaN */
        if (it > 1 && gmax <= lim) {
            *iters = it - 1;
            for (i = 0; i < N; i++) lam_new[i] += lam_hat[i];
            return 0;
        }
        if (it > max_iter) break;
        for (i = 0; i < N; i++) {
            double s0 = 0.0, s1 = 0.0, s2 = 0.0;
            for (k = 0; k < D; k++) {
                s0 += d_new[i * D + k] * E0[i * D + k];
                s1 += d_new[i * D + k] * E1[i * D + k];
                s2 += d_new[i * D + k] * E2[i * D + k];
            }
            dg[i] = s0;
            if (i + 1 < N) du[i] = s1;
            if (i >= 1) dl[i - 1] = s2;
            g[i] = -g[i];
        }
        if (gtsv(N, dl, dg, du, g)) return 1;
        for (i = 0; i < N; i++) {
            if (!isfinite(g[i])) return 1;
            lam_new[i] += g[i];
        }
        for (i = 0; i < N; i++) {
            for (k = 0; k < D; k++) {
                double s = -(lam_new[i] * e[i * D + k]);
                if (i + 1 < N) s += lam_new[i + 1] * e[(i + 1) * D + k];
                s *= cw[i];
                r_new[i * D + k] = rs[i * D + k] + s;
            }
        }
    }
    return 1;
}

int sbdf2_step(int N, int D,
               const double *r, const double *r_old, const double *d, const double *d_old,
               const double *lam, const double *lam_old, const double *u_old,
               const double *w, const double *chol, double two_dt, double flow_coef, double neg_half_fk,
               int has_wall, double wall_A, double wall_l,
               const double *neg_diag_w, const double *off_w, const double *c_w, double b2, double lim,
               int max_iter,
               double *work, /* 5 N D + 5 N doubles */
               double *r_new, double *lam_new, double *u, double *d_new, int *iters)
{
    const int ND = N * D;
    double *e = work, *rs = work + ND, *E0 = work + 2 * ND, *E1 = work + 3 * ND, *E2 = work + 4 * ND;
    double *lam_hat = work + 5 * ND, *g = lam_hat + N, *dl = g + N, *dg = dl + N, *du = dg + N;
    int i, k;

    /* lam_hat = 2 lam - lam_old, e_hat = 2 d - d_old, u = motor (+ wall) force */
    for (i = 0; i < N; i++) {
        lam_hat[i] = lam[i] + lam[i] - lam_old[i];
        for (k = 0; k < D; k++) {
            e[i * D + k] = d[i * D + k] + d[i * D + k] - d_old[i * D + k];
            u[i * D + k] = d[i * D + k] * neg_half_fk;
        }
    }
    if (motor_and_wall(N, D, r, has_wall, wall_A, wall_l, u)) return 2;
    /* W r_star = 2 dt (2 u - u_old - G(e)^T lam_hat) + 4 W r - W r_old (+ 2 dt v_s W k) */
    for (i = 0; i < N; i++) {
        for (k = 0; k < D; k++) {
            double f = lam_hat[i] * e[i * D + k];
            double s = u[i * D + k] + u[i * D + k];
            s -= u_old[i * D + k];
            s -= f;
            if (i + 1 < N) s += lam_hat[i + 1] * e[(i + 1) * D + k];
            s *= two_dt;
            s += (4.0 * w[i]) * r[i * D + k];
            s -= w[i] * r_old[i * D + k];
            rs[i * D + k] = s;
        }
        if (flow_coef != 0.0) rs[i * D + D - 1] += flow_coef * w[i];
    }
    pbtrs(N, D, chol, rs);

    /* projection onto |d_i| = b along the links e (ChainModel._project) */
    return project(N, D, e, rs, neg_diag_w, off_w, c_w, lam_hat, b2, lim, max_iter, E0, E1, E2, g, dl, dg, du,
                   r_new, d_new, lam_new, iters);
}

/* ---- the error-controlled (variable-step) SBDF2 of AdaptiveSBDF2, its estimate and controller ----
 *
 * wavefamily.chain.integrators.AdaptiveSBDF2.step, fast path, in C: the same formulas in the same
 * order as the numpy reference (AdaptiveSBDF2 with kernel="numpy": SBDF2.step at omega = 1,
 * AdaptiveSBDF2._variable_step otherwise, the Milne estimate and the Hairer-Wanner controller
 * with the step-size grid and hysteresis); tests/test_chain_adaptive.py checks that a run takes
 * the same accepted/rejected sequence and agrees to rounding.  The implicit operator
 * (a0 W + dt K) is factorised here per attempt (LAPACK dpbtf2's algorithm, ~10 N flops), so no
 * cache of factorisations is needed. */

/* LAPACK dpbtf2 (upper, kd = 2) on ab (3, n) in place; 1 if not positive definite. */
static int pbtf2(int n, double *ab)
{
    double *a0 = ab, *a1 = ab + n, *a2 = ab + 2 * n;
    for (int j = 0; j < n; j++) {
        double ajj = a2[j];
        if (!(ajj > 0.0)) return 1;
        ajj = sqrt(ajj);
        a2[j] = ajj;
        int kn = n - 1 - j < 2 ? n - 1 - j : 2;
        if (kn > 0) {
            double rc = 1.0 / ajj;
            double x1 = (a1[j + 1] *= rc), x2 = 0.0;
            if (kn == 2) x2 = (a0[j + 2] *= rc);
            a2[j + 1] += x1 * (-x1);
            if (kn == 2) {
                a1[j + 2] += x1 * (-x2);
                a2[j + 2] += x2 * (-x2);
            }
        }
    }
    return 0;
}

/* Model data of the variable step (fixed for a run). */
typedef struct {
    int N, D, has_wall, max_iter;
    const double *w, *inv_w, *kb; /* kb: K's upper band (3, N) as Bending.upper_banded(0, 1) */
    double neg_half_fk, v_s, wall_A, wall_l, b2, lim;
} vmodel;

/* One attempt: r_new, d_new, lam_new, u from the state at coefficients (a0, a1, a2, e1, e2) and
 * step dt.  0: success (*iters Newton iterations); 1: projection failed; 2: wall reached. */
static int vattempt(const vmodel *m, double a0, double a1, double a2, double e1, double e2, double dt,
                    const double *r, const double *r_old, const double *d, const double *d_old,
                    const double *lam, const double *lam_old, const double *u_old,
                    double *work, double *r_new, double *d_new, double *lam_new, double *u, int *iters)
{
    const int N = m->N, D = m->D, ND = N * D;
    const double *w = m->w, *iw = m->inv_w;
    double *e = work, *rs = work + ND, *E0 = work + 2 * ND, *E1 = work + 3 * ND, *E2 = work + 4 * ND;
    double *lam_hat = work + 5 * ND, *g = lam_hat + N, *dl = g + N, *dg = dl + N, *du = dg + N;
    double *ab = du + N; /* 3 N */
    double *ndw = ab + 3 * N, *offw = ndw + N, *cw = offw + N;
    int i, k;

    for (i = 0; i < N; i++) {
        lam_hat[i] = e1 * lam[i] - e2 * lam_old[i];
        for (k = 0; k < D; k++) {
            e[i * D + k] = e1 * d[i * D + k] - e2 * d_old[i * D + k];
            u[i * D + k] = d[i * D + k] * m->neg_half_fk;
        }
    }
    if (motor_and_wall(N, D, r, m->has_wall, m->wall_A, m->wall_l, u)) return 2;
    /* W r* rhs = dt (e1 u_n - e2 u_{n-1} - G(e_hat)^T lam_hat) + W (a1 r_n - a2 r_{n-1}) (+ dt v_s W k) */
    for (i = 0; i < N; i++) {
        for (k = 0; k < D; k++) {
            double s = e1 * u[i * D + k] - e2 * u_old[i * D + k];
            s -= lam_hat[i] * e[i * D + k];
            if (i + 1 < N) s += lam_hat[i + 1] * e[(i + 1) * D + k];
            s *= dt;
            s += w[i] * (a1 * r[i * D + k] - a2 * r_old[i * D + k]);
            rs[i * D + k] = s;
        }
        if (m->v_s != 0.0) rs[i * D + D - 1] += (dt * m->v_s) * w[i];
    }
    /* (a0 W + dt K), factorised */
    for (i = 0; i < N; i++) {
        ab[2 * N + i] = a0 * w[i] + dt * m->kb[2 * N + i];
        ab[N + i] = i >= 1 ? dt * m->kb[N + i] : 0.0;
        ab[i] = i >= 2 ? dt * m->kb[i] : 0.0;
    }
    if (pbtf2(N, ab)) return 1;
    pbtrs(N, D, ab, rs);

    /* the projection (ChainModel._project) with c = dt / a0: its scaled inverse drags first */
    const double c = dt / a0;
    for (i = 0; i < N; i++) {
        double both = iw[i] + (i >= 1 ? iw[i - 1] : 0.0);
        if (i == 0) both = iw[0];
        ndw[i] = (-2.0 * c) * both;
        offw[i] = (2.0 * c) * iw[i];
        cw[i] = c * iw[i];
    }
    return project(N, D, e, rs, ndw, offw, cw, lam_hat, m->b2, m->lim, m->max_iter, E0, E1, E2, g, dl, dg, du,
                   r_new, d_new, lam_new, iters);
}

/* AdaptiveSBDF2._grid */
static double vgrid(double dt, double dt_max, double dt_min, double G)
{
    if (dt >= dt_max) return dt_max;
    double k = ceil(G * log2(dt_max / dt) - 1e-9);
    double v = dt_max * pow(2.0, -k / G);
    return v > dt_min ? v : dt_min;
}

/* p: pointers r, r_old, r_older, d, d_old (N, D), lam, lam_old (N), u_old (N, D) -- the state, updated
 * in place --, w, inv_w (N), kb (3, N: K's upper band as Bending.upper_banded(0, 1)), work (8 N D + 15 N).
 * ip: N, D, has_wall, max_iter.
 * ctl (in/out): 0 t, 1 h, 2 h_old (NaN: none), 3 dt (the next step), 4 rtol, 5 atol, 6 safety, 7 fac_min,
 * 8 fac_max, 9 grow, 10 dt_max, 11 dt_min, 12 omega0, 13 last_err (NaN: none), 14 smallest and 15 largest
 * accepted step, 16 grid (steps per factor 2), 17 the failing dt (codes 3, 4); the model: 18 -f_k/2,
 * 19 v_s, 20 wall strength, 21 wall width, 22 b^2, 23 the projection's tolerance on |d|^2 - b^2; the
 * call: 24 t_until, 25 t_stop (NaN: none), 26 slack, 27 max_accept.
 * cnt (in/out, int64): 0 accepted steps, 1 rejected, 2 attempts, 3 rhs evaluations, 4 Newton iterations,
 * 5 whether r_older holds a state, 6 (out) accepted in this call.
 * Takes accepted steps until t >= t_until - slack or max_accept of them, none past t_stop.
 * Returns 0; 2 if a bead reached the wall singularity (state: the last accepted step); 3 if the step fell
 * below dt_min; 4 if a step was rejected at dt_min. */
static int vloop(double *const *p, const int *ip, double *ctl, long long *cnt,
                 double t_until, double t_stop, double slack, int max_accept)
{
    const int N = ip[0], D = ip[1];
    double *r = p[0], *r_old = p[1], *r_older = p[2], *d = p[3], *d_old = p[4];
    double *lam = p[5], *lam_old = p[6], *u_old = p[7], *work = p[11];
    const int ND = N * D;
    vmodel m = {N, D, ip[2], ip[3], p[8], p[9], p[10], ctl[18], ctl[19], ctl[20], ctl[21], ctl[22], ctl[23]};
    double *r_new = work + 5 * ND + 15 * N, *d_new = r_new + ND, *u = d_new + ND;
    double *lam_new = work + 5 * ND + 12 * N; /* after the attempt's 12 N scalars */
    const int has_stop = t_stop == t_stop;
    const double rtol = ctl[4], atol = ctl[5], safety = ctl[6], fac_min = ctl[7], fac_max = ctl[8];
    const double grow = ctl[9], dt_max = ctl[10], dt_min = ctl[11], omega0 = ctl[12], G = ctl[16];
    int accepted = 0;
    while (accepted < max_accept && ctl[0] < t_until - slack) {
        const double t = ctl[0], h = ctl[1], h_old = ctl[2];
        int rejected = 0;
        for (;;) {
            double dt = ctl[3];
            if (fac_max * h < dt) dt = fac_max * h;
            if (has_stop) {
                double left = t_stop - t;
                if (left <= dt * (1.0 + 1e-9)) dt = left;
                else if (left < 2.0 * dt) dt = 0.5 * left;
            }
            if (dt < dt_min * (1.0 - 1e-12) && (!has_stop || dt < t_stop - t)) {
                ctl[17] = dt;
                return 3;
            }
            double omega = dt / h, a0, a1, a2, e1, e2;
            if (fabs(omega - 1.0) < 1e-12) {
                a0 = 1.5; a1 = 2.0; a2 = 0.5; e1 = 2.0; e2 = 1.0;
            } else {
                a0 = (1.0 + 2.0 * omega) / (1.0 + omega); a1 = 1.0 + omega; a2 = omega * omega / (1.0 + omega);
                e1 = 1.0 + omega; e2 = omega;
            }
            int it = 0;
            int code = vattempt(&m, a0, a1, a2, e1, e2, dt, r, r_old, d, d_old, lam, lam_old, u_old,
                                work, r_new, d_new, lam_new, u, &it);
            if (code == 2) return 2;
            double fac;
            if (code == 1) { /* rejected, retried at a quarter of the size */
                fac = 0.25;
            } else {
                cnt[2] += 1; cnt[3] += 1; cnt[4] += it;
                double err = NAN;
                if (cnt[5] && cnt[0] >= 3) { /* the Milne estimate, history free of the Euler start */
                    double x0 = -h - h_old, x1 = -h, x2 = 0.0, l0 = 1.0, l1 = 1.0, l2 = 1.0;
                    l0 *= (dt - x1) / (x0 - x1); l0 *= (dt - x2) / (x0 - x2);
                    l1 *= (dt - x0) / (x1 - x0); l1 *= (dt - x2) / (x1 - x2);
                    l2 *= (dt - x0) / (x2 - x0); l2 *= (dt - x1) / (x2 - x1);
                    double ma0 = a0, ma1 = a1, ma2 = a2;
                    { /* _milne uses sbdf2_coefficients(dt / h) also at omega = 1 (the same values) */
                        double wq = dt / h;
                        ma0 = (1.0 + 2.0 * wq) / (1.0 + wq); ma1 = 1.0 + wq; ma2 = wq * wq / (1.0 + wq);
                    }
                    double cb = (ma1 * pow(dt, 3.0) - ma2 * pow(dt + h, 3.0)) / (6.0 * ma0);
                    double cp = dt * (dt + h) * (dt + h + h_old) / 6.0;
                    double coef = fabs(cb / (cp - cb)) / (omega0 * dt) / sqrt((double)ND);
                    double s = 0.0;
                    for (int q = 0; q < ND; q++) {
                        double est = r_new[q] - l2 * r[q];
                        est -= l1 * r_old[q];
                        est -= l0 * r_older[q];
                        est /= fabs(r_new[q]) * rtol + atol;
                        s += est * est;
                    }
                    err = coef * sqrt(s);
                    if (!isfinite(err)) err = INFINITY;
                }
                ctl[13] = err;
                int has_err = err == err;
                fac = has_err ? safety * pow(err > 1e-10 ? err : 1e-10, -0.5) : fac_max;
                if (!(has_err && err > 1.0)) { /* accepted */
                    fac = (rejected || (has_err && fac < grow)) ? 1.0 : (fac < fac_max ? fac : fac_max);
                    double base = (has_stop && dt < ctl[3]) ? ctl[3] : dt;
                    double nd = vgrid(base * fac, dt_max, dt_min, G);
                    ctl[3] = nd < dt_max ? nd : dt_max;
                    cnt[0] += 1;
                    if (dt < ctl[14]) ctl[14] = dt;
                    if (dt > ctl[15]) ctl[15] = dt;
                    memcpy(r_older, r_old, sizeof(double) * ND);
                    memcpy(r_old, r, sizeof(double) * ND);
                    memcpy(r, r_new, sizeof(double) * ND);
                    memcpy(d_old, d, sizeof(double) * ND);
                    memcpy(d, d_new, sizeof(double) * ND);
                    memcpy(u_old, u, sizeof(double) * ND);
                    memcpy(lam_old, lam, sizeof(double) * N);
                    memcpy(lam, lam_new, sizeof(double) * N);
                    cnt[5] = 1;
                    ctl[0] = t + dt;
                    ctl[2] = h;
                    ctl[1] = dt;
                    accepted++;
                    cnt[6] += 1;
                    break;
                }
                fac = fac > fac_min ? fac : fac_min;
            }
            /* AdaptiveSBDF2._reject */
            cnt[1] += 1;
            if (dt <= dt_min * (1.0 + 1e-12)) {
                ctl[17] = dt;
                return 4;
            }
            ctl[3] = vgrid(dt * fac, dt_max, dt_min, G);
            rejected = 1;
        }
    }
    return 0;
}

/* The quadratic dense output at time t of rows (n_rows) of the state into out (n_rows, D):
 * AdaptiveSBDF2.dense, the same formula (the line through the last two states before a third). */
static void vdense(const double *r, const double *r_old, const double *r_older, int has_older, int D,
                   double t1, double h, double h_old, double t, const long long *rows, int n_rows, double *out)
{
    double w0 = 0.0, w1, w2;
    if (has_older) {
        double x0 = t1 - h - h_old, x1 = t1 - h;
        double a = t - x0, b = t - x1, c = t - t1;
        w2 = a * b / ((t1 - x0) * (t1 - x1));
        w1 = a * c / ((x1 - x0) * (x1 - t1));
        w0 = b * c / ((x0 - x1) * (x0 - t1));
    } else {
        w1 = 1.0; w1 *= (t - t1) / ((t1 - h) - t1);
        w2 = 1.0; w2 *= (t - (t1 - h)) / (t1 - (t1 - h));
    }
    for (int q = 0; q < n_rows; q++) {
        const long long i = rows[q];
        for (int k = 0; k < D; k++) {
            double v;
            if (has_older) {
                v = w2 * r[i * D + k];
                v += w1 * r_old[i * D + k];
                v += w0 * r_older[i * D + k];
            } else {
                v = w1 * r_old[i * D + k] + w2 * r[i * D + k];
            }
            out[q * D + k] = v;
        }
    }
}

/* vloop to t_until (ctl[24], at most ctl[27] accepted steps); or, with ctl[28] = n_samples > 0, to each
 * sample time (ctl[29] + j) ctl[30] (j < n_samples) in turn, writing the dense output of the rows p[12]
 * (int64, ip[4] of them) there into p[13] (n_samples, n_rows, D); ctl[31] != 0: the last sample ends a
 * window, t is set to it (as simulate does).  cnt[6]: accepted steps, cnt[7]: samples written. */
int vsbdf2_advance(double *const *p, const int *ip, double *ctl, long long *cnt)
{
    cnt[6] = 0;
    cnt[7] = 0;
    const int ns = (int)ctl[28];
    if (ns <= 0) return vloop(p, ip, ctl, cnt, ctl[24], ctl[25], ctl[26], (int)ctl[27]);
    const int D = ip[1], n_rows = ip[4];
    const long long *rows = (const long long *)p[12];
    for (int j = 0; j < ns; j++) {
        double ts = (ctl[29] + j) * ctl[30];
        int code = vloop(p, ip, ctl, cnt, ts, ctl[25], ctl[26], 2147483647);
        if (code) return code;
        if (ctl[31] != 0.0 && j == ns - 1) ctl[0] = ts;
        vdense(p[0], p[1], p[2], (int)cnt[5], D, ctl[0], ctl[1], ctl[2], ts, rows, n_rows, p[13] + (long)j * n_rows * D);
        cnt[7] = j + 1;
    }
    return 0;
}

/* ---- fixed-step sampling: simulate's per-sample loop of SBDF2 steps, compiled ----
 * n_samples times: per_sample steps of sbdf2_step (the very same step, so the trajectory is the
 * one of the step called from Python, to the bit), then the rows of r into out (as np.take).
 * p: r, r_old, d, d_old, lam, lam_old, u_old (state, in place), w, chol, neg_diag_w, off_w, c_w,
 * rows (int64), out (n_samples, n_rows, D), r_new, lam_new, u, d_new, work (scratch).
 * ip: N, D, has_wall, max_iter, n_rows, n_samples, per_sample.
 * par: two_dt, flow_coef, neg_half_fk, wall_A, wall_l, b2, lim.
 * cnt (out): 0 samples written, 1 steps taken, 2 Newton iterations, 3 steps into the sample that failed.
 * Returns 0, or sbdf2_step's failure code (state: the last good step). */
int sbdf2_run(double *const *p, const int *ip, const double *par, long long *cnt)
{
    const int N = ip[0], D = ip[1], ND = ip[0] * ip[1], n_rows = ip[4], ns = ip[5], per = ip[6];
    double *r = p[0], *r_old = p[1], *d = p[2], *d_old = p[3], *lam = p[4], *lam_old = p[5], *u_old = p[6];
    const long long *rows = (const long long *)p[12];
    double *out = p[13], *r_new = p[14], *lam_new = p[15], *u = p[16], *d_new = p[17];
    cnt[0] = cnt[1] = cnt[2] = cnt[3] = 0;
    for (int s = 0; s < ns; s++) {
        for (int q = 0; q < per; q++) {
            int it = 0;
            int code = sbdf2_step(N, D, r, r_old, d, d_old, lam, lam_old, u_old, p[7], p[8], par[0], par[1], par[2],
                                  ip[2], par[3], par[4], p[9], p[10], p[11], par[5], par[6], ip[3], p[18],
                                  r_new, lam_new, u, d_new, &it);
            if (code) {
                cnt[3] = q;
                return code;
            }
            cnt[1] += 1;
            cnt[2] += it;
            memcpy(r_old, r, sizeof(double) * ND);
            memcpy(r, r_new, sizeof(double) * ND);
            memcpy(d_old, d, sizeof(double) * ND);
            memcpy(d, d_new, sizeof(double) * ND);
            memcpy(lam_old, lam, sizeof(double) * N);
            memcpy(lam, lam_new, sizeof(double) * N);
            memcpy(u_old, u, sizeof(double) * ND);
        }
        for (int q = 0; q < n_rows; q++)
            memcpy(out + ((long)s * n_rows + q) * D, r + rows[q] * D, sizeof(double) * D);
        cnt[0] = s + 1;
    }
    return 0;
}

/* ---- RK4 (wavefamily.chain.integrators.RK4, the paper's explicit step), compiled ------------
 *
 * rk4_velocity is ChainModel.velocity (fast path: bending, motor, optional wall, optional flow;
 * Baumgarte-stabilised tensions from the symmetric positive definite tridiagonal system, solved
 * by LAPACK dptsv's algorithm: L D L^T without pivoting) in the numpy path's order of operations.
 * It shares nothing with the SBDF2 step above (no banded solve, no projection): the RK4 run
 * stays an independent reference for the implicit steps.  Work: d, dU (N, D); dd, rhs, dg, e (N).
 * 0, 1 (the tension system is not positive definite or a multiplier is not finite) or 2 (a bead
 * reached the wall singularity); on 1 or 2 the numpy path redoes the step and raises. */
static int rk4_velocity(int N, int D, const double *r, const double *k0, const double *k1, const double *k2,
                        const double *inv_w, double nhf, int has_wall, double wall_A, double wall_l, double v_s,
                        double kappa, double b2, double *d, double *dU, double *dd, double *rhs, double *dg,
                        double *e, double *U)
{
    int i, k;
    /* F = -K r (Bending.matvec's five shifted products, in its order), then the motor
     * (Motor.add_force: -f_k/2 (r_{j+1} - r_{j-1}), r_0 = 0, the last bead one-sided) */
    for (i = 0; i < N; i++) {
        for (k = 0; k < D; k++) {
            double y = k0[i] * r[i * D + k];
            if (i + 1 < N) y += k1[i] * r[(i + 1) * D + k];
            if (i >= 1) y += k1[i - 1] * r[(i - 1) * D + k];
            if (i + 2 < N) y += k2[i] * r[(i + 2) * D + k];
            if (i >= 2) y += k2[i - 2] * r[(i - 2) * D + k];
            double f = -y;
            double m;
            if (i == 0) m = N > 1 ? r[D + k] : 0.0;
            else if (i == N - 1) m = r[i * D + k] - r[(i - 1) * D + k];
            else m = r[(i + 1) * D + k] - r[(i - 1) * D + k];
            f += nhf * m;
            U[i * D + k] = f;
        }
    }
    if (has_wall) {
        for (i = 0; i < N; i++) {
            double y = r[i * D] / wall_l;
            if (y <= -1.0) return 2;
            double in = y < 0.0 ? y : 0.0;
            U[i * D] += wall_A * (in * in) / ((in + 1.0) * (in + 1.0));
        }
    }
    for (i = 0; i < N; i++) {
        for (k = 0; k < D; k++) U[i * D + k] *= inv_w[i];
        U[i * D + D - 1] += v_s;
    }
    /* links, their velocity differences, the tension system's bands and right-hand side */
    for (i = 0; i < N; i++) {
        double s = 0.0, q = 0.0;
        for (k = 0; k < D; k++) {
            double dv = i == 0 ? r[k] : r[i * D + k] - r[(i - 1) * D + k];
            double du = i == 0 ? U[k] : U[i * D + k] - U[(i - 1) * D + k];
            d[i * D + k] = dv;
            dU[i * D + k] = du;
            s += dv * dv;
            q += dv * du;
        }
        dd[i] = s;
        rhs[i] = q + 0.5 * kappa * (s - b2);
    }
    for (i = 0; i < N; i++) {
        dg[i] = dd[i] * inv_w[i];
        if (i >= 1) dg[i] += dd[i] * inv_w[i - 1];
        if (i + 1 < N) {
            double s = 0.0;
            for (k = 0; k < D; k++) s += d[i * D + k] * d[(i + 1) * D + k];
            e[i] = -(s * inv_w[i]);
        }
    }
    /* dptsv: dpttrf (L D L^T) then dptts2 */
    for (i = 0; i < N - 1; i++) {
        if (!(dg[i] > 0.0)) return 1;
        double ei = e[i];
        e[i] = ei / dg[i];
        dg[i + 1] -= e[i] * ei;
    }
    if (!(dg[N - 1] > 0.0)) return 1;
    for (i = 1; i < N; i++) rhs[i] -= rhs[i - 1] * e[i - 1];
    rhs[N - 1] /= dg[N - 1];
    for (i = N - 2; i >= 0; i--) rhs[i] = rhs[i] / dg[i] - rhs[i + 1] * e[i];
    for (i = 0; i < N; i++)
        if (!isfinite(rhs[i])) return 1;
    /* U -= W^-1 lam_i d_i; U_i += W_i^-1 lam_{i+1} d_{i+1} */
    for (i = 0; i < N; i++) {
        for (k = 0; k < D; k++) {
            U[i * D + k] -= (rhs[i] * d[i * D + k]) * inv_w[i];
            if (i + 1 < N) U[i * D + k] += (rhs[i + 1] * d[(i + 1) * D + k]) * inv_w[i];
        }
    }
    return 0;
}

/* simulate's per-sample loop for RK4 (RK4.run_samples): ns times `per` classical RK4 steps
 * (RK4.step's arithmetic: k1 = v(r), k2 = v(r + dt/2 k1), k3 = v(r + dt/2 k2), k4 = v(r + dt k3),
 * r += dt/6 (k1 + 2 (k2 + k3) + k4)), then the rows `rows` of r into out[s].
 * p: r (N, D; in/out), k0, k1, k2 (the bending bands), inv_w, rows (int64), out, work (7 N D + 4 N).
 * ip: N, D, has_wall, n_rows, ns, per.  par: dt, -f_k/2, wall A, wall l, v_s, kappa, b^2.
 * cnt (out): samples written, steps taken, steps into the sample that failed.  Returns 0, or the
 * failing velocity's code (r is then the last good state). */
int rk4_run(double *const *p, const int *ip, const double *par, long long *cnt)
{
    const int N = ip[0], D = ip[1], ND = ip[0] * ip[1], has_wall = ip[2], n_rows = ip[3], ns = ip[4], per = ip[5];
    double *r = p[0];
    const double *k0 = p[1], *kb1 = p[2], *kb2 = p[3], *inv_w = p[4];
    const long long *rows = (const long long *)p[5];
    double *out = p[6], *w = p[7];
    double *K1 = w, *K2 = w + ND, *K3 = w + 2 * ND, *K4 = w + 3 * ND, *rt = w + 4 * ND, *d = w + 5 * ND,
           *dU = w + 6 * ND, *dd = w + 7 * ND, *rhs = dd + N, *dg = rhs + N, *e = dg + N;
    const double dt = par[0], half = 0.5 * par[0], sixth = par[0] / 6.0;
    int i;
#define VEL(x, out_) rk4_velocity(N, D, x, k0, kb1, kb2, inv_w, par[1], has_wall, par[2], par[3], par[4], par[5], \
                                  par[6], d, dU, dd, rhs, dg, e, out_)
    cnt[0] = cnt[1] = cnt[2] = 0;
    for (int s = 0; s < ns; s++) {
        for (int q = 0; q < per; q++) {
            int code = VEL(r, K1);
            if (!code) {
                for (i = 0; i < ND; i++) rt[i] = r[i] + half * K1[i];
                code = VEL(rt, K2);
            }
            if (!code) {
                for (i = 0; i < ND; i++) rt[i] = r[i] + half * K2[i];
                code = VEL(rt, K3);
            }
            if (!code) {
                for (i = 0; i < ND; i++) rt[i] = r[i] + dt * K3[i];
                code = VEL(rt, K4);
            }
            if (code) {
                cnt[2] = q;
                return code;
            }
            for (i = 0; i < ND; i++) r[i] = r[i] + sixth * (K1[i] + 2.0 * (K2[i] + K3[i]) + K4[i]);
            cnt[1] += 1;
        }
        for (int q = 0; q < n_rows; q++)
            memcpy(out + ((long)s * n_rows + q) * D, r + rows[q] * D, sizeof(double) * D);
        cnt[0] = s + 1;
    }
#undef VEL
    return 0;
}

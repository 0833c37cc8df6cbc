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
    int i, k, it;

    /* lam_hat = 2 lam - lam_old, e_hat = 2 d - d_old, u = motor (+ wall) force */
    for (i = 0; i < N; i++) {
        lam_hat[i] = lam[i] + lam[i] - lam_old[i];
        for (k = 0; k < D; k++) {
            e[i * D + k] = d[i * D + k] + d[i * D + k] - d_old[i * D + k];
            u[i * D + k] = d[i * D + k] * neg_half_fk;
        }
    }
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
    for (i = 0; i < N; i++) {
        for (k = 0; k < D; k++) {
            E0[i * D + k] = e[i * D + k] * neg_diag_w[i];
            E1[i * D + k] = i + 1 < N ? e[(i + 1) * D + k] * off_w[i] : 0.0;
            E2[i * D + k] = i >= 1 ? e[(i - 1) * D + k] * off_w[i - 1] : 0.0;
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
                s *= c_w[i];
                r_new[i * D + k] = rs[i * D + k] + s;
            }
        }
    }
    return 1;
}

/*
 * The dense linear algebra the native FMU needs, for the small matrices of the truck model
 * (up to 21 x 21): LU solve and inverse, the matrix exponential, and the largest real part of
 * the eigenvalues. Row-major storage throughout; n is the order.
 */
#ifndef NATIVE_LINALG_H
#define NATIVE_LINALG_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* LU factorisation with partial pivoting, in place. Returns 0, or -1 for a singular matrix. */
static int lu_factor(int n, double *a, int *pivot)
{
    for (int k = 0; k < n; k++) {
        int best = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > fabs(a[best * n + k])) best = i;
        pivot[k] = best;
        if (a[best * n + k] == 0.0) return -1;
        if (best != k)
            for (int j = 0; j < n; j++) {
                double t = a[k * n + j];
                a[k * n + j] = a[best * n + j];
                a[best * n + j] = t;
            }
        for (int i = k + 1; i < n; i++) {
            double factor = a[i * n + k] /= a[k * n + k];
            for (int j = k + 1; j < n; j++) a[i * n + j] -= factor * a[k * n + j];
        }
    }
    return 0;
}

/* Solve (LU) X = B for m right-hand sides stored row-major as n x m, in place in b. */
static void lu_solve(int n, const double *lu, const int *pivot, double *b, int m)
{
    for (int k = 0; k < n; k++)
        if (pivot[k] != k)
            for (int j = 0; j < m; j++) {
                double t = b[k * m + j];
                b[k * m + j] = b[pivot[k] * m + j];
                b[pivot[k] * m + j] = t;
            }
    for (int i = 0; i < n; i++)
        for (int k = 0; k < i; k++)
            for (int j = 0; j < m; j++) b[i * m + j] -= lu[i * n + k] * b[k * m + j];
    for (int i = n - 1; i >= 0; i--) {
        for (int k = i + 1; k < n; k++)
            for (int j = 0; j < m; j++) b[i * m + j] -= lu[i * n + k] * b[k * m + j];
        for (int j = 0; j < m; j++) b[i * m + j] /= lu[i * n + i];
    }
}

/* x = A^-1 b for an n x m right-hand side b (A is not changed). Returns 0 or -1 (singular). */
static int solve(int n, const double *a, double *b, int m)
{
    double *lu = malloc(sizeof(double) * n * n);
    int *pivot = malloc(sizeof(int) * n);
    int status = -1;
    if (lu != NULL && pivot != NULL) {
        memcpy(lu, a, sizeof(double) * n * n);
        status = lu_factor(n, lu, pivot);
        if (status == 0) lu_solve(n, lu, pivot, b, m);
    }
    free(lu);
    free(pivot);
    return status;
}

static void matmul(int n, int k, int m, const double *a, const double *b, double *out)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < m; j++) {
            double sum = 0.0;
            for (int l = 0; l < k; l++) sum += a[i * k + l] * b[l * m + j];
            out[i * m + j] = sum;
        }
}

static int expm_balanced(int n, const double *a, double *out);

/* Diagonal similarity D^-1 A D with powers of 2 (exact), equalising row and column norms
 * (Parlett and Reinsch): the model mixes metres, radians and newtons, and its raw norm would
 * cost the exponential needless squarings, each losing accuracy. */
static void balance(int n, double *a, double *scale)
{
    for (int i = 0; i < n; i++) scale[i] = 1.0;
    for (int done = 0; !done;) {
        done = 1;
        for (int i = 0; i < n; i++) {
            double row = 0.0, column = 0.0;
            for (int j = 0; j < n; j++)
                if (j != i) {
                    column += fabs(a[j * n + i]);
                    row += fabs(a[i * n + j]);
                }
            if (column == 0.0 || row == 0.0) continue;
            double g = row / 2.0, f = 1.0, sum = column + row;
            while (column < g) {
                f *= 2.0;
                column *= 4.0;
            }
            g = row * 2.0;
            while (column > g) {
                f /= 2.0;
                column /= 4.0;
            }
            if ((column + row) / f < 0.95 * sum) {
                done = 0;
                scale[i] *= f;
                for (int j = 0; j < n; j++) a[i * n + j] /= f;
                for (int j = 0; j < n; j++) a[j * n + i] *= f;
            }
        }
    }
}

/* exp(A) by balancing, then scaling and squaring with the [13/13] Pade approximant
 * (Higham 2005), then undoing the balancing. */
static int expm(int n, const double *input, double *out)
{
    double *a = malloc(sizeof(double) * n * n), *scale = malloc(sizeof(double) * n);
    if (a == NULL || scale == NULL) {
        free(a);
        free(scale);
        return -1;
    }
    memcpy(a, input, sizeof(double) * n * n);
    balance(n, a, scale);
    int status = expm_balanced(n, a, out);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) out[i * n + j] *= scale[i] / scale[j];
    free(a);
    free(scale);
    return status;
}

static int expm_balanced(int n, const double *a, double *out)
{
    static const double b[] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
        1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
        33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0};
    const double theta13 = 5.371920351148152;
    size_t size = sizeof(double) * n * n;
    double *work = calloc(8, size);
    if (work == NULL) return -1;
    double *s_a = work, *a2 = work + n * n, *a4 = a2 + n * n, *a6 = a4 + n * n;
    double *u = a6 + n * n, *v = u + n * n, *tmp = v + n * n, *p = tmp + n * n;
    double norm = 0.0;
    for (int j = 0; j < n; j++) {
        double column = 0.0;
        for (int i = 0; i < n; i++) column += fabs(a[i * n + j]);
        if (column > norm) norm = column;
    }
    int squarings = norm > theta13 ? (int)ceil(log2(norm / theta13)) : 0;
    double scale = ldexp(1.0, -squarings);
    for (int i = 0; i < n * n; i++) s_a[i] = a[i] * scale;
    matmul(n, n, n, s_a, s_a, a2);
    matmul(n, n, n, a2, a2, a4);
    matmul(n, n, n, a4, a2, a6);
    /* U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I] */
    for (int i = 0; i < n * n; i++) tmp[i] = b[13] * a6[i] + b[11] * a4[i] + b[9] * a2[i];
    matmul(n, n, n, a6, tmp, p);
    for (int i = 0; i < n * n; i++) p[i] += b[7] * a6[i] + b[5] * a4[i] + b[3] * a2[i];
    for (int i = 0; i < n; i++) p[i * n + i] += b[1];
    matmul(n, n, n, s_a, p, u);
    /* V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I */
    for (int i = 0; i < n * n; i++) tmp[i] = b[12] * a6[i] + b[10] * a4[i] + b[8] * a2[i];
    matmul(n, n, n, a6, tmp, v);
    for (int i = 0; i < n * n; i++) v[i] += b[6] * a6[i] + b[4] * a4[i] + b[2] * a2[i];
    for (int i = 0; i < n; i++) v[i * n + i] += b[0];
    /* (V - U) X = (V + U) */
    for (int i = 0; i < n * n; i++) {
        tmp[i] = v[i] - u[i];
        out[i] = v[i] + u[i];
    }
    int status = solve(n, tmp, out, n);
    for (int k = 0; status == 0 && k < squarings; k++) {
        matmul(n, n, n, out, out, tmp);
        memcpy(out, tmp, size);
    }
    free(work);
    return status;
}

/* The largest real part of the eigenvalues of A: Hessenberg reduction by stabilised elementary
 * transformations, then the shifted QR iteration (as EISPACK's elmhes and hqr). Returns NAN if
 * the iteration does not converge. */
static double max_real_eigenvalue(int n, const double *input)
{
    double *a = malloc(sizeof(double) * n * n);
    if (a == NULL) return NAN;
    memcpy(a, input, sizeof(double) * n * n);
#define A(i, j) a[(i) * n + (j)]
    for (int m = 1; m < n - 1; m++) {
        double x = 0.0;
        int i = m;
        for (int j = m; j < n; j++)
            if (fabs(A(j, m - 1)) > fabs(x)) {
                x = A(j, m - 1);
                i = j;
            }
        if (i != m) {
            for (int j = m - 1; j < n; j++) {
                double t = A(i, j);
                A(i, j) = A(m, j);
                A(m, j) = t;
            }
            for (int j = 0; j < n; j++) {
                double t = A(j, i);
                A(j, i) = A(j, m);
                A(j, m) = t;
            }
        }
        if (x != 0.0)
            for (i = m + 1; i < n; i++) {
                double y = A(i, m - 1);
                if (y != 0.0) {
                    y /= x;
                    A(i, m - 1) = y;
                    for (int j = m; j < n; j++) A(i, j) -= y * A(m, j);
                    for (int j = 0; j < n; j++) A(j, m) += y * A(j, i);
                }
            }
    }
    for (int i = 2; i < n; i++)
        for (int j = 0; j < i - 1; j++) A(i, j) = 0.0;
    double best = -INFINITY, anorm = 0.0, p = 0.0, q = 0.0, r = 0.0, s, t = 0.0, w, x, y, z;
    for (int i = 0; i < n; i++)
        for (int j = (i > 0 ? i - 1 : 0); j < n; j++) anorm += fabs(A(i, j));
    int nn = n - 1;
    while (nn >= 0) {
        int its = 0, l;
        do {
            for (l = nn; l >= 1; l--) {
                s = fabs(A(l - 1, l - 1)) + fabs(A(l, l));
                if (s == 0.0) s = anorm;
                if (fabs(A(l, l - 1)) + s == s) {
                    A(l, l - 1) = 0.0;
                    break;
                }
            }
            x = A(nn, nn);
            if (l == nn) {
                best = fmax(best, x + t);
                nn--;
            } else {
                y = A(nn - 1, nn - 1);
                w = A(nn, nn - 1) * A(nn - 1, nn);
                if (l == nn - 1) {
                    p = 0.5 * (y - x);
                    q = p * p + w;
                    z = sqrt(fabs(q));
                    x += t;
                    if (q >= 0.0) {
                        z = p + (p >= 0.0 ? fabs(z) : -fabs(z));
                        best = fmax(best, x + z);
                        if (z != 0.0) best = fmax(best, x - w / z);
                    } else {
                        best = fmax(best, x + p);
                    }
                    nn -= 2;
                } else {
                    if (its == 60) {
                        free(a);
                        return NAN;
                    }
                    if (its == 10 || its == 20) {
                        t += x;
                        for (int i = 0; i <= nn; i++) A(i, i) -= x;
                        s = fabs(A(nn, nn - 1)) + fabs(A(nn - 1, nn - 2));
                        y = x = 0.75 * s;
                        w = -0.4375 * s * s;
                    }
                    ++its;
                    int m;
                    for (m = nn - 2; m >= l; m--) {
                        z = A(m, m);
                        r = x - z;
                        s = y - z;
                        p = (r * s - w) / A(m + 1, m) + A(m, m + 1);
                        q = A(m + 1, m + 1) - z - r - s;
                        r = A(m + 2, m + 1);
                        s = fabs(p) + fabs(q) + fabs(r);
                        p /= s;
                        q /= s;
                        r /= s;
                        if (m == l) break;
                        double u = fabs(A(m, m - 1)) * (fabs(q) + fabs(r));
                        double v = fabs(p) * (fabs(A(m - 1, m - 1)) + fabs(z) + fabs(A(m + 1, m + 1)));
                        if (u + v == v) break;
                    }
                    for (int i = m + 2; i <= nn; i++) {
                        A(i, i - 2) = 0.0;
                        if (i != m + 2) A(i, i - 3) = 0.0;
                    }
                    for (int k = m; k <= nn - 1; k++) {
                        if (k != m) {
                            p = A(k, k - 1);
                            q = A(k + 1, k - 1);
                            r = 0.0;
                            if (k != nn - 1) r = A(k + 2, k - 1);
                            if ((x = fabs(p) + fabs(q) + fabs(r)) != 0.0) {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        double root = sqrt(p * p + q * q + r * r);
                        if ((s = (p >= 0.0 ? root : -root)) != 0.0) {
                            if (k == m) {
                                if (l != m) A(k, k - 1) = -A(k, k - 1);
                            } else {
                                A(k, k - 1) = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            z = r / s;
                            q /= p;
                            r /= p;
                            for (int j = k; j <= nn; j++) {
                                p = A(k, j) + q * A(k + 1, j);
                                if (k != nn - 1) {
                                    p += r * A(k + 2, j);
                                    A(k + 2, j) -= p * z;
                                }
                                A(k + 1, j) -= p * y;
                                A(k, j) -= p * x;
                            }
                            int mmin = nn < k + 3 ? nn : k + 3;
                            for (int i = l; i <= mmin; i++) {
                                p = x * A(i, k) + y * A(i, k + 1);
                                if (k != nn - 1) {
                                    p += z * A(i, k + 2);
                                    A(i, k + 2) -= p * r;
                                }
                                A(i, k + 1) -= p * q;
                                A(i, k) -= p;
                            }
                        }
                    }
                }
            }
        } while (l < nn - 1);
    }
#undef A
    free(a);
    return best;
}

#endif

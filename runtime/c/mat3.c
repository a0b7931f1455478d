/* Small vectors and 3x3 matrices (row-major): norms, products, determinant and solves.  Each sum is
 * formed term by term in index order, so a caller gets the same bits as the loop it replaces. */
#include "nav.h"

const nav_dims NAV_PLANAR = NAV_DIMS(3, 2, 3);

void nav_solve3(const double *W, const double *b, double *x)
{
    double d = nav_det3(W);
    x[0] = (b[0] * (W[4] * W[8] - W[5] * W[7]) - W[1] * (b[1] * W[8] - W[5] * b[2])
            + W[2] * (b[1] * W[7] - W[4] * b[2])) / d;
    x[1] = (W[0] * (b[1] * W[8] - W[5] * b[2]) - b[0] * (W[3] * W[8] - W[5] * W[6])
            + W[2] * (W[3] * b[2] - b[1] * W[6])) / d;
    x[2] = (W[0] * (W[4] * b[2] - b[1] * W[7]) - W[1] * (W[3] * b[2] - b[1] * W[6])
            + b[0] * (W[3] * W[7] - W[4] * W[6])) / d;
}

void nav_solve_spd3(const double *A, const double *b, double *x)
{
    double l00 = sqrt(A[0]), l10 = A[3] / l00, l20 = A[6] / l00;
    double l11 = sqrt(A[4] - l10 * l10), l21 = (A[7] - l20 * l10) / l11;
    double l22 = sqrt(A[8] - l20 * l20 - l21 * l21);
    double y0 = b[0] / l00, y1 = (b[1] - l10 * y0) / l11, y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    x[2] = y2 / l22;
    x[1] = (y1 - l21 * x[2]) / l11;
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00;
}

/* Column j of A dotted with column k. */
static double column_dot(const double *A, int j, int k)
{
    return A[j] * A[k] + A[3 + j] * A[3 + k] + A[6 + j] * A[6 + k];
}

void nav_mat3_singular_squares(double *A, double *sq)
{
    for (int sweep = 0; sweep < NAV_JACOBI_SWEEPS; ++sweep) {
        int rotated = 0;
        for (int j = 0; j < 2; ++j) for (int k = j + 1; k < 3; ++k) {
            double a = column_dot(A, j, j), b = column_dot(A, k, k), g = column_dot(A, j, k);
            if (!(fabs(g) > 0x1p-53 * sqrt(a) * sqrt(b))) continue;   /* orthogonal to rounding (or NaN) */
            double zeta = (b - a) / (2 * g);
            double t = fabs(zeta) > 1e150 ? 0.5 / zeta : copysign(1.0, zeta) / (fabs(zeta) + sqrt(1 + zeta * zeta));
            double c = 1 / sqrt(1 + t * t), s = c * t;
            for (int i = 0; i < 3; ++i) {
                double x = A[3 * i + j], y = A[3 * i + k];
                A[3 * i + j] = c * x - s * y;
                A[3 * i + k] = s * x + c * y;
            }
            rotated = 1;
        }
        if (!rotated) break;
    }
    for (int j = 0; j < 3; ++j) sq[j] = column_dot(A, j, j);
    for (int j = 0; j < 2; ++j) for (int k = j + 1; k < 3; ++k)
        if (sq[k] < sq[j]) {
            double t = sq[j];
            sq[j] = sq[k], sq[k] = t;
        }
}

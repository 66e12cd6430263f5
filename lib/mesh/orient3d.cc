#include "mesh/orient3d.h"

#include <cmath>

// Built with -ffp-contract=off (lib/CMakeLists.txt): the error-free transformations below
// and the filter's error bound assume every product and sum is rounded on its own.

namespace myomesh {

namespace {

constexpr double kEpsilon = 0x1p-53;               ///< half an ulp of 1 (Shewchuk's epsilon)
constexpr double kSplitter = 0x1p27 + 1.0;         ///< splits a double into two 26-bit halves
constexpr double kErrBoundA = (7.0 + 56.0 * kEpsilon) * kEpsilon; ///< Shewchuk's o3derrboundA

// Error-free transformations: the rounded result and its exact error.
inline void twoSum(double a, double b, double& x, double& y)
{
    x = a + b;
    const double bv = x - a, av = x - bv;
    y = (a - av) + (b - bv);
}

inline void fastTwoSum(double a, double b, double& x, double& y) // needs |a| >= |b|
{
    x = a + b;
    y = b - (x - a);
}

inline void split(double a, double& hi, double& lo)
{
    const double c = kSplitter * a, big = c - a;
    hi = c - big;
    lo = a - hi;
}

inline void twoProduct(double a, double b, double& x, double& y)
{
    x = a * b;
    double ahi, alo, bhi, blo;
    split(a, ahi, alo);
    split(b, bhi, blo);
    y = alo * blo - (((x - ahi * bhi) - alo * bhi) - ahi * blo);
}

/// A nonoverlapping expansion of at most N components: in increasing magnitude, zeros
/// removed; its value is their exact sum, its sign that of the last component. Sized by
/// type so that the common case (exact differences, short expansions) stays small.
template <int N>
struct Expansion {
    double c[N];
    int n = 0;

    int sign() const { return n == 0 ? 0 : (c[n - 1] > 0) - (c[n - 1] < 0); }
};

/// h += b in place (Shewchuk's grow_expansion_zeroelim: component i is read before any
/// write at i or beyond, so the output may overwrite the input).
template <int N>
void grow(Expansion<N>& h, double b)
{
    double q = b;
    int out = 0;
    for (int i = 0; i < h.n; ++i) {
        double sum, err;
        twoSum(q, h.c[i], sum, err);
        q = sum;
        if (err != 0) h.c[out++] = err;
    }
    if (q != 0) h.c[out++] = q;
    h.n = out;
}

/// h += f, one component of f at a time (Shewchuk's expansion_sum_zeroelim1). The caller
/// sizes h for both.
template <int N, int M>
void addTo(Expansion<N>& h, const Expansion<M>& f)
{
    for (int j = 0; j < f.n; ++j) grow(h, f.c[j]);
}

/// e * b (Shewchuk's scale_expansion_zeroelim).
template <int N>
Expansion<2 * N> scale(const Expansion<N>& e, double b)
{
    Expansion<2 * N> h;
    if (e.n == 0 || b == 0) return h;
    double q, err;
    twoProduct(e.c[0], b, q, err);
    if (err != 0) h.c[h.n++] = err;
    for (int i = 1; i < e.n; ++i) {
        double p1, p0, sum;
        twoProduct(e.c[i], b, p1, p0);
        twoSum(q, p0, sum, err);
        if (err != 0) h.c[h.n++] = err;
        fastTwoSum(p1, sum, q, err);
        if (err != 0) h.c[h.n++] = err;
    }
    if (q != 0) h.c[h.n++] = q;
    return h;
}

/// e * f (f of at most 2 components).
template <int N>
Expansion<4 * N> multiply(const Expansion<N>& e, const Expansion<2>& f)
{
    Expansion<4 * N> h;
    for (int j = 0; j < f.n; ++j) addTo(h, scale(e, f.c[j]));
    return h;
}

/// a - b exactly: at most 2 components.
Expansion<2> difference(double a, double b)
{
    double x, y;
    twoSum(a, -b, x, y);
    Expansion<2> e;
    if (y != 0) e.c[e.n++] = y;
    if (x != 0) e.c[e.n++] = x;
    return e;
}

/// u * v - w * x for differences: at most 16 components.
Expansion<16> crossTerm(const Expansion<2>& u, const Expansion<2>& v, const Expansion<2>& w, const Expansion<2>& x)
{
    Expansion<16> h;
    addTo(h, multiply(u, v));
    Expansion<8> wx = multiply(w, x);
    for (int i = 0; i < wx.n; ++i) wx.c[i] = -wx.c[i];
    addTo(h, wx);
    return h;
}

/// Exact sign of det[a-d; b-d; c-d] from the exact differences: each minor times a
/// difference has at most 64 components, the sum 192.
int exactDeterminant(const double* a, const double* b, const double* c, const double* d)
{
    Expansion<2> ad[3], bd[3], cd[3];
    for (int k = 0; k < 3; ++k) {
        ad[k] = difference(a[k], d[k]);
        bd[k] = difference(b[k], d[k]);
        cd[k] = difference(c[k], d[k]);
    }
    Expansion<192> det;
    addTo(det, multiply(crossTerm(bd[0], cd[1], cd[0], bd[1]), ad[2]));
    addTo(det, multiply(crossTerm(cd[0], ad[1], ad[0], cd[1]), bd[2]));
    addTo(det, multiply(crossTerm(ad[0], bd[1], bd[0], ad[1]), cd[2]));
    return det.sign();
}

} // namespace

int exactOrient3d(const double* a, const double* b, const double* c, const double* d)
{
    // Shewchuk's floating-point filter: the rounded determinant when its error bound proves
    // the sign, which is nearly always.
    const double adx = a[0] - d[0], bdx = b[0] - d[0], cdx = c[0] - d[0];
    const double ady = a[1] - d[1], bdy = b[1] - d[1], cdy = c[1] - d[1];
    const double adz = a[2] - d[2], bdz = b[2] - d[2], cdz = c[2] - d[2];
    const double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
    const double cdxady = cdx * ady, adxcdy = adx * cdy;
    const double adxbdy = adx * bdy, bdxady = bdx * ady;
    const double det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
    const double permanent = (std::fabs(bdxcdy) + std::fabs(cdxbdy)) * std::fabs(adz) +
        (std::fabs(cdxady) + std::fabs(adxcdy)) * std::fabs(bdz) + (std::fabs(adxbdy) + std::fabs(bdxady)) * std::fabs(cdz);
    const double bound = kErrBoundA * permanent;
    if (det > bound) return 1;
    if (-det > bound) return -1;
    return exactDeterminant(a, b, c, d);
}

} // namespace myomesh

// myomesh's exact orient3d (mesh/orient3d.h) against TetGen's (Shewchuk's adaptive one):
// the same sign on random, exactly coplanar and nearly coplanar points, including points
// whose differences are not exact in double. The surface mesh library used TetGen's; the
// sign being exact, any difference would be a bug in one of the two.
#include "mesh/orient3d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

// TetGen's predicates (tetgen.h, REAL = double), declared here so that the test needs only
// the library myomesh_tetmesh links, not TetGen's include folder.
void exactinit(int, int, int, double, double, double);
double orient3d(double* pa, double* pb, double* pc, double* pd);

namespace myomesh {
namespace {

int tetgenSign(double a[3], double b[3], double c[3], double d[3])
{
    static const bool init = [] {
        exactinit(0, 0, 1, 1.0, 1.0, 1.0); // as lib/mesh used it: adaptive filter only
        return true;
    }();
    (void)init;
    const double v = orient3d(a, b, c, d);
    return (v > 0) - (v < 0);
}

struct Counts {
    int positive = 0, negative = 0, zero = 0;
};

/// Compares the two on \p trials point sets made by \p make; returns the signs seen.
template <class Make>
Counts compare(int trials, Make make)
{
    Counts counts;
    for (int i = 0; i < trials; ++i) {
        double p[4][3];
        make(p);
        const int ours = exactOrient3d(p[0], p[1], p[2], p[3]);
        const int theirs = tetgenSign(p[0], p[1], p[2], p[3]);
        if (ours != theirs) {
            ADD_FAILURE() << "trial " << i << ": " << ours << " vs TetGen " << theirs;
            break;
        }
        (ours > 0 ? counts.positive : ours < 0 ? counts.negative : counts.zero)++;
    }
    return counts;
}

TEST(ExactOrient3d, AgreesWithTetgen)
{
    std::mt19937_64 rng(29);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::uniform_int_distribution<int> small(-4, 4), exponent(-30, 30), ulps(-3, 3);

    // Random points: the filter decides.
    Counts c = compare(20000, [&](double p[4][3]) {
        for (int i = 0; i < 4; ++i)
            for (int k = 0; k < 3; ++k) p[i][k] = 1000 * unit(rng);
    });
    EXPECT_GT(c.positive, 0);
    EXPECT_GT(c.negative, 0);

    // Small grid points: many exact zeros, exact differences.
    c = compare(20000, [&](double p[4][3]) {
        for (int i = 0; i < 4; ++i)
            for (int k = 0; k < 3; ++k) p[i][k] = 0.5 * small(rng);
    });
    EXPECT_GT(c.zero, 200);

    // Points on the plane z = x + y (exact sums) at scales far apart, so that differences
    // are inexact, then moved by a few ulps.
    c = compare(20000, [&](double p[4][3]) {
        for (int i = 0; i < 4; ++i) {
            const double s = std::ldexp(1.0, exponent(rng));
            const double x = std::ldexp(std::round(unit(rng) * 1048576), -20) * s;
            const double y = std::ldexp(std::round(unit(rng) * 1048576), -20) * s;
            p[i][0] = x;
            p[i][1] = y;
            p[i][2] = x + y;
            if (i == 3 && rng() % 2)
                for (int n = ulps(rng); n != 0; n += n > 0 ? -1 : 1)
                    p[i][2] = std::nextafter(p[i][2], n > 0 ? INFINITY : -INFINITY);
        }
    });
    EXPECT_GT(c.zero, 1000);
    EXPECT_GT(c.positive + c.negative, 1000);

    // Nearly coplanar: the fourth point an affine combination of the first three, rounded.
    c = compare(50000, [&](double p[4][3]) {
        const double offset = std::ldexp(1.0, exponent(rng) / 3) * 100;
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) p[i][k] = offset + unit(rng);
        const double s = unit(rng), t = unit(rng);
        for (int k = 0; k < 3; ++k) p[3][k] = p[0][k] + s * (p[1][k] - p[0][k]) + t * (p[2][k] - p[0][k]);
    });
    EXPECT_GT(c.positive, 0);
    EXPECT_GT(c.negative, 0);

    // The lifted 2D tests of triangle_intersection.cc: rows (a-c, 0), (b-c, 0), (0, 0, 1).
    c = compare(20000, [&](double p[4][3]) {
        const double s = std::ldexp(1.0, exponent(rng));
        double u[3], v[3];
        for (int i = 0; i < 3; ++i) {
            u[i] = s * std::ldexp(std::round(unit(rng) * 64), -3);
            v[i] = s * std::ldexp(std::round(unit(rng) * 64), -3) + (i == 2 ? 1e-3 * unit(rng) : 0);
        }
        const double rows[4][3] = {{u[0], v[0], 0}, {u[1], v[1], 0}, {u[2], v[2], 1}, {u[2], v[2], 0}};
        for (int i = 0; i < 4; ++i)
            for (int k = 0; k < 3; ++k) p[i][k] = rows[i][k];
    });
    EXPECT_GT(c.zero, 0);
}

} // namespace
} // namespace myomesh

// Isovalues of blobby sheets and lines: the paper's eqs. 4-5 against the lattice sums.
#include "core/error.h"
#include "model/isovalue.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace myomesh;

TEST(Isovalue, PaperTTubuleValue)
{
    IsovalueParams p; // sheet, r0 = d = 3.5, h = 7.0, B = -0.5
    const Isovalue iso = computeIsovalue(p);
    EXPECT_NEAR(iso.closedForm, 1.402, 5e-4);
    EXPECT_NEAR(iso.lattice, 1.402, 5e-4);
    // At d = r0 the sum differs from the integral only by Poisson aliasing terms,
    // 4 exp(-pi^2 r0^2 / (-B d^2)) = 4 exp(-2 pi^2) = 1.1e-8 relative.
    EXPECT_NEAR(iso.lattice, iso.closedForm, 2e-8 * iso.closedForm);
    EXPECT_NEAR(iso.latticeMax - iso.latticeMin, 0.0, 5e-8 * iso.closedForm);
}

TEST(Isovalue, PaperJsrValueIsEq5NotThePrinted0582)
{
    IsovalueParams p;
    p.shape = BlobShape::Line;
    p.offset = 8.4;
    const Isovalue line = computeIsovalue(p);
    EXPECT_NEAR(line.closedForm, 0.232, 5e-4);
    EXPECT_NEAR(line.lattice, line.closedForm, 2e-8 * line.closedForm);
    p.shape = BlobShape::Sheet; // what the paper printed
    EXPECT_NEAR(computeIsovalue(p).closedForm, 0.582, 5e-4);
}

TEST(Isovalue, CoarseSpacingDriftsFromTheClosedForm)
{
    IsovalueParams p;
    for (double factor : {2.0, 3.0}) {
        p.spacing = factor * p.radius;
        const Isovalue iso = computeIsovalue(p);
        const double drift = std::fabs(iso.lattice - iso.closedForm) / iso.closedForm;
        if (factor == 2.0) {
            EXPECT_GT(drift, 0.005);
            EXPECT_LT(drift, 0.05);
        } else {
            EXPECT_GT(drift, 0.1);
        }
        EXPECT_LT(iso.latticeMin, iso.latticeMax);
    }
}

TEST(Isovalue, BadParameters)
{
    IsovalueParams p;
    p.blobbyness = 0.5;
    EXPECT_THROW(computeIsovalue(p), Error);
    p = IsovalueParams();
    p.radius = 0;
    EXPECT_THROW(computeIsovalue(p), Error);
    p = IsovalueParams();
    p.spacing = -1;
    EXPECT_THROW(computeIsovalue(p), Error);
    p = IsovalueParams();
    p.offset = NAN;
    EXPECT_THROW(computeIsovalue(p), Error);
}

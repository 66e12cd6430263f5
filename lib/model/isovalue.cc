#include "model/isovalue.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

namespace myomesh {

namespace {

/// Lattice sum at the point offset (u, v) within the cell, at distance h from the layer.
double latticeSum(const IsovalueParams& p, double u, double v)
{
    const double r2 = p.radius * p.radius;
    // Terms beyond |x - x_i|^2 > r0^2 (1 + 40 / -B) are below e^-40 of the peak: negligible.
    const double reach = std::sqrt(r2 * (1.0 + 40.0 / -p.blobbyness));
    const int n = int(std::ceil(reach / p.spacing)) + 1;
    double sum = 0.0;
    for (int i = -n; i <= n; ++i) {
        const double dx = i * p.spacing - u;
        if (p.shape == BlobShape::Line) {
            sum += std::exp(p.blobbyness * ((dx * dx + p.offset * p.offset) / r2 - 1.0));
            continue;
        }
        for (int j = -n; j <= n; ++j) {
            const double dy = j * p.spacing - v;
            sum += std::exp(p.blobbyness * ((dx * dx + dy * dy + p.offset * p.offset) / r2 - 1.0));
        }
    }
    return sum;
}

} // namespace

Isovalue computeIsovalue(const IsovalueParams& p)
{
    if (!(p.radius > 0.0) || !std::isfinite(p.radius)) throw Error("--radius", "must be > 0");
    if (!(p.spacing > 0.0) || !std::isfinite(p.spacing)) throw Error("--spacing", "must be > 0");
    if (!(p.offset >= 0.0) || !std::isfinite(p.offset)) throw Error("--offset", "must be >= 0");
    if (!(p.blobbyness < 0.0) || !std::isfinite(p.blobbyness)) throw Error("--blobbyness", "must be < 0");
    const double r2 = p.radius * p.radius, B = p.blobbyness, d2 = p.spacing * p.spacing;
    const double decay = std::exp(B * (p.offset * p.offset - r2) / r2);
    Isovalue iso;
    iso.closedForm = p.shape == BlobShape::Sheet ? -(M_PI * r2 / (B * d2)) * decay : decay * std::sqrt(M_PI * r2 / (-B * d2));
    iso.lattice = latticeSum(p, 0.0, 0.0);
    iso.latticeMin = iso.latticeMax = iso.lattice;
    const int steps = 16;
    for (int a = 0; a <= steps; ++a)
        for (int b = 0; b <= (p.shape == BlobShape::Sheet ? steps : 0); ++b) {
            const double value = latticeSum(p, 0.5 * p.spacing * a / steps, 0.5 * p.spacing * b / steps);
            iso.latticeMin = std::min(iso.latticeMin, value);
            iso.latticeMax = std::max(iso.latticeMax, value);
        }
    return iso;
}

} // namespace myomesh

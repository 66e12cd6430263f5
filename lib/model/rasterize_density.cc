#include "model/rasterize_density.h"

#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"

#include "core/leaf_list.h"

#include <openvdb/tools/Interpolation.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <optional>

namespace myomesh {

using openvdb::Coord;
using openvdb::Vec3d;

double blobCutoffRadii(const IsovalueParams& p, double tolerance)
{
    const double B = p.blobbyness, hr = p.offset / p.radius;
    if (p.shape == BlobShape::Sheet) return std::sqrt(hr * hr + std::log(tolerance) / B);
    // Line: erfc(x) = tolerance with x = sqrt(-B (rc^2 - h^2)) / r; erfc is decreasing.
    double lo = 0.0, hi = 10.0;
    for (int i = 0; i < 100; ++i) {
        const double mid = 0.5 * (lo + hi);
        (std::erfc(mid) > tolerance ? lo : hi) = mid;
    }
    const double x = 0.5 * (lo + hi);
    return std::sqrt(hr * hr + x * x / -B);
}

namespace {

/// A leaf's origin packed into 63 bits (21 bits an axis, offset to be non-negative), so
/// sorting by key orders leaves by (x, y, z) origin.
constexpr std::int64_t kAxisOffset = std::int64_t(1) << 20;

std::uint64_t leafKey(const Coord& origin)
{
    auto axis = [](int v) { return std::uint64_t((v >> 3) + kAxisOffset) & 0x1FFFFF; };
    return (axis(origin.x()) << 42) | (axis(origin.y()) << 21) | axis(origin.z());
}

Coord leafOrigin(std::uint64_t key)
{
    auto axis = [](std::uint64_t bits) { return int((std::int64_t(bits & 0x1FFFFF) - kAxisOffset) * 8); };
    return Coord(axis(key >> 42), axis(key >> 21), axis(key));
}

struct SphereBox {
    Coord lo, hi; ///< index box of voxels within the cutoff
};

} // namespace

openvdb::FloatGrid::Ptr rasterizeDensity(const PseudoMolecule& molecule, const DensityOptions& options,
                                         DensityReport* report, const std::string& subject)
{
    const auto& spheres = molecule.spheres;
    if (spheres.empty()) throw Error(subject, "no spheres: the density would be empty");
    double minRadius = std::numeric_limits<double>::infinity();
    for (const Sphere& s : spheres) minRadius = std::min(minRadius, s.radiusNm);
    IsovalueParams params = molecule.isovalueParams.value_or(IsovalueParams{});
    if (!molecule.isovalueParams) {
        // Unknown packing: a sheet at two radii, the boundary packing's default.
        params.radius = minRadius;
        params.spacing = minRadius;
        params.offset = 2.0 * minRadius;
    }
    params.blobbyness = molecule.isovalueParams ? params.blobbyness : options.blobbyness;
    const double B = params.blobbyness;
    if (!(B < 0.0) || !std::isfinite(B)) throw Error("--blobbyness", "must be < 0");
    if (!(options.tolerance > 0.0 && options.tolerance < 1.0)) throw Error("--tolerance", "must be in (0, 1)");
    const double voxel = options.voxelSizeNm > 0.0 ? options.voxelSizeNm : minRadius;
    if (!std::isfinite(voxel) || voxel <= 0.0) throw Error("--voxel-size", "must be > 0");
    const double cutoffRadii = options.cutoffRadii > 0.0 ? options.cutoffRadii : blobCutoffRadii(params, options.tolerance);

    // Index boxes of the spheres' cutoff balls (voxel centres at i * voxel).
    const std::size_t n = spheres.size();
    std::vector<SphereBox> boxes(n);
    // Leaf keys hold 21 bits an axis: keep every cutoff box well inside that range.
    const double limit = double(kAxisOffset) * 8.0 - 16.0;
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3d c = spheres[i].centerNm / voxel;
        const double rc = cutoffRadii * spheres[i].radiusNm / voxel;
        if (!(std::abs(c.x()) + rc < limit && std::abs(c.y()) + rc < limit && std::abs(c.z()) + rc < limit))
            throw Error(subject, "sphere " + std::to_string(i + 1) + " lies too far from the origin, or is too big, for this voxel size");
    }
    // Spheres binned by the leaf of their centre voxel, in (leaf, index) order.
    std::vector<std::pair<std::uint64_t, std::uint32_t>> byCentre(n);
    double maxReach = 0.0;
    for (std::size_t i = 0; i < n; ++i) maxReach = std::max(maxReach, cutoffRadii * spheres[i].radiusNm / voxel);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Vec3d c = spheres[i].centerNm / voxel;
            const double rc = cutoffRadii * spheres[i].radiusNm / voxel;
            Coord lo, hi, centre;
            for (int a = 0; a < 3; ++a) {
                lo[a] = int(std::ceil(c[a] - rc));
                hi[a] = int(std::floor(c[a] + rc));
                centre[a] = int(std::lround(c[a]));
            }
            boxes[i] = {lo, hi};
            byCentre[i] = {leafKey(centre & ~7), std::uint32_t(i)};
        }
    });
    tbb::parallel_sort(byCentre.begin(), byCentre.end());
    std::vector<std::uint64_t> binKeys;
    std::vector<std::size_t> binStarts;
    for (std::size_t k = 0; k < n; ++k)
        if (k == 0 || byCentre[k].first != byCentre[k - 1].first) {
            binKeys.push_back(byCentre[k].first);
            binStarts.push_back(k);
        }
    binStarts.push_back(n);
    // A sphere reaches at most `reach` leaves away from its centre's leaf.
    const int reach = int(std::ceil((maxReach + 1.0) / 8.0));
    std::vector<Coord> neighbourSteps;
    for (int dx = -reach; dx <= reach; ++dx)
        for (int dy = -reach; dy <= reach; ++dy)
            for (int dz = -reach; dz <= reach; ++dz) neighbourSteps.push_back(Coord(8 * dx, 8 * dy, 8 * dz));
    // The leaves any bin can reach.
    std::vector<std::uint64_t> leafKeys;
    leafKeys.reserve(binKeys.size() * neighbourSteps.size());
    for (std::uint64_t key : binKeys) {
        const Coord origin = leafOrigin(key);
        for (const Coord& step : neighbourSteps) leafKeys.push_back(leafKey(origin + step));
    }
    tbb::parallel_sort(leafKeys.begin(), leafKeys.end());
    leafKeys.erase(std::unique(leafKeys.begin(), leafKeys.end()), leafKeys.end());

    using LeafT = openvdb::FloatTree::LeafNodeType;
    const std::size_t leafTotal = leafKeys.size();
    std::vector<std::unique_ptr<LeafT>> leaves(leafTotal);
    std::vector<std::uint64_t> visits(leafTotal, 0);
    // Each leaf sums the spheres of its neighbour bins in a fixed order (bin by bin, then by
    // index), so the result does not depend on the thread count.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leafTotal), [&](const tbb::blocked_range<std::size_t>& r) {
        double sum[LeafT::SIZE];
        bool touched[LeafT::SIZE];
        std::vector<std::uint32_t> nearby;
        for (std::size_t li = r.begin(); li != r.end(); ++li) {
            const Coord origin = leafOrigin(leafKeys[li]);
            nearby.clear();
            for (const Coord& step : neighbourSteps) {
                const std::uint64_t key = leafKey(origin - step);
                const auto it = std::lower_bound(binKeys.begin(), binKeys.end(), key);
                if (it == binKeys.end() || *it != key) continue;
                const std::size_t b = std::size_t(it - binKeys.begin());
                for (std::size_t k = binStarts[b]; k < binStarts[b + 1]; ++k) nearby.push_back(byCentre[k].second);
            }
            std::fill(sum, sum + LeafT::SIZE, 0.0);
            std::fill(touched, touched + LeafT::SIZE, false);
            std::uint64_t count = 0;
            for (const std::uint32_t i : nearby) {
                const Sphere& sphere = spheres[i];
                const Vec3d c = sphere.centerNm / voxel;
                const double inv = voxel * voxel / (sphere.radiusNm * sphere.radiusNm);
                const double rc2 = cutoffRadii * cutoffRadii / inv;
                const Coord lo = openvdb::Coord::maxComponent(boxes[i].lo, origin);
                const Coord hi = openvdb::Coord::minComponent(boxes[i].hi, origin.offsetBy(7));
                if (lo.x() > hi.x() || lo.y() > hi.y() || lo.z() > hi.z()) continue;
                // The blob is separable: exp(B (d^2/r^2 - 1)) = e^-B * ex(x) * ey(y) * ez(z).
                double ex[8], ey[8], ez[8], dx2[8], dy2[8], dz2[8];
                // Along an axis, exp(k (x - c)^2) at consecutive x is a geometric recurrence:
                // three exponentials instead of one per voxel.
                auto table = [&](int from, int to, double centre, double* e, double* d2) {
                    const double k = B * inv, t0 = from - centre;
                    double value = std::exp(k * t0 * t0), ratio = std::exp(k * (2.0 * t0 + 1.0));
                    const double step = std::exp(2.0 * k);
                    for (int x = from; x <= to; ++x) {
                        const double t = x - centre;
                        d2[x - from] = t * t;
                        e[x - from] = value;
                        value *= ratio;
                        ratio *= step;
                    }
                };
                table(lo.x(), hi.x(), c.x(), ex, dx2);
                table(lo.y(), hi.y(), c.y(), ey, dy2);
                table(lo.z(), hi.z(), c.z(), ez, dz2);
                const double peak = std::exp(-B);
                for (int x = lo.x(); x <= hi.x(); ++x) {
                    const double fx = peak * ex[x - lo.x()];
                    for (int y = lo.y(); y <= hi.y(); ++y) {
                        const double dxy2 = dx2[x - lo.x()] + dy2[y - lo.y()];
                        if (dxy2 > rc2) continue;
                        const double fxy = fx * ey[y - lo.y()];
                        const openvdb::Index row = LeafT::coordToOffset(Coord(x, y, lo.z()));
                        for (int z = lo.z(); z <= hi.z(); ++z) {
                            if (dxy2 + dz2[z - lo.z()] > rc2) continue;
                            const openvdb::Index offset = row + openvdb::Index(z - lo.z());
                            sum[offset] += fxy * ez[z - lo.z()];
                            touched[offset] = true;
                            ++count;
                        }
                    }
                }
            }
            if (count == 0) continue;
            auto leaf = std::make_unique<LeafT>(origin, 0.0f, false);
            for (openvdb::Index offset = 0; offset < LeafT::SIZE; ++offset)
                if (touched[offset]) leaf->setValueOn(offset, float(sum[offset]));
            leaves[li] = std::move(leaf);
            visits[li] = count;
        }
    });

    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setName("density");
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(voxel));
    std::uint64_t totalVisits = 0;
    for (std::size_t li = 0; li < leafTotal; ++li) {
        totalVisits += visits[li];
        if (leaves[li]) grid->tree().addLeaf(leaves[li].release());
    }
    if (grid->tree().activeVoxelCount() == 0) throw Error(subject, "the density has no voxel inside any blob's cutoff");
    grid->insertMeta("units", openvdb::StringMetadata("nm"));
    grid->insertMeta("blobbyness", openvdb::DoubleMetadata(B));
    grid->insertMeta("cutoff_radii", openvdb::DoubleMetadata(cutoffRadii));
    grid->insertMeta("spheres", openvdb::Int64Metadata(std::int64_t(n)));
    DensityReport rep;
    rep.cutoffRadii = cutoffRadii;
    rep.activeVoxels = grid->tree().activeVoxelCount();
    rep.sphereVoxelVisits = totalVisits;
    if (molecule.isovalueParams) {
        const Isovalue iso = computeIsovalue(params);
        rep.isovalue = iso.lattice;
        rep.isovalueClosedForm = iso.closedForm;
        grid->insertMeta("isovalue", openvdb::DoubleMetadata(iso.lattice));
        grid->insertMeta("isovalue_closed_form", openvdb::DoubleMetadata(iso.closedForm));
        grid->insertMeta("shape", openvdb::StringMetadata(params.shape == BlobShape::Sheet ? "sheet" : "line"));
        grid->insertMeta("offset_nm", openvdb::DoubleMetadata(params.offset));
        grid->insertMeta("spacing_nm", openvdb::DoubleMetadata(params.spacing));
        grid->insertMeta("radius_nm", openvdb::DoubleMetadata(params.radius));
    }
    if (report) *report = rep;
    return grid;
}

double boundaryIsovalue(const openvdb::FloatGrid& density, const openvdb::BoolGrid& mask, const std::string& subject)
{
    // Average in distance, not in density: near a layer F(d) = K exp(B d^2 / r^2), and log F
    // is concave in d, so the mean of log F over faces scattered about the boundary (a staircase)
    // would put the surface outside it. Without the packing's parameters, the geometric mean.
    std::optional<IsovalueParams> params;
    if (auto radius = density.getMetadata<openvdb::DoubleMetadata>("radius_nm")) {
        IsovalueParams p;
        p.radius = radius->value();
        p.spacing = density.metaValue<double>("spacing_nm");
        p.blobbyness = density.metaValue<double>("blobbyness");
        p.shape = density.metaValue<std::string>("shape") == "line" ? BlobShape::Line : BlobShape::Sheet;
        p.offset = 0.0;
        params = p;
    }
    const double logK = params ? std::log(computeIsovalue(*params).closedForm) : 0.0;
    auto toDistance = [&](double value) {
        if (!params) return std::log(value);
        return params->radius * std::sqrt(std::max(0.0, (std::log(value) - logK) / params->blobbyness));
    };
    auto fromDistance = [&](double d) {
        if (!params) return std::exp(d);
        return std::exp(logK + params->blobbyness * d * d / (params->radius * params->radius));
    };
    // Faces on the volume's own boundary (an object cut by the field of view) have no
    // packing beyond them: leave them out.
    const bool hasFileBox = bool(mask.getMetadata<openvdb::Vec3IMetadata>(meta::kFileMin));
    const openvdb::CoordBBox volumeBox = hasFileBox ? volumeIndexBox(mask) : openvdb::CoordBBox();
    const auto leaves = constLeaves(mask.tree());
    std::vector<double> logSum(leaves.size(), 0.0);
    std::vector<std::uint64_t> faces(leaves.size(), 0), empty(leaves.size(), 0);
    static const Coord kSteps[6] = {Coord(1, 0, 0), Coord(-1, 0, 0), Coord(0, 1, 0), Coord(0, -1, 0), Coord(0, 0, 1), Coord(0, 0, -1)};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto maskAcc = mask.getConstAccessor();
        auto densityAcc = density.getConstAccessor();
        openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler(
            densityAcc, density.transform());
        for (std::size_t i = r.begin(); i != r.end(); ++i)
            for (auto it = leaves[i]->cbeginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                for (const Coord& step : kSteps) {
                    if (maskAcc.isValueOn(c + step)) continue;
                    if (!volumeBox.empty() && !volumeBox.isInside(c + step)) continue;
                    const Vec3d midpoint = mask.indexToWorld(c.asVec3d() + 0.5 * step.asVec3d());
                    const double value = sampler.wsSample(midpoint);
                    if (value > 0.0) {
                        logSum[i] += toDistance(value);
                        ++faces[i];
                    } else {
                        ++empty[i];
                    }
                }
            }
    });
    double total = 0.0;
    std::uint64_t count = 0, zero = 0;
    for (std::size_t i = 0; i < leaves.size(); ++i) {
        total += logSum[i];
        count += faces[i];
        zero += empty[i];
    }
    if (count == 0) throw Error(subject, "the density is zero on the whole boundary of the mask: they do not overlap");
    // Parts thinner than the packing depth hold no spheres, so some faces see no density;
    // most of them seeing none means the mask is not the one the spheres came from.
    if (zero > count)
        throw Error(subject, std::to_string(zero) + " of " + std::to_string(zero + count) +
                                 " boundary faces of the mask lie outside the density: is it the mask the spheres were packed in?");
    if (zero > count / 100)
        note(subject + ": " + std::to_string(zero) + " of " + std::to_string(zero + count) +
             " boundary faces lie outside the density (parts thinner than the packing depth) and are left out of the fit");
    return fromDistance(total / double(count));
}

} // namespace myomesh

#include "segment/seeds.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/release_freed_memory.h"
#include "core/provenance.h"
#include "core/volume.h"
#include "segment/segment_common.h"

#include <nlohmann/json.hpp>
#include <openvdb/tools/Count.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <sstream>
#include <unordered_map>

namespace myomesh {

using namespace segment_detail;
using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::Vec3s;

// --- files -------------------------------------------------------------------------------

namespace {

std::string trim(const std::string& s)
{
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return "";
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
}

std::string lower(std::string s)
{
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::vector<std::string> splitCsv(const std::string& line)
{
    std::vector<std::string> fields;
    std::string field;
    std::istringstream in(line);
    while (std::getline(in, field, ',')) fields.push_back(trim(field));
    if (!line.empty() && line.back() == ',') fields.push_back("");
    return fields;
}

bool parseNumber(const std::string& s, double& value)
{
    if (s.empty()) return false;
    char* end = nullptr;
    errno = 0;
    value = std::strtod(s.c_str(), &end);
    return end == s.c_str() + s.size() && errno != ERANGE && std::isfinite(value);
}

bool parseIndex(const std::string& s, double& value)
{
    if (!parseNumber(s, value)) return false;
    return value == std::round(value) && std::abs(value) < 1e9;
}

std::vector<Seed> readSeedsCsv(const std::string& path, const openvdb::math::Transform* xform)
{
    std::ifstream in(path);
    if (!in) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    std::vector<Seed> seeds;
    std::string line;
    int lineNo = 0;
    bool haveHeader = false, indices = false;
    while (std::getline(in, line)) {
        ++lineNo;
        const std::string t = trim(line);
        if (t.empty() || t[0] == '#') continue;
        const std::vector<std::string> f = splitCsv(t);
        const std::string where = "line " + std::to_string(lineNo) + ": ";
        if (!haveHeader) {
            std::vector<std::string> h;
            for (const auto& s : f) h.push_back(lower(s));
            if (h == std::vector<std::string>{"x_nm", "y_nm", "z_nm", "class"}) indices = false;
            else if (h == std::vector<std::string>{"i", "j", "k", "class"}) indices = true;
            else
                throw Error(path, where + "expected the header x_nm,y_nm,z_nm,class (or i,j,k,class), found '" + t + "'");
            if (indices && !xform)
                throw Error(path, where + "seeds given as voxel indices need the volume's voxel size (no volume given)");
            haveHeader = true;
            continue;
        }
        if (f.size() != 3 && f.size() != 4)
            throw Error(path, where + "expected 4 fields (" + std::string(indices ? "i,j,k" : "x_nm,y_nm,z_nm") +
                                  ",class), found " + std::to_string(f.size()));
        double v[3];
        for (int a = 0; a < 3; ++a) {
            const bool ok = indices ? parseIndex(f[a], v[a]) : parseNumber(f[a], v[a]);
            if (!ok)
                throw Error(path, where + "field " + std::to_string(a + 1) + " ('" + f[a] + "') is not " +
                                      (indices ? "an integer voxel index" : "a finite number"));
        }
        Seed s;
        s.positionNm = indices ? xform->indexToWorld(Vec3d(v[0], v[1], v[2])) : Vec3d(v[0], v[1], v[2]);
        if (f.size() == 4) s.className = f[3];
        seeds.push_back(std::move(s));
    }
    if (in.bad()) throw Error(path, "read error: " + systemErrorMessage(errno));
    if (!haveHeader) throw Error(path, "line " + std::to_string(lineNo + 1) + ": no header line x_nm,y_nm,z_nm,class (empty file)");
    return seeds;
}

std::vector<Seed> readSeedsJson(const std::string& path, const openvdb::math::Transform* xform)
{
    std::ifstream in(path);
    if (!in) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        throw Error(path, std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object() || !j.contains("seeds") || !j["seeds"].is_array())
        throw Error(path, "expected an object with a \"seeds\" array");
    std::vector<Seed> seeds;
    int n = 0;
    for (const auto& item : j["seeds"]) {
        ++n;
        const std::string where = "seed " + std::to_string(n) + ": ";
        if (!item.is_object()) throw Error(path, where + "expected an object");
        Seed s;
        if (item.contains("index")) {
            const auto& idx = item["index"];
            if (!idx.is_array() || idx.size() != 3 || !idx[0].is_number_integer() || !idx[1].is_number_integer() ||
                !idx[2].is_number_integer())
                throw Error(path, where + "\"index\" must be an array of 3 integers");
            if (!xform) throw Error(path, where + "seeds given as voxel indices need the volume's voxel size (no volume given)");
            s.positionNm = xform->indexToWorld(Vec3d(idx[0].get<double>(), idx[1].get<double>(), idx[2].get<double>()));
        } else {
            const char* keys[3] = {"x_nm", "y_nm", "z_nm"};
            for (int a = 0; a < 3; ++a) {
                if (!item.contains(keys[a]) || !item[keys[a]].is_number())
                    throw Error(path, where + "\"" + keys[a] + "\" missing or not a number (or give \"index\": [i, j, k])");
                const double v = item[keys[a]].get<double>();
                if (!std::isfinite(v)) throw Error(path, where + "\"" + keys[a] + "\" is not finite");
                s.positionNm[a] = v;
            }
        }
        if (item.contains("class")) {
            if (!item["class"].is_string()) throw Error(path, where + "\"class\" must be a string");
            s.className = item["class"].get<std::string>();
        }
        seeds.push_back(std::move(s));
    }
    return seeds;
}

} // namespace

std::vector<Seed> readSeeds(const std::string& path, const openvdb::math::Transform* indexToWorld)
{
    const bool json = path.size() >= 5 && lower(path.substr(path.size() - 5)) == ".json";
    return json ? readSeedsJson(path, indexToWorld) : readSeedsCsv(path, indexToWorld);
}

void writeSeeds(const std::string& path, const std::vector<Seed>& seeds)
{
    for (const Seed& s : seeds)
        if (s.className.find_first_of(",\n\r") != std::string::npos)
            throw Error(path, "class name '" + s.className + "' contains a comma or a line break");
    std::ostringstream out;
    std::string summary = processProvenance().summary();
    std::replace(summary.begin(), summary.end(), '\n', ' ');
    out << "# " << summary << "\n";
    out << "x_nm,y_nm,z_nm,class\n";
    char buffer[128];
    for (const Seed& s : seeds) {
        std::snprintf(buffer, sizeof buffer, "%.17g,%.17g,%.17g,", s.positionNm.x(), s.positionNm.y(), s.positionNm.z());
        out << buffer << s.className << "\n";
    }
    writeFileAtomically(path, out.str());
}

Coord seedVoxel(const openvdb::GridBase& grid, const Seed& seed)
{
    return Coord::round(grid.transform().worldToIndex(seed.positionNm));
}

// --- automatic seeds ---------------------------------------------------------------------

namespace {

/// Gradient of the active values: central differences per nm times the smallest voxel size
/// (one-sided next to inactive voxels, 0 when both neighbours are inactive).
template <typename GridT>
openvdb::Vec3SGrid::Ptr gradientField(const GridT& image)
{
    auto field = openvdb::Vec3SGrid::create(Vec3s(0.0f));
    field->setTransform(image.transform().copy());
    field->tree().topologyUnion(image.tree());
    field->tree().voxelizeActiveTiles(true);
    const Vec3d h = voxelSizeNm(image);
    const double hmin = std::min({h.x(), h.y(), h.z()});
    const auto leaves = mutableLeaves(field->tree());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = image.getConstAccessor();
        for (std::size_t l = r.begin(); l != r.end(); ++l)
            for (auto it = leaves[l]->beginValueOn(); it; ++it) {
                const Vec3s g(gradientAt(acc, it.getCoord(), h, hmin));
                it.setValue(g);
            }
    });
    return field;
}

template <typename TreeT>
double maxLength(const TreeT& tree)
{
    const auto leaves = constLeaves(tree);
    std::vector<double> m(leaves.size(), 0.0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t l = r.begin(); l != r.end(); ++l)
            for (auto it = leaves[l]->cbeginValueOn(); it; ++it) m[l] = std::max(m[l], double(it->length()));
    });
    double result = 0.0;
    for (double v : m) result = std::max(result, v);
    return result;
}

struct Critical {
    Coord c;
    bool source, sink;
};

/// Union-find with path halving; the root is the smallest index (deterministic).
struct DisjointSets {
    std::vector<std::size_t> parent;
    explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), std::size_t(0)); }
    std::size_t find(std::size_t x)
    {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    }
    void unite(std::size_t a, std::size_t b)
    {
        a = find(a), b = find(b);
        if (a == b) return;
        if (b < a) std::swap(a, b);
        parent[b] = a;
    }
};

/// One representative per 26-connected cluster of \p voxels (sorted by key): the voxel
/// nearest the cluster's centroid in nm, ties to the smallest key.
std::vector<Coord> clusterRepresentatives(const std::vector<std::pair<std::uint64_t, Coord>>& voxels, const LinearKey& key,
                                          const Vec3d& h)
{
    std::unordered_map<std::uint64_t, std::size_t> index;
    index.reserve(voxels.size() * 2);
    for (std::size_t n = 0; n < voxels.size(); ++n) index.emplace(voxels[n].first, n);
    DisjointSets sets(voxels.size());
    for (std::size_t n = 0; n < voxels.size(); ++n)
        for (const Coord& d : allNeighbours()) {
            const auto found = index.find(key(voxels[n].second + d));
            if (found != index.end()) sets.unite(n, found->second);
        }
    std::unordered_map<std::size_t, std::vector<std::size_t>> members;
    std::vector<std::size_t> roots;
    for (std::size_t n = 0; n < voxels.size(); ++n) {
        const std::size_t r = sets.find(n);
        auto& m = members[r];
        if (m.empty()) roots.push_back(r);
        m.push_back(n);
    }
    std::vector<Coord> result;
    result.reserve(roots.size());
    for (std::size_t r : roots) {
        const auto& m = members[r];
        Vec3d centroid(0.0);
        for (std::size_t n : m) centroid += voxels[n].second.asVec3d();
        centroid /= double(m.size());
        std::size_t best = m.front();
        double bestD = std::numeric_limits<double>::infinity();
        for (std::size_t n : m) { // members are in key order, so '<' keeps the smallest key on ties
            const Vec3d d = (voxels[n].second.asVec3d() - centroid) * h;
            const double dd = d.lengthSqr();
            if (dd < bestD) bestD = dd, best = n;
        }
        result.push_back(voxels[best].second);
    }
    return result;
}

} // namespace

template <typename GridT>
std::vector<Seed> detectSeeds(const GridT& image, const DetectSeedsOptions& options)
{
    if (options.iterations < 0) throw Error("--iterations", "must be >= 0");
    if (!(options.kappa >= 0.0)) throw Error("--kappa", "must be >= 0");
    if (!(options.rate > 0.0 && options.rate <= 1.0 / 6.0)) throw Error("--rate", "must be in (0, 1/6]");
    if (image.tree().activeVoxelCount() == 0) throw Error("(input)", "the volume has no active voxels");

    // v0 = -grad I / max |grad I|.
    openvdb::Vec3SGrid::Ptr v0 = gradientField(image);
    const double gmax = maxLength(v0->tree());
    const float scale = gmax > 0.0 ? float(-1.0 / gmax) : 0.0f;
    for (auto leaf = v0->tree().beginLeaf(); leaf; ++leaf)
        for (auto it = leaf->beginValueOn(); it; ++it) it.setValue(*it * scale);

    // The weights depend on v0 only and are symmetric (w between x and x + e is the same seen
    // from either side): compute them once, the one towards +x, +y, +z at each voxel.
    openvdb::Vec3SGrid::Ptr weights = v0->deepCopy();
    {
        const auto wLeaves = mutableLeaves(weights->tree());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, wLeaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
            auto v0Acc = v0->getConstAccessor();
            for (std::size_t l = r.begin(); l != r.end(); ++l)
                for (auto it = wLeaves[l]->beginValueOn(); it; ++it) {
                    const Coord c = it.getCoord();
                    const Vec3s a0 = v0Acc.getValue(c);
                    Vec3s w(0.0f);
                    for (int axis = 0; axis < 3; ++axis) {
                        Coord n = c;
                        n[axis] += 1;
                        Vec3s b0;
                        if (!v0Acc.probeValue(n, b0)) continue;
                        const float denom = a0.length() * b0.length();
                        const double cosine = denom > 0.0f ? double(a0.dot(b0)) / double(denom) : 1.0;
                        w[axis] = float(options.rate * std::exp(options.kappa * (cosine - 1.0)));
                    }
                    it.setValue(w);
                }
        });
    }

    // Diffusion: explicit steps in place, one layer of leaves (one leaf origin x) at a time.
    // A layer's new values wait aside until the next layer, which reads the old ones across
    // their common face, is computed: two layers of scratch instead of a second grid (on a
    // cell-wide stack 12 bytes a voxel less), and every voxel gets the value it got from two
    // grids. v starts as v0 itself.
    openvdb::Vec3SGrid::Ptr v = v0;
    using VecLeaf = openvdb::Vec3SGrid::TreeType::LeafNodeType;
    std::vector<VecLeaf*> layered = mutableLeaves(v->tree());
    std::stable_sort(layered.begin(), layered.end(),
                     [](const VecLeaf* a, const VecLeaf* b) { return a->origin().x() < b->origin().x(); });
    std::vector<std::size_t> layerStart;
    for (std::size_t l = 0; l < layered.size(); ++l)
        if (l == 0 || layered[l]->origin().x() != layered[l - 1]->origin().x()) layerStart.push_back(l);
    layerStart.push_back(layered.size());
    std::size_t widest = 0;
    for (std::size_t s = 0; s + 1 < layerStart.size(); ++s) widest = std::max(widest, layerStart[s + 1] - layerStart[s]);
    using LeafValues = std::array<Vec3s, VecLeaf::SIZE>;
    std::vector<LeafValues> computed(widest), waiting(widest);
    auto diffuseLayer = [&](std::size_t begin, std::size_t end, std::vector<LeafValues>& out) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end), [&](const tbb::blocked_range<std::size_t>& r) {
            auto vAcc = v->getConstAccessor();
            auto wAcc = weights->getConstAccessor();
            for (std::size_t l = r.begin(); l != r.end(); ++l) {
                // The two grids share one topology: neighbours inside the leaf are read from
                // its buffers, only those across a leaf face through the accessors.
                const VecLeaf* vLeaf = layered[l];
                const auto* wLeaf = wAcc.probeConstLeaf(vLeaf->origin());
                if (!wLeaf) throw Error("(seeds)", "internal: the diffusion grids differ in topology");
                const Vec3s* vb = vLeaf->buffer().data();
                const Vec3s* wb = wLeaf->buffer().data();
                const auto& active = vLeaf->getValueMask();
                Vec3s* result = out[l - begin].data();
                std::copy(vb, vb + VecLeaf::SIZE, result);
                for (auto it = vLeaf->cbeginValueOn(); it; ++it) {
                    const openvdb::Index n = it.pos();
                    const Vec3s a = vb[n], wPlus = wb[n];
                    Vec3s sum(0.0f);
                    for (int axis = 0; axis < 3; ++axis) {
                        const openvdb::Index shift = openvdb::Index(6 - 3 * axis), stride = openvdb::Index(1) << shift;
                        const openvdb::Index local = (n >> shift) & 7u;
                        Vec3s b;
                        if (local < 7u) {
                            if (active.isOn(n + stride)) sum += wPlus[axis] * (vb[n + stride] - a);
                        } else {
                            Coord p = it.getCoord();
                            p[axis] += 1;
                            if (vAcc.probeValue(p, b)) sum += wPlus[axis] * (b - a);
                        }
                        if (local > 0u) {
                            if (active.isOn(n - stride)) sum += wb[n - stride][axis] * (vb[n - stride] - a);
                        } else {
                            Coord m = it.getCoord();
                            m[axis] -= 1;
                            if (vAcc.probeValue(m, b)) sum += wAcc.getValue(m)[axis] * (b - a);
                        }
                    }
                    result[n] = a + sum;
                }
            }
        });
    };
    auto store = [&](std::size_t begin, std::size_t end, const std::vector<LeafValues>& values) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t l = r.begin(); l != r.end(); ++l)
                std::copy(values[l - begin].begin(), values[l - begin].end(), layered[l]->buffer().data());
        });
    };
    for (int iteration = 0; iteration < options.iterations; ++iteration) {
        std::size_t waitingLayer = layerStart.size(); // none
        for (std::size_t s = 0; s + 1 < layerStart.size(); ++s) {
            diffuseLayer(layerStart[s], layerStart[s + 1], computed);
            if (waitingLayer < layerStart.size()) store(layerStart[waitingLayer], layerStart[waitingLayer + 1], waiting);
            std::swap(computed, waiting);
            waitingLayer = s;
        }
        if (waitingLayer < layerStart.size()) store(layerStart[waitingLayer], layerStart[waitingLayer + 1], waiting);
    }
    weights.reset();
    v0.reset();
    std::vector<LeafValues>().swap(computed);
    std::vector<LeafValues>().swap(waiting);

    // Critical points: sources (maxima of I) and sinks (minima), tested in nm.
    const Vec3d h = voxelSizeNm(image);
    const bool wantSources = options.extrema != SeedExtrema::Minima, wantSinks = options.extrema != SeedExtrema::Maxima;
    const auto leaves = constLeaves(v->tree());
    std::vector<std::vector<Critical>> perLeaf(leaves.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = v->getConstAccessor();
        for (std::size_t l = r.begin(); l != r.end(); ++l)
            for (auto it = leaves[l]->cbeginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                bool source = wantSources, sink = wantSinks;
                for (const Coord& d : allNeighbours()) {
                    Vec3s w;
                    if (!acc.probeValue(c + d, w)) continue;
                    const double dot = d.x() * h.x() * w.x() + d.y() * h.y() * w.y() + d.z() * h.z() * w.z();
                    if (dot < 0.0) source = false;
                    if (dot > 0.0) sink = false;
                    if (!source && !sink) break;
                }
                if (source || sink) perLeaf[l].push_back({c, source, sink});
            }
    });
    v.reset();
    releaseFreedMemory(); // the march that follows maps its own memory

    const LinearKey key(image.evalActiveVoxelBoundingBox());
    std::vector<std::pair<std::uint64_t, Coord>> sources, sinks;
    for (const auto& list : perLeaf)
        for (const Critical& p : list) {
            if (p.source) sources.emplace_back(key(p.c), p.c);
            if (p.sink) sinks.emplace_back(key(p.c), p.c);
        }
    auto byKey = [](const auto& a, const auto& b) { return a.first < b.first; };
    std::sort(sources.begin(), sources.end(), byKey);
    std::sort(sinks.begin(), sinks.end(), byKey);

    std::vector<std::pair<std::uint64_t, Coord>> chosen;
    for (const auto* set : {&sources, &sinks})
        for (const Coord& c : clusterRepresentatives(*set, key, h)) chosen.emplace_back(key(c), c);
    std::sort(chosen.begin(), chosen.end(), byKey);
    chosen.erase(std::unique(chosen.begin(), chosen.end(), [](const auto& a, const auto& b) { return a.first == b.first; }),
                 chosen.end());

    std::vector<Seed> seeds;
    seeds.reserve(chosen.size());
    for (const auto& p : chosen) seeds.push_back({image.transform().indexToWorld(p.second), ""});
    return seeds;
}

template std::vector<Seed> detectSeeds<openvdb::FloatGrid>(const openvdb::FloatGrid&, const DetectSeedsOptions&);

// --- classification by intensity -----------------------------------------------------------

template <typename GridT>
OtsuThresholds multiLevelOtsu(const GridT& image, int classes)
{
    constexpr int kBins = 256;
    if (classes < 2 || classes > 16) throw Error("--classes", "the number of classes must be in 2..16");
    const auto leaves = constLeaves(image.tree());
    if (leaves.empty() && image.tree().activeVoxelCount() == 0) throw Error("(input)", "the volume has no active voxels");
    const auto range = openvdb::tools::minMax(image.tree());
    const double vmin = double(range.min()), vmax = double(range.max());
    if (!(vmax > vmin)) throw Error("(input)", "the volume is constant: no intensity classes to find");
    const double width = (vmax - vmin) / kBins;
    auto binOf = [&](double x) { return std::clamp(int((x - vmin) / width), 0, kBins - 1); };

    // Per-block histograms (counts and value sums), added in block order: deterministic.
    constexpr std::size_t kBlock = 64;
    const std::size_t blocks = (leaves.size() + kBlock - 1) / kBlock;
    std::vector<std::array<double, kBins>> count(blocks + 1), sum(blocks + 1);
    for (auto& a : count) a.fill(0.0);
    for (auto& a : sum) a.fill(0.0);
    tbb::parallel_for(std::size_t(0), blocks, [&](std::size_t b) {
        for (std::size_t l = b * kBlock; l < std::min(leaves.size(), (b + 1) * kBlock); ++l)
            for (auto it = leaves[l]->cbeginValueOn(); it; ++it) {
                const int bin = binOf(double(*it));
                count[b][bin] += 1.0;
                sum[b][bin] += double(*it);
            }
    });
    for (auto it = image.tree().cbeginValueOn(); it; ++it) // active tiles, if any
        if (!it.isVoxelValue()) {
            const int bin = binOf(double(*it));
            count[blocks][bin] += double(it.getVoxelCount());
            sum[blocks][bin] += double(*it) * double(it.getVoxelCount());
        }
    std::vector<double> w(kBins + 1, 0.0), s(kBins + 1, 0.0); // prefix sums
    for (int i = 0; i < kBins; ++i) {
        double c = 0.0, t = 0.0;
        for (std::size_t b = 0; b <= blocks; ++b) c += count[b][i], t += sum[b][i];
        w[i + 1] = w[i] + c;
        s[i + 1] = s[i] + t;
    }
    // Between-class variance is maximal where sum_c S_c^2 / W_c is (total mean fixed).
    auto score = [&](int a, int b) { // bins [a, b)
        const double ww = w[b] - w[a];
        return ww > 0.0 ? (s[b] - s[a]) * (s[b] - s[a]) / ww : -std::numeric_limits<double>::infinity();
    };
    const double minusInf = -std::numeric_limits<double>::infinity();
    std::vector<std::vector<double>> best(classes + 1, std::vector<double>(kBins + 1, minusInf));
    std::vector<std::vector<int>> split(classes + 1, std::vector<int>(kBins + 1, 0));
    for (int b = 1; b <= kBins; ++b) best[1][b] = score(0, b);
    for (int c = 2; c <= classes; ++c)
        for (int b = c; b <= kBins; ++b)
            for (int a = c - 1; a < b; ++a) {
                if (best[c - 1][a] == minusInf) continue;
                const double v = best[c - 1][a] + score(a, b);
                if (v > best[c][b]) best[c][b] = v, split[c][b] = a;
            }
    if (best[classes][kBins] == minusInf)
        throw Error("(input)", "the volume has fewer than " + std::to_string(classes) + " distinct intensity levels");
    std::vector<int> edges(classes + 1);
    edges[classes] = kBins;
    for (int c = classes; c >= 2; --c) edges[c - 1] = split[c][edges[c]];
    edges[0] = 0;
    OtsuThresholds result;
    for (int c = 1; c < classes; ++c) result.thresholds.push_back(vmin + edges[c] * width);
    for (int c = 0; c < classes; ++c)
        result.means.push_back((s[edges[c + 1]] - s[edges[c]]) / (w[edges[c + 1]] - w[edges[c]]));
    return result;
}

template OtsuThresholds multiLevelOtsu<openvdb::FloatGrid>(const openvdb::FloatGrid&, int);

template <typename GridT>
IntensityClassification classifySeedsByIntensity(std::vector<Seed>& seeds, const GridT& image,
                                                 const std::vector<std::string>& names,
                                                 const std::vector<double>& thresholds)
{
    if (names.size() < 2) throw Error("--classes", "give at least 2 class names");
    IntensityClassification result;
    result.names = names;
    if (thresholds.empty()) {
        const OtsuThresholds otsu = multiLevelOtsu(image, int(names.size()));
        result.thresholds = otsu.thresholds;
        result.means = otsu.means;
        result.automatic = true;
    } else {
        if (thresholds.size() != names.size() - 1)
            throw Error("--thresholds", "give " + std::to_string(names.size() - 1) + " thresholds for " +
                                            std::to_string(names.size()) + " classes");
        for (std::size_t i = 0; i < thresholds.size(); ++i) {
            if (!std::isfinite(thresholds[i])) throw Error("--thresholds", "must be finite numbers");
            if (i > 0 && !(thresholds[i] > thresholds[i - 1])) throw Error("--thresholds", "must be increasing");
        }
        result.thresholds = thresholds;
    }
    result.counts.assign(names.size(), 0);
    auto acc = image.getConstAccessor();
    for (std::size_t n = 0; n < seeds.size(); ++n) {
        typename GridT::ValueType value;
        if (!acc.probeValue(seedVoxel(image, seeds[n]), value))
            throw Error("(seeds)", "seed " + std::to_string(n + 1) + " at " + formatPoint(seeds[n].positionNm) +
                                       " nm is outside the volume");
        const std::size_t c = std::size_t(std::upper_bound(result.thresholds.begin(), result.thresholds.end(), double(value)) -
                                          result.thresholds.begin());
        seeds[n].className = names[c];
        ++result.counts[c];
    }
    return result;
}

template IntensityClassification classifySeedsByIntensity<openvdb::FloatGrid>(
    std::vector<Seed>&, const openvdb::FloatGrid&, const std::vector<std::string>&, const std::vector<double>&);

// --- classification by distance ------------------------------------------------------------

namespace {

/// A static kd-tree of points, stored as an implicitly balanced tree in one array: the node
/// of range [b, e) is its median element, split along the axis of largest spread.
class PointKdTree {
public:
    explicit PointKdTree(std::vector<Vec3d> points) : p_(std::move(points)), axis_(p_.size(), 0) { build(0, p_.size()); }
    bool empty() const { return p_.empty(); }
    /// Squared distance to the nearest point.
    double nearestSqr(const Vec3d& q) const
    {
        double best = std::numeric_limits<double>::infinity();
        search(0, p_.size(), q, best);
        return best;
    }

private:
    void build(std::size_t b, std::size_t e)
    {
        if (e - b <= 1) return;
        Vec3d lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
        for (std::size_t i = b; i < e; ++i) lo = openvdb::math::minComponent(lo, p_[i]), hi = openvdb::math::maxComponent(hi, p_[i]);
        const Vec3d extent = hi - lo;
        const int axis = extent.x() >= extent.y() && extent.x() >= extent.z() ? 0 : extent.y() >= extent.z() ? 1 : 2;
        const std::size_t m = b + (e - b) / 2;
        std::nth_element(p_.begin() + b, p_.begin() + m, p_.begin() + e,
                         [axis](const Vec3d& a, const Vec3d& c) { return a[axis] < c[axis]; });
        axis_[m] = axis;
        build(b, m);
        build(m + 1, e);
    }
    void search(std::size_t b, std::size_t e, const Vec3d& q, double& best) const
    {
        if (b >= e) return;
        const std::size_t m = b + (e - b) / 2;
        best = std::min(best, (p_[m] - q).lengthSqr());
        if (e - b == 1) return;
        const int axis = axis_[m];
        const double d = q[axis] - p_[m][axis];
        if (d < 0.0) {
            search(b, m, q, best);
            if (d * d < best) search(m + 1, e, q, best);
        } else {
            search(m + 1, e, q, best);
            if (d * d < best) search(b, m, q, best);
        }
    }
    std::vector<Vec3d> p_;
    std::vector<int> axis_;
};

} // namespace

DistanceClassification classifySeedsByDistance(std::vector<Seed>& seeds, const openvdb::Int32Grid& labels, int classLabel,
                                               double maxDistanceNm, const std::string& nearClass,
                                               const std::string& farClass, const std::string& insideClass)
{
    if (classLabel == 0) throw Error("--class-label", "must not be 0 (background)");
    if (!(maxDistanceNm >= 0.0)) throw Error("--max-distance", "must be >= 0");
    openvdb::Int32Grid::Ptr copy; // work on leaves only
    const openvdb::Int32Grid* grid = &labels;
    bool hasTiles = false;
    for (auto it = labels.tree().cbeginValueOn(); it; ++it)
        if (!it.isVoxelValue()) { hasTiles = true; break; }
    if (hasTiles) {
        copy = labels.deepCopy();
        copy->tree().voxelizeActiveTiles(true);
        grid = copy.get();
    }
    // Surface voxels of the class, in nm.
    const auto leaves = constLeaves(grid->tree());
    std::vector<std::vector<Vec3d>> perLeaf(leaves.size());
    const auto& xform = grid->transform();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = grid->getConstAccessor();
        for (std::size_t l = r.begin(); l != r.end(); ++l)
            for (auto it = leaves[l]->cbeginValueOn(); it; ++it) {
                if (*it != classLabel) continue;
                const Coord c = it.getCoord();
                for (const Coord& d : faceNeighbours()) {
                    int value;
                    if (!acc.probeValue(c + d, value) || value != classLabel) {
                        perLeaf[l].push_back(xform.indexToWorld(c));
                        break;
                    }
                }
            }
    });
    std::vector<Vec3d> points;
    for (auto& list : perLeaf) points.insert(points.end(), list.begin(), list.end());
    const PointKdTree tree(std::move(points));

    DistanceClassification result;
    auto acc = grid->getConstAccessor();
    const double max2 = maxDistanceNm * maxDistanceNm;
    for (Seed& s : seeds) {
        int value;
        if (acc.probeValue(seedVoxel(*grid, s), value) && value == classLabel) {
            if (!insideClass.empty()) s.className = insideClass;
            ++result.inside;
        } else if (!tree.empty() && tree.nearestSqr(s.positionNm) <= max2) {
            s.className = nearClass;
            ++result.near;
        } else {
            s.className = farClass;
            ++result.far;
        }
    }
    return result;
}

} // namespace myomesh

#include "skeleton/compare_network.h"

#include "core/error.h"
#include "skeleton/skeleton_graph.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <tuple>
#include <unordered_map>

namespace myomesh {

namespace {

using Vec3d = openvdb::Vec3d;

std::string readText(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open the network file");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

Vec3d pointFromJson(const nlohmann::json& j, const std::string& path, const std::string& where)
{
    if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
        throw Error(path, where + ": expected a point [x, y, z] in nm");
    const Vec3d p(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
        throw Error(path, where + ": non-finite coordinate");
    return p;
}

Network::NodeKind kindOfDegree(int degree)
{
    return degree == 1 ? Network::NodeKind::Tip : degree >= 3 ? Network::NodeKind::Junction : Network::NodeKind::Other;
}

/// Index of each `id` in \p nodes (a JSON list of objects with "id").
std::map<std::int64_t, int> nodeIndexById(const nlohmann::json& nodes, const std::string& path)
{
    std::map<std::int64_t, int> index;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        const auto& n = nodes[i];
        if (!n.is_object() || !n.contains("id") || !n["id"].is_number_integer())
            throw Error(path, "nodes[" + std::to_string(i) + "]: expected an object with an integer id");
        if (!index.emplace(n["id"].get<std::int64_t>(), int(i)).second)
            throw Error(path, "nodes[" + std::to_string(i) + "]: the id " + std::to_string(n["id"].get<std::int64_t>()) + " repeats");
    }
    return index;
}

int nodeOf(const std::map<std::int64_t, int>& index, const nlohmann::json& id, const std::string& path, const std::string& where)
{
    if (!id.is_number_integer()) throw Error(path, where + ": expected an integer node id");
    const auto it = index.find(id.get<std::int64_t>());
    if (it == index.end()) throw Error(path, where + ": node " + std::to_string(id.get<std::int64_t>()) + " does not exist");
    return it->second;
}

/// A myomesh graph (skeleton --graph).
Network networkFromGraph(const nlohmann::json& j, const std::string& path)
{
    Network net;
    const auto& nodes = j["nodes"];
    const auto index = nodeIndexById(nodes, path);
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        const std::string kind = nodes[i].value("kind", "");
        Network::Node n;
        n.positionNm = pointFromJson(nodes[i].value("position_nm", nlohmann::json()), path, "nodes[" + std::to_string(i) + "]");
        n.kind = kind == "tip" ? Network::NodeKind::Tip : kind == "junction" ? Network::NodeKind::Junction : Network::NodeKind::Other;
        net.nodes.push_back(n);
    }
    const auto& branches = j["branches"];
    for (std::size_t i = 0; i < branches.size(); ++i) {
        const std::string where = "branches[" + std::to_string(i) + "]";
        const auto& b = branches[i];
        if (!b.is_object()) throw Error(path, where + ": expected an object");
        Network::Branch branch;
        branch.node0 = nodeOf(index, b.value("node_src", nlohmann::json()), path, where + ".node_src");
        branch.node1 = nodeOf(index, b.value("node_dst", nlohmann::json()), path, where + ".node_dst");
        const auto& points = b.contains("smoothed_nm") ? b["smoothed_nm"] : b.value("points_nm", nlohmann::json());
        if (!points.is_array() || points.empty()) throw Error(path, where + ": no points_nm");
        for (std::size_t k = 0; k < points.size(); ++k)
            branch.pointsNm.push_back(pointFromJson(points[k], path, where + " point " + std::to_string(k)));
        branch.lengthNm = b.contains("length_nm") && b["length_nm"].is_number() ? b["length_nm"].get<double>()
                                                                                  : polylineLength(branch.pointsNm);
        net.branches.push_back(std::move(branch));
    }
    return net;
}

/// A phantom's truth.json: the branches as chains of nodes.
Network networkFromTruth(const nlohmann::json& j, const std::string& path)
{
    Network net;
    const auto& nodes = j["nodes"];
    const auto index = nodeIndexById(nodes, path);
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        Network::Node n;
        n.positionNm = pointFromJson(nodes[i].value("position_nm", nlohmann::json()), path, "nodes[" + std::to_string(i) + "]");
        const auto& degree = nodes[i].value("degree", nlohmann::json());
        n.kind = kindOfDegree(degree.is_number_integer() ? degree.get<int>() : 0);
        net.nodes.push_back(n);
    }
    const auto& branches = j.value("branches", nlohmann::json::array());
    for (std::size_t i = 0; i < branches.size(); ++i) {
        const std::string where = "branches[" + std::to_string(i) + "]";
        const auto& chain = branches[i].value("nodes", nlohmann::json());
        if (!chain.is_array() || chain.size() < 2) throw Error(path, where + ": expected a chain of at least two nodes");
        Network::Branch branch;
        std::vector<int> ids;
        for (const auto& id : chain) ids.push_back(nodeOf(index, id, path, where));
        for (int id : ids) branch.pointsNm.push_back(net.nodes[std::size_t(id)].positionNm);
        branch.interiorNodes.assign(ids.begin() + 1, ids.end() - 1);
        branch.node0 = ids.front();
        branch.node1 = ids.back();
        const auto& length = branches[i].value("length_nm", nlohmann::json());
        branch.lengthNm = length.is_number() ? length.get<double>() : polylineLength(branch.pointsNm);
        net.branches.push_back(std::move(branch));
    }
    return net;
}

/// SWC: points joined to their parents; branches between points of degree other than 2.
Network networkFromSwc(const std::string& text, const std::string& path, std::optional<double> nmPerUnit)
{
    struct Point {
        Vec3d p;
        std::int64_t parent;
    };
    std::map<std::int64_t, Point> points;
    std::vector<std::int64_t> order;
    bool saysNm = false;
    std::istringstream in(text);
    std::string line;
    for (int lineNo = 1; std::getline(in, line); ++lineNo) {
        const std::size_t start = line.find_first_not_of(" \t\r");
        if (start == std::string::npos) continue;
        if (line[start] == '#') {
            saysNm = saysNm || line.find("in nm") != std::string::npos;
            continue;
        }
        std::istringstream fields(line);
        double v[7];
        int k = 0;
        while (k < 7 && fields >> v[k]) ++k;
        std::string rest;
        if (k != 7 || (fields >> rest))
            throw Error(path, "line " + std::to_string(lineNo) + ": an SWC point is seven numbers (id type x y z radius parent)");
        for (double x : v)
            if (!std::isfinite(x)) throw Error(path, "line " + std::to_string(lineNo) + ": a non-finite number");
        const auto id = static_cast<std::int64_t>(v[0]);
        if (!points.emplace(id, Point{Vec3d(v[2], v[3], v[4]), static_cast<std::int64_t>(v[6])}).second)
            throw Error(path, "line " + std::to_string(lineNo) + ": point " + std::to_string(id) + " repeats");
        order.push_back(id);
    }
    const double scale = nmPerUnit ? *nmPerUnit : (saysNm ? 1.0 : 1000.0);
    // The graph of parent links: neighbours of each point in file order.
    std::map<std::int64_t, std::vector<std::int64_t>> neighbours;
    for (std::int64_t id : order) {
        const std::int64_t parent = points[id].parent;
        if (parent < 0) continue;
        if (!points.count(parent)) throw Error(path, "point " + std::to_string(id) + " names parent " + std::to_string(parent) + ", which does not exist");
        neighbours[id].push_back(parent);
        neighbours[parent].push_back(id);
    }
    Network net;
    std::map<std::int64_t, int> nodeIndex;
    auto degree = [&](std::int64_t id) { return int(neighbours.count(id) ? neighbours[id].size() : 0); };
    for (std::int64_t id : order)
        if (degree(id) != 2) {
            nodeIndex[id] = int(net.nodes.size());
            net.nodes.push_back({points[id].p * scale, kindOfDegree(degree(id))});
        }
    // Walk from every node along each of its edges to the next node; each branch once (from
    // its end with the lower index, or, between the same node, once per pair of edges).
    std::map<std::pair<std::int64_t, std::int64_t>, bool> walked; // directed first edges
    for (std::int64_t id : order) {
        if (degree(id) == 2) continue;
        for (std::int64_t next : neighbours[id]) {
            if (walked[{id, next}]) continue;
            Network::Branch branch;
            branch.node0 = nodeIndex[id];
            branch.pointsNm.push_back(points[id].p * scale);
            std::int64_t previous = id, current = next;
            while (degree(current) == 2) {
                branch.pointsNm.push_back(points[current].p * scale);
                const auto& n = neighbours[current];
                const std::int64_t following = n[0] == previous ? n[1] : n[0];
                previous = current;
                current = following;
            }
            branch.pointsNm.push_back(points[current].p * scale);
            branch.node1 = nodeIndex[current];
            walked[{id, next}] = true;
            walked[{current, previous}] = true;
            branch.lengthNm = polylineLength(branch.pointsNm);
            net.branches.push_back(std::move(branch));
        }
    }
    return net;
}

// ---- comparison ---------------------------------------------------------------------------

/// The cell of side \p cell that holds \p p.
openvdb::Coord cellOf(const Vec3d& p, double cell)
{
    return openvdb::Coord(int(std::floor(p.x() / cell)), int(std::floor(p.y() / cell)), int(std::floor(p.z() / cell)));
}

/// A hash key of cell \p c: cells within +-2^20 of the origin are distinct (a tolerance of
/// 1 nm covers a metre).
std::uint64_t cellKey(const openvdb::Coord& c)
{
    auto part = [](int v) { return std::uint64_t(std::uint32_t(v + (1 << 20)) & 0x1fffff); };
    return part(c.x()) | (part(c.y()) << 21) | (part(c.z()) << 42);
}

/// Segments of a network in cells of the tolerance's size: the segments within the tolerance
/// of a point are among those in its cell's 27-neighbourhood.
class SegmentIndex {
public:
    SegmentIndex(const Network& net, double cell) : cell_(cell)
    {
        for (const auto& b : net.branches)
            for (std::size_t i = 1; i < b.pointsNm.size(); ++i) {
                const Vec3d a = b.pointsNm[i - 1], c = b.pointsNm[i];
                const int id = int(segments_.size());
                segments_.push_back({a, c});
                const openvdb::Coord lo = cellOf(minComponent(a, c), cell_), hi = cellOf(maxComponent(a, c), cell_);
                for (int x = lo.x(); x <= hi.x(); ++x)
                    for (int y = lo.y(); y <= hi.y(); ++y)
                        for (int z = lo.z(); z <= hi.z(); ++z) cells_[cellKey(openvdb::Coord(x, y, z))].push_back(id);
            }
    }
    /// Whether a segment passes within \p reach (<= the cell size) of \p p.
    bool near(const Vec3d& p, double reach) const
    {
        const openvdb::Coord c = cellOf(p, cell_);
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    const auto it = cells_.find(cellKey(c.offsetBy(dx, dy, dz)));
                    if (it == cells_.end()) continue;
                    for (int s : it->second)
                        if (pointSegmentDistance(p, segments_[std::size_t(s)].first, segments_[std::size_t(s)].second) <= reach)
                            return true;
                }
        return false;
    }

private:
    static Vec3d minComponent(const Vec3d& a, const Vec3d& b)
    {
        return Vec3d(std::min(a.x(), b.x()), std::min(a.y(), b.y()), std::min(a.z(), b.z()));
    }
    static Vec3d maxComponent(const Vec3d& a, const Vec3d& b)
    {
        return Vec3d(std::max(a.x(), b.x()), std::max(a.y(), b.y()), std::max(a.z(), b.z()));
    }
    static double pointSegmentDistance(const Vec3d& p, const Vec3d& a, const Vec3d& b)
    {
        const Vec3d ab = b - a;
        const double len2 = ab.lengthSqr();
        const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        return (p - (a + t * ab)).length();
    }
    double cell_;
    std::vector<std::pair<Vec3d, Vec3d>> segments_;
    std::unordered_map<std::uint64_t, std::vector<int>> cells_;
};

/// Share of \p from's length within \p tolerance of \p to (samples at the midpoints of pieces
/// at most \p spacing long, each weighted by its piece's length).
double lengthShareNear(const Network& from, const Network& to, double tolerance, double spacing)
{
    struct Piece {
        Vec3d mid;
        double length;
    };
    std::vector<Piece> pieces;
    for (const auto& b : from.branches)
        for (std::size_t i = 1; i < b.pointsNm.size(); ++i) {
            const Vec3d a = b.pointsNm[i - 1], c = b.pointsNm[i];
            const double length = (c - a).length();
            if (!(length > 0)) continue;
            const int n = std::max(1, int(std::ceil(length / spacing)));
            for (int k = 0; k < n; ++k) pieces.push_back({a + (c - a) * ((k + 0.5) / n), length / n});
        }
    if (pieces.empty()) return 0;
    const SegmentIndex index(to, tolerance);
    std::vector<char> near(pieces.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pieces.size(), 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) near[i] = index.near(pieces[i].mid, tolerance);
    });
    double total = 0, within = 0; // fixed order: the same bits for any thread count
    for (std::size_t i = 0; i < pieces.size(); ++i) {
        total += pieces[i].length;
        if (near[i]) within += pieces[i].length;
    }
    return total > 0 ? within / total : 0;
}

/// Nodes of \p kind in both networks matched one to one, nearest pairs first, within \p tolerance.
std::size_t matchedNodes(const Network& a, const Network& b, Network::NodeKind kind, double tolerance)
{
    std::vector<std::tuple<double, int, int>> pairs;
    std::unordered_map<std::uint64_t, std::vector<int>> cells;
    for (std::size_t j = 0; j < b.nodes.size(); ++j)
        if (b.nodes[j].kind == kind) cells[cellKey(cellOf(b.nodes[j].positionNm, tolerance))].push_back(int(j));
    for (std::size_t i = 0; i < a.nodes.size(); ++i) {
        if (a.nodes[i].kind != kind) continue;
        const Vec3d p = a.nodes[i].positionNm;
        const openvdb::Coord c = cellOf(p, tolerance);
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    const auto it = cells.find(cellKey(c.offsetBy(dx, dy, dz)));
                    if (it == cells.end()) continue;
                    for (int j : it->second) {
                        const double d = (b.nodes[std::size_t(j)].positionNm - p).length();
                        if (d <= tolerance) pairs.emplace_back(d, int(i), j);
                    }
                }
    }
    std::sort(pairs.begin(), pairs.end());
    std::vector<char> usedA(a.nodes.size(), 0), usedB(b.nodes.size(), 0);
    std::size_t matched = 0;
    for (const auto& [d, i, j] : pairs) {
        if (usedA[std::size_t(i)] || usedB[std::size_t(j)]) continue;
        usedA[std::size_t(i)] = usedB[std::size_t(j)] = 1;
        ++matched;
    }
    return matched;
}

NetworkBranchStatistics branchStatistics(const Network& net, const CompareNetworkOptions& o)
{
    NetworkBranchStatistics s;
    s.branches = net.branches.size();
    for (const auto& n : net.nodes) {
        s.tips += n.kind == Network::NodeKind::Tip;
        s.junctions += n.kind == Network::NodeKind::Junction;
    }
    std::vector<double> lengths;
    for (const auto& b : net.branches) lengths.push_back(b.lengthNm);
    s.totalLengthNm = std::accumulate(lengths.begin(), lengths.end(), 0.0);
    if (!lengths.empty()) {
        s.meanLengthNm = s.totalLengthNm / double(lengths.size());
        std::vector<double> sorted = lengths;
        std::sort(sorted.begin(), sorted.end());
        const std::size_t n = sorted.size();
        s.medianLengthNm = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    }
    s.lengthHistogram.assign(o.lengthBinEdgesNm.size(), 0);
    for (double l : lengths) {
        const auto it = std::upper_bound(o.lengthBinEdgesNm.begin(), o.lengthBinEdgesNm.end(), l);
        if (it != o.lengthBinEdgesNm.begin()) ++s.lengthHistogram[std::size_t(it - o.lengthBinEdgesNm.begin() - 1)];
    }
    // Orientation: each polyline segment's length in its bin.
    const Vec3d axis = o.longAxis / o.longAxis.length();
    double bins[3] = {0, 0, 0}, total = 0;
    for (const auto& b : net.branches)
        for (std::size_t i = 1; i < b.pointsNm.size(); ++i) {
            const Vec3d d = b.pointsNm[i] - b.pointsNm[i - 1];
            const double length = d.length();
            if (!(length > 0)) continue;
            const double angle = angleToAxisDeg(d, axis);
            bins[angle < 30 ? 0 : angle < 60 ? 1 : 2] += length;
            total += length;
        }
    for (int k = 0; k < 3; ++k) s.orientationPercent[std::size_t(k)] = total > 0 ? 100 * bins[k] / total : 0;
    // Betti numbers of the graph: its vertices are the nodes but those inside a branch's
    // chain (a truth branch through degree-2 nodes); b1 = E - V + b0.
    std::vector<int> parent(net.nodes.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
        while (parent[std::size_t(x)] != x) x = parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
        return x;
    };
    std::vector<char> vertex(net.nodes.size(), 1);
    for (const auto& b : net.branches)
        for (int interior : b.interiorNodes) vertex[std::size_t(interior)] = 0;
    for (const auto& b : net.branches) {
        vertex[std::size_t(b.node0)] = vertex[std::size_t(b.node1)] = 1;
        parent[std::size_t(find(b.node0))] = find(b.node1);
    }
    std::int64_t vertices = 0;
    for (std::size_t i = 0; i < net.nodes.size(); ++i)
        if (vertex[i]) {
            ++vertices;
            s.b0 += find(int(i)) == int(i);
        }
    s.b1 = std::int64_t(net.branches.size()) - vertices + s.b0;
    return s;
}

/// Empirical distributions of two samples: the first Wasserstein distance and the
/// Kolmogorov-Smirnov statistic.
std::pair<double, double> distributionDistances(std::vector<double> a, std::vector<double> b)
{
    if (a.empty() || b.empty()) return {0, a.empty() && b.empty() ? 0 : 1};
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    std::vector<double> xs = a;
    xs.insert(xs.end(), b.begin(), b.end());
    std::sort(xs.begin(), xs.end());
    double wasserstein = 0, ks = 0;
    std::size_t ia = 0, ib = 0;
    for (std::size_t k = 0; k < xs.size(); ++k) {
        while (ia < a.size() && a[ia] <= xs[k]) ++ia;
        while (ib < b.size() && b[ib] <= xs[k]) ++ib;
        const double diff = std::fabs(double(ia) / double(a.size()) - double(ib) / double(b.size()));
        ks = std::max(ks, diff);
        if (k + 1 < xs.size()) wasserstein += diff * (xs[k + 1] - xs[k]);
    }
    return {wasserstein, ks};
}

} // namespace

Network readNetwork(const std::string& path, std::optional<double> swcNmPerUnit)
{
    const std::string text = readText(path);
    const std::size_t first = text.find_first_not_of(" \t\r\n");
    if (first != std::string::npos && text[first] == '{') {
        const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
        if (j.is_discarded() || !j.is_object()) throw Error(path, "not valid JSON");
        return networkFromJson(j, path);
    }
    Network net = networkFromSwc(text, path, swcNmPerUnit);
    if (net.branches.empty()) throw Error(path, "the network has no branches");
    return net;
}

Network networkFromJson(const nlohmann::json& j, const std::string& subject)
{
    if (!j.is_object() || !j.contains("nodes") || !j["nodes"].is_array())
        throw Error(subject, "no 'nodes' list: not a skeleton graph or a phantom's truth");
    const bool graph = j.contains("branches") && j["branches"].is_array() &&
                       (j["branches"].empty() || j["branches"][0].contains("points_nm"));
    Network net;
    if (graph) net = networkFromGraph(j, subject);
    else if (j.contains("segments")) net = networkFromTruth(j, subject);
    else throw Error(subject, "neither a skeleton graph (branches with points_nm) nor a phantom's truth (segments)");
    if (net.branches.empty()) throw Error(subject, "the network has no branches");
    return net;
}

NetworkComparison compareNetworks(const Network& skeleton, const Network& reference, const CompareNetworkOptions& o)
{
    if (!(o.toleranceNm > 0) || !std::isfinite(o.toleranceNm)) throw Error("--tolerance", "must be a positive length in nm");
    if (!(o.sampleSpacingNm >= 0) || !std::isfinite(o.sampleSpacingNm)) throw Error("--spacing", "must be a length in nm >= 0");
    if (!(o.longAxis.length() > 0)) throw Error("--axis", "must be a non-zero vector");
    const double spacing = o.sampleSpacingNm > 0 ? o.sampleSpacingNm : std::min(25.0, o.toleranceNm / 20);
    NetworkComparison c;
    c.toleranceNm = o.toleranceNm;
    c.lengthBinEdgesNm = o.lengthBinEdgesNm;
    c.lengthRecall = lengthShareNear(reference, skeleton, o.toleranceNm, spacing);
    c.lengthPrecision = lengthShareNear(skeleton, reference, o.toleranceNm, spacing);
    c.skeleton = branchStatistics(skeleton, o);
    c.reference = branchStatistics(reference, o);
    c.totalLengthRatio = c.reference.totalLengthNm > 0 ? c.skeleton.totalLengthNm / c.reference.totalLengthNm : 0;
    c.branchCountRatio = c.reference.branches ? double(c.skeleton.branches) / double(c.reference.branches) : 0;
    c.tipsMatched = matchedNodes(skeleton, reference, Network::NodeKind::Tip, o.toleranceNm);
    c.junctionsMatched = matchedNodes(skeleton, reference, Network::NodeKind::Junction, o.toleranceNm);
    std::vector<double> a, b;
    for (const auto& x : skeleton.branches) a.push_back(x.lengthNm);
    for (const auto& x : reference.branches) b.push_back(x.lengthNm);
    std::tie(c.lengthWassersteinNm, c.lengthKolmogorovSmirnov) = distributionDistances(a, b);
    for (int k = 0; k < 3; ++k)
        c.orientationMaxDifferencePoints =
            std::max(c.orientationMaxDifferencePoints,
                     std::fabs(c.skeleton.orientationPercent[std::size_t(k)] - c.reference.orientationPercent[std::size_t(k)]));
    return c;
}

namespace {
nlohmann::json statisticsJson(const NetworkBranchStatistics& s)
{
    return {{"branches", s.branches},
            {"tips", s.tips},
            {"junctions", s.junctions},
            {"total_length_nm", s.totalLengthNm},
            {"mean_branch_length_nm", s.meanLengthNm},
            {"median_branch_length_nm", s.medianLengthNm},
            {"orientation_percent", {{"0-30", s.orientationPercent[0]}, {"30-60", s.orientationPercent[1]}, {"60-90", s.orientationPercent[2]}}},
            {"length_histogram", s.lengthHistogram},
            {"betti", {s.b0, s.b1}}};
}
} // namespace

nlohmann::json networkComparisonJson(const NetworkComparison& c)
{
    return {{"tolerance_nm", c.toleranceNm},
            {"length_recall", c.lengthRecall},
            {"length_precision", c.lengthPrecision},
            {"total_length_ratio", c.totalLengthRatio},
            {"branch_count_ratio", c.branchCountRatio},
            {"tips_matched", c.tipsMatched},
            {"junctions_matched", c.junctionsMatched},
            {"length_wasserstein_nm", c.lengthWassersteinNm},
            {"length_kolmogorov_smirnov", c.lengthKolmogorovSmirnov},
            {"orientation_max_difference_points", c.orientationMaxDifferencePoints},
            {"length_bin_edges_nm", c.lengthBinEdgesNm},
            {"skeleton", statisticsJson(c.skeleton)},
            {"reference", statisticsJson(c.reference)}};
}

} // namespace myomesh

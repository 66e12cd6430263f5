#include "skeleton/skeleton_statistics.h"

#include "core/xml_escape.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/provenance.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <sstream>

namespace myomesh {
namespace {

using openvdb::Vec3d;

std::string provenanceLine() { return processProvenance().summary(); }

std::string number(double v, int precision = 6)
{
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, v);
    return buffer;
}

std::string fixed(double v, int decimals)
{
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
    return buffer;
}

double niceWidth(double raw)
{
    if (!(raw > 0.0)) return 1.0;
    const double p = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (m * p >= raw) return m * p;
    return 10.0 * p;
}

double quantile(std::vector<double> sorted, double q)
{
    if (sorted.empty()) return 0.0;
    const double pos = q * double(sorted.size() - 1);
    const std::size_t i = std::size_t(std::floor(pos));
    const double t = pos - double(i);
    return i + 1 < sorted.size() ? sorted[i] * (1.0 - t) + sorted[i + 1] * t : sorted[i];
}


/// A bar chart: bars[i] spans [edges[i], edges[i+1]]; optional vertical markers.
std::string barChartSvg(const std::string& title, const std::string& xLabel, const std::string& yLabel,
                        const std::vector<double>& edges, const std::vector<double>& heights,
                        const std::vector<std::pair<std::string, double>>& markers)
{
    const double width = 720, height = 440, left = 80, right = 30, top = 50, bottom = 70;
    const double plotW = width - left - right, plotH = height - top - bottom;
    const double x0 = edges.empty() ? 0.0 : edges.front(), x1 = edges.empty() ? 1.0 : std::max(edges.back(), x0 + 1e-9);
    double yMax = 0.0;
    for (double h : heights) yMax = std::max(yMax, h);
    const double yStep = niceWidth(std::max(yMax, 1e-9) / 5.0);
    const double yTop = std::max(yStep, std::ceil(yMax / yStep) * yStep);
    auto X = [&](double x) { return left + (x - x0) / (x1 - x0) * plotW; };
    auto Y = [&](double y) { return top + plotH - y / yTop * plotH; };
    std::ostringstream s;
    s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 "
      << width << ' ' << height << "\" font-family=\"sans-serif\" font-size=\"13\">\n";
    // Provenance as metadata: a command line's "--option" is not allowed inside an XML comment.
    s << "<metadata>" << xmlEscape(provenanceLine()) << "</metadata>\n";
    s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    s << "<text x=\"" << width / 2 << "\" y=\"28\" text-anchor=\"middle\" font-size=\"16\">" << xmlEscape(title) << "</text>\n";
    // Grid lines and y ticks.
    for (double y = 0.0; y <= yTop + 1e-9 * yTop; y += yStep) {
        s << "<line x1=\"" << left << "\" y1=\"" << Y(y) << "\" x2=\"" << left + plotW << "\" y2=\"" << Y(y)
          << "\" stroke=\"#dddddd\"/>\n";
        s << "<text x=\"" << left - 8 << "\" y=\"" << Y(y) + 4 << "\" text-anchor=\"end\">" << number(y, 4) << "</text>\n";
    }
    for (std::size_t i = 0; i < heights.size() && i + 1 < edges.size(); ++i) {
        const double a = X(edges[i]), b = X(edges[i + 1]);
        s << "<rect x=\"" << a + 1 << "\" y=\"" << Y(heights[i]) << "\" width=\"" << std::max(0.0, b - a - 2) << "\" height=\""
          << Y(0) - Y(heights[i]) << "\" fill=\"#4a7fb5\"><title>" << number(edges[i]) << "-" << number(edges[i + 1]) << ": "
          << number(heights[i], 4) << "</title></rect>\n";
    }
    // x ticks at the edges (at most ~12 labels).
    const std::size_t every = std::max<std::size_t>(1, (edges.size() + 11) / 12);
    for (std::size_t i = 0; i < edges.size(); i += every) {
        s << "<line x1=\"" << X(edges[i]) << "\" y1=\"" << Y(0) << "\" x2=\"" << X(edges[i]) << "\" y2=\"" << Y(0) + 5
          << "\" stroke=\"black\"/>\n";
        s << "<text x=\"" << X(edges[i]) << "\" y=\"" << Y(0) + 20 << "\" text-anchor=\"middle\">" << number(edges[i], 4) << "</text>\n";
    }
    // Axes.
    s << "<line x1=\"" << left << "\" y1=\"" << Y(0) << "\" x2=\"" << left + plotW << "\" y2=\"" << Y(0) << "\" stroke=\"black\"/>\n";
    s << "<line x1=\"" << left << "\" y1=\"" << top << "\" x2=\"" << left << "\" y2=\"" << Y(0) << "\" stroke=\"black\"/>\n";
    s << "<text x=\"" << left + plotW / 2 << "\" y=\"" << height - 20 << "\" text-anchor=\"middle\">" << xmlEscape(xLabel) << "</text>\n";
    s << "<text x=\"22\" y=\"" << top + plotH / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 22 " << top + plotH / 2
      << ")\">" << xmlEscape(yLabel) << "</text>\n";
    const char* colours[] = {"#d62728", "#2ca02c", "#ff7f0e"};
    for (std::size_t m = 0; m < markers.size(); ++m) {
        const double x = X(markers[m].second);
        s << "<line x1=\"" << x << "\" y1=\"" << top << "\" x2=\"" << x << "\" y2=\"" << Y(0) << "\" stroke=\"" << colours[m % 3]
          << "\" stroke-width=\"2\" stroke-dasharray=\"6 4\"/>\n";
        s << "<text x=\"" << x + 4 << "\" y=\"" << top + 14 + 16 * m << "\" fill=\"" << colours[m % 3] << "\">"
          << xmlEscape(markers[m].first) << "</text>\n";
    }
    s << "</svg>\n";
    return s.str();
}

} // namespace

SkeletonSummary summarizeSkeleton(const SkeletonGraph& graph)
{
    SkeletonSummary s;
    s.longAxis = graph.longAxis;
    s.components = graph.components;
    for (const auto& n : graph.nodes) {
        s.junctions += n.kind == NodeKind::Junction;
        s.endpoints += n.kind == NodeKind::Tip;
        s.isolatedPoints += n.kind == NodeKind::Isolated;
    }
    std::vector<double> lengths;
    std::array<double, 9> binLength{};
    double segmentTotal = 0.0;
    for (const auto& b : graph.branches) {
        s.cycles += b.type == BranchType::Cycle;
        lengths.push_back(b.lengthNm);
        s.totalLengthNm += b.lengthNm;
        for (std::size_t i = 1; i < b.smoothedNm.size(); ++i) {
            const Vec3d d = b.smoothedNm[i] - b.smoothedNm[i - 1];
            const double l = d.length();
            if (l <= 0.0) continue;
            const int bin = std::min(8, int(angleToAxisDeg(d, graph.longAxis) / 10.0));
            binLength[bin] += l;
            segmentTotal += l;
        }
    }
    s.branches = int(graph.branches.size());
    if (segmentTotal > 0.0)
        for (int i = 0; i < 9; ++i) s.orientationHistogram[i] = 100.0 * binLength[i] / segmentTotal;
    for (int i = 0; i < 9; ++i) s.orientationFractions[i / 3] += s.orientationHistogram[i];
    std::sort(lengths.begin(), lengths.end());
    if (!lengths.empty()) {
        s.meanBranchLengthNm = s.totalLengthNm / double(lengths.size());
        s.medianBranchLengthNm = quantile(lengths, 0.5);
        const double iqr = quantile(lengths, 0.75) - quantile(lengths, 0.25);
        const double n = double(lengths.size());
        double raw = iqr > 0.0 ? 2.0 * iqr / std::cbrt(n) : lengths.back() / (std::log2(n) + 1.0);
        double width = niceWidth(raw);
        while (lengths.back() / width > 60.0) width = niceWidth(width * 1.01);
        const int bins = std::max(1, int(std::floor(lengths.back() / width)) + 1);
        s.lengthHistogram.binWidthNm = width;
        for (int i = 0; i <= bins; ++i) s.lengthHistogram.edgesNm.push_back(i * width);
        s.lengthHistogram.counts.assign(bins, 0);
        for (double l : lengths) ++s.lengthHistogram.counts[std::min(bins - 1, int(l / width))];
    }
    return s;
}

nlohmann::json summaryToJson(const SkeletonSummary& s)
{
    nlohmann::json j;
    j["branches"] = s.branches;
    j["junctions"] = s.junctions;
    j["endpoints"] = s.endpoints;
    j["cycles"] = s.cycles;
    j["components"] = s.components;
    j["isolated_points"] = s.isolatedPoints;
    j["total_length_nm"] = s.totalLengthNm;
    j["mean_branch_length_nm"] = s.meanBranchLengthNm;
    j["median_branch_length_nm"] = s.medianBranchLengthNm;
    j["orientation_histogram"] = s.orientationHistogram;
    j["orientation_bins_deg"] = {0, 10, 20, 30, 40, 50, 60, 70, 80, 90};
    j["orientation_meaning"] = "percent of skeleton length per 10-degree bin of the angle to the long axis (90 = transverse)";
    j["orientation_fractions_percent"] = {{"0-30", s.orientationFractions[0]}, {"30-60", s.orientationFractions[1]},
                                          {"60-90", s.orientationFractions[2]}};
    j["length_histogram"] = {{"bin_edges_nm", s.lengthHistogram.edgesNm}, {"branches", s.lengthHistogram.counts}};
    j["long_axis"] = {s.longAxis.x(), s.longAxis.y(), s.longAxis.z()};
    return j;
}

nlohmann::json graphToJson(const SkeletonGraph& g, const SkeletonSummary& summary)
{
    auto vec = [](const Vec3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
    nlohmann::json nodes = nlohmann::json::array(), branches = nlohmann::json::array();
    for (std::size_t i = 0; i < g.nodes.size(); ++i) {
        const auto& n = g.nodes[i];
        nodes.push_back({{"id", i}, {"kind", nodeKindName(n.kind)}, {"position_nm", vec(n.positionNm)},
                         {"voxels", n.voxels.size()}, {"component", n.component}, {"radius_nm", n.radiusNm}});
    }
    for (std::size_t i = 0; i < g.branches.size(); ++i) {
        const auto& b = g.branches[i];
        nlohmann::json points = nlohmann::json::array(), smoothed = nlohmann::json::array();
        for (const auto& p : b.pointsNm) points.push_back(vec(p));
        for (const auto& p : b.smoothedNm) smoothed.push_back(vec(p));
        nlohmann::json jb = {{"id", i}, {"type", branchTypeName(b.type)}, {"node_src", b.node0}, {"node_dst", b.node1},
                             {"component", b.component}, {"length_nm", b.lengthNm},
                             {"voxel_path_length_nm", b.voxelPathLengthNm}, {"euclidean_length_nm", b.euclideanLengthNm},
                             {"mean_orientation_deg", b.meanOrientationDeg}, {"points_nm", points}, {"smoothed_nm", smoothed}};
        if (!b.radiiNm.empty()) jb["radii_nm"] = b.radiiNm;
        branches.push_back(std::move(jb));
    }
    nlohmann::json j;
    j["provenance"] = processProvenance().summary();
    j["voxel_size_nm"] = vec(g.voxelSizeNm);
    j["skeleton_voxels"] = g.voxels;
    j["summary"] = summaryToJson(summary);
    j["nodes"] = nodes;
    j["branches"] = branches;
    return j;
}

void writeGraphJson(const SkeletonGraph& graph, const SkeletonSummary& summary, const std::string& path)
{
    writeFileAtomically(path, graphToJson(graph, summary).dump(1) + "\n");
}

void writeSwc(const SkeletonGraph& g, const std::string& path)
{
    const double defaultRadius = 0.5 * std::min({g.voxelSizeNm[0], g.voxelSizeNm[1], g.voxelSizeNm[2]});
    std::vector<std::vector<int>> incident(g.nodes.size());
    for (std::size_t b = 0; b < g.branches.size(); ++b) {
        incident[g.branches[b].node0].push_back(int(b));
        if (g.branches[b].node1 != g.branches[b].node0) incident[g.branches[b].node1].push_back(int(b));
    }
    std::ostringstream body, loops;
    int nextId = 1, brokenLoops = 0;
    auto emit = [&](int type, const Vec3d& p, double radius, int parent) {
        body << nextId << ' ' << type << ' ' << fixed(p.x(), 3) << ' ' << fixed(p.y(), 3) << ' ' << fixed(p.z(), 3) << ' '
             << fixed(radius, 3) << ' ' << parent << '\n';
        return nextId++;
    };
    auto nodeType = [](NodeKind k) { return k == NodeKind::Junction ? 5 : k == NodeKind::Tip ? 6 : 0; };
    std::vector<int> placed(g.nodes.size(), -1);
    std::vector<char> used(g.branches.size(), 0);
    std::vector<char> componentDone(std::max(1, g.components), 0);
    // Roots: per component its first tip, else its first node.
    std::vector<int> root(std::max(1, g.components), -1);
    for (std::size_t i = 0; i < g.nodes.size(); ++i)
        if (g.nodes[i].kind == NodeKind::Tip && root[g.nodes[i].component] < 0) root[g.nodes[i].component] = int(i);
    for (std::size_t i = 0; i < g.nodes.size(); ++i)
        if (root[g.nodes[i].component] < 0) root[g.nodes[i].component] = int(i);
    for (int c = 0; c < g.components; ++c) {
        const int r = root[c];
        if (r < 0) continue;
        const auto& rn = g.nodes[r];
        placed[r] = emit(nodeType(rn.kind), rn.positionNm, rn.radiusNm > 0 ? rn.radiusNm : defaultRadius, -1);
        std::deque<int> queue{r};
        while (!queue.empty()) {
            const int n = queue.front();
            queue.pop_front();
            for (int bi : incident[n]) {
                if (used[bi]) continue;
                used[bi] = 1;
                const auto& b = g.branches[bi];
                const bool forward = b.node0 == n;
                const int other = forward ? b.node1 : b.node0;
                const std::size_t m = b.pointsNm.size();
                int parent = placed[n];
                for (std::size_t k = 1; k + 1 < m; ++k) {
                    const std::size_t idx = forward ? k : m - 1 - k;
                    const double radius = b.radiiNm.size() == m && b.radiiNm[idx] > 0 ? b.radiiNm[idx] : defaultRadius;
                    parent = emit(0, b.pointsNm[idx], radius, parent);
                }
                if (placed[other] < 0) {
                    const auto& on = g.nodes[other];
                    placed[other] = emit(nodeType(on.kind), on.positionNm, on.radiusNm > 0 ? on.radiusNm : defaultRadius, parent);
                    queue.push_back(other);
                } else {
                    ++brokenLoops;
                    loops << "# loop broken: the edge between point " << parent << " and point " << placed[other]
                          << " is left out (branch " << bi << ", " << branchTypeName(b.type) << ")\n";
                }
            }
        }
    }
    std::ostringstream out;
    out << "# " << provenanceLine() << "\n";
    out << "# SWC skeleton: id type x y z radius parent; coordinates and radii in nm; types 5 = junction, "
           "6 = tip, 0 = path point\n";
    out << "# " << g.components << " trees (one per component), " << brokenLoops << " loops broken\n";
    out << loops.str() << body.str();
    writeFileAtomically(path, out.str());
}

void writeBranchCsv(const SkeletonGraph& g, const std::string& path)
{
    std::ostringstream out;
    out << "# " << provenanceLine() << "\n";
    out << "skeleton_id,branch_id,node_src,node_dst,src_x_nm,src_y_nm,src_z_nm,dst_x_nm,dst_y_nm,dst_z_nm,"
           "branch_length_nm,euclidean_length_nm,voxel_path_length_nm,branch_type,mean_orientation_deg\n";
    for (std::size_t i = 0; i < g.branches.size(); ++i) {
        const auto& b = g.branches[i];
        const Vec3d& a = g.nodes[b.node0].positionNm;
        const Vec3d& z = g.nodes[b.node1].positionNm;
        out << b.component << ',' << i << ',' << b.node0 << ',' << b.node1 << ',' << fixed(a.x(), 3) << ',' << fixed(a.y(), 3)
            << ',' << fixed(a.z(), 3) << ',' << fixed(z.x(), 3) << ',' << fixed(z.y(), 3) << ',' << fixed(z.z(), 3) << ','
            << fixed(b.lengthNm, 3) << ',' << fixed(b.euclideanLengthNm, 3) << ',' << fixed(b.voxelPathLengthNm, 3) << ','
            << branchTypeName(b.type) << ',' << fixed(b.meanOrientationDeg, 3) << '\n';
    }
    writeFileAtomically(path, out.str());
}

void writeOrientationHistogramCsv(const SkeletonSummary& s, const std::string& path)
{
    std::ostringstream out;
    out << "# " << provenanceLine() << "\n";
    out << "# angle of skeleton segments to the long axis (90 = transverse), percent of total length\n";
    out << "bin_lo_deg,bin_hi_deg,percent_length\n";
    for (int i = 0; i < 9; ++i) out << 10 * i << ',' << 10 * (i + 1) << ',' << fixed(s.orientationHistogram[i], 4) << '\n';
    writeFileAtomically(path, out.str());
}

void writeLengthHistogramCsv(const SkeletonSummary& s, const std::string& path)
{
    std::ostringstream out;
    out << "# " << provenanceLine() << "\n";
    out << "# branch lengths: mean " << fixed(s.meanBranchLengthNm, 2) << " nm, median " << fixed(s.medianBranchLengthNm, 2)
        << " nm, " << s.branches << " branches\n";
    out << "bin_lo_nm,bin_hi_nm,branches\n";
    const auto& h = s.lengthHistogram;
    for (std::size_t i = 0; i < h.counts.size(); ++i)
        out << number(h.edgesNm[i], 10) << ',' << number(h.edgesNm[i + 1], 10) << ',' << h.counts[i] << '\n';
    writeFileAtomically(path, out.str());
}

std::string orientationHistogramSvg(const SkeletonSummary& s)
{
    std::vector<double> edges, heights(s.orientationHistogram.begin(), s.orientationHistogram.end());
    for (int i = 0; i <= 9; ++i) edges.push_back(10.0 * i);
    return barChartSvg("Segment orientation (90 = transverse)", "angle to the long axis (degrees)",
                       "percent of skeleton length (%)", edges, heights, {});
}

std::string lengthHistogramSvg(const SkeletonSummary& s)
{
    std::vector<double> heights(s.lengthHistogram.counts.begin(), s.lengthHistogram.counts.end());
    return barChartSvg("Branch length (" + std::to_string(s.branches) + " branches)", "branch length (nm)",
                       "branches", s.lengthHistogram.edgesNm, heights,
                       {{"mean " + fixed(s.meanBranchLengthNm, 0) + " nm", s.meanBranchLengthNm},
                        {"median " + fixed(s.medianBranchLengthNm, 0) + " nm", s.medianBranchLengthNm}});
}

void writeOrientationHistogramSvg(const SkeletonSummary& s, const std::string& path)
{
    writeFileAtomically(path, orientationHistogramSvg(s));
}

void writeLengthHistogramSvg(const SkeletonSummary& s, const std::string& path)
{
    writeFileAtomically(path, lengthHistogramSvg(s));
}

} // namespace myomesh

#include "mesh/improve_warnings.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace myomesh {

namespace {

std::string formatted(const char* format, double value)
{
    char text[64];
    std::snprintf(text, sizeof text, format, value);
    return text;
}

} // namespace

Warnings improveWarnings(const MeshQuality& before, const MeshQuality& after, const ImproveOptions& options,
                         const ImproveReport* report)
{
    Warnings warnings;
    const std::string& subject = options.subject;
    // Membrane area: MCell's reaction rates scale with it.
    if (before.area > 0.0) {
        const double change = after.area / before.area - 1.0;
        if (!(std::fabs(change) <= kImproveAreaTolerance)) {
            std::string m = "membrane area changed by " + formatted("%+.2f", 100.0 * change) + " % (" +
                            formatted("%.6g", before.area) + " -> " + formatted("%.6g", after.area) + " nm^2, " +
                            std::to_string(before.triangles) + " -> " + std::to_string(after.triangles) +
                            " triangles), more than the " + formatted("%g", 100.0 * kImproveAreaTolerance) +
                            " % it should keep";
            std::string causes;
            auto cause = [&](std::size_t n, const char* what) {
                if (n == 0) return;
                causes += (causes.empty() ? "" : ", ") + std::to_string(n) + " " + what;
            };
            std::string hausdorff;
            if (report) {
                cause(report->collapses, "needle edges collapsed");
                cause(report->verticesRemoved, "vertices removed by coarsening");
                cause(report->edgesSplit, "edges split by refinement");
                if (options.measureDeparture)
                    hausdorff = "; the result departs from the input by up to " +
                                formatted("%.3g", std::max(report->inputToResult.max, report->resultToInput.max)) +
                                " nm (Hausdorff)";
            }
            if (!causes.empty()) m += " (" + causes + ")";
            m += hausdorff;
            // A rough input (a contour stack, a noisy segmentation) holds area in wrinkles
            // finer than triangles within the angle targets: that loss is the why.
            const bool wrinkled = report && report->inputWrinkles && change < 0.0 &&
                                  report->inputWrinkles->share >= 0.5 * -change;
            if (wrinkled) {
                m += "; the input is wrinkled finer than triangles within the angle targets can follow: its triangles tilt by " +
                     formatted("%.1f", report->inputWrinkles->meanTiltDeg) +
                     " deg on average from the result's surface, and flattened onto it they lose " +
                     formatted("%.1f", 100.0 * report->inputWrinkles->share) +
                     " % of their area: the result's area is the membrane's at the result's resolution, the "
                     "input's includes the wrinkles (lower angle targets keep only a little more of them); "
                     "say which one you report";
            } else {
                m += "; try fewer --iterations or lower angle targets (--min-angle, --max-angle)";
            }
            if (options.coarsen) m += ", a lower --coarsen edge length or no coarsening";
            warnings.push_back({subject, m});
        }
    }
    // The angle targets (a thousandth of a degree of slack for the two angle computations).
    const double slack = 1e-3;
    if (after.triangles > 0 &&
        (!(after.minAngleDeg >= options.targetMinAngleDeg - slack) || !(after.maxAngleDeg <= options.targetMaxAngleDeg + slack))) {
        std::string m = "angles " + formatted("%.2f", after.minAngleDeg) + " to " + formatted("%.2f", after.maxAngleDeg) +
                        " deg miss the target " + formatted("%g", options.targetMinAngleDeg) + " to " +
                        formatted("%g", options.targetMaxAngleDeg) + " deg (" + std::to_string(after.anglesBelow15) +
                        " corners below 15, " + std::to_string(after.anglesAbove150) + " above 150)";
        if (report) m += " after " + std::to_string(report->iterations) + " of " + std::to_string(options.maxIterations) + " iterations";
        if (report && report->intersectionRollbacks > 0)
            m += " (" + std::to_string(report->intersectionRollbacks) +
                 " iterations undone: they pushed the surface through itself)";
        m += "; try more --iterations";
        warnings.push_back({subject, m});
    }
    if (after.selfIntersections > 0)
        warnings.push_back({subject, "the result has " + std::to_string(after.selfIntersections) +
                                         " self-intersecting triangle pairs (the input had " +
                                         std::to_string(before.selfIntersections) +
                                         "): the surface passes through itself there, which tetmesh rejects; "
                                         "repair the input where it does"});
    if (after.genus != before.genus || after.components != before.components)
        warnings.push_back({subject, "the topology changed: genus " + std::to_string(before.genus) + " -> " +
                                         std::to_string(after.genus) + ", components " +
                                         std::to_string(before.components) + " -> " + std::to_string(after.components) +
                                         "; try fewer --iterations" + (options.coarsen ? " or no coarsening" : "")});
    return warnings;
}

} // namespace myomesh

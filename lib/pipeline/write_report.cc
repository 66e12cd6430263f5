#include "pipeline/write_report.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "pipeline/report_figures.h"
#include "pipeline/run_pipeline.h"
#include "skeleton/compare_network.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace myomesh {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

/// The surface name a stage gives its mesh (its --name option), else the stage name.
std::string surfaceName(const json& stage, const json& config)
{
    for (const json& s : config["stages"])
        if (s["name"] == stage["name"] && s["options"].contains("name")) return s["options"]["name"].get<std::string>();
    return stage["name"].get<std::string>();
}

json stageOptions(const json& stage, const json& config)
{
    for (const json& s : config["stages"])
        if (s["name"] == stage["name"]) return s["options"];
    return json::object();
}

json readTruth(const std::string& input)
{
    if (input.empty()) return nullptr;
    return readJsonFile((fs::path(input).parent_path() / "truth.json").string());
}

/// The report's paragraph on the stages skipped for one reason (\p stages, in order; the
/// first is the one whose skip_unless_label failed): what was not found and what numbers that
/// leaves out, so that a missing jSR reads as a finding of the segmentation, not a failure.
std::string skippedParagraph(const std::vector<std::string>& stages, const std::string& reason, const json& manifest)
{
    const json& config = manifest["configuration"];
    json condition = nullptr;
    for (const json& s : config["stages"])
        if (s["name"] == stages.front() && s.contains("skip_unless_label")) condition = s["skip_unless_label"];
    std::string text;
    if (condition.is_null()) {
        text = "**Skipped:** " + reason;
    } else {
        const std::string file = condition["file"], label = std::to_string(condition["label"].get<int>());
        const std::string what = condition.contains("name") ? condition["name"].get<std::string>() : "label " + label;
        bool segmented = false;
        for (const json& s : config["stages"]) segmented |= s.value("output", "") == file && s["command"] == "segment";
        text = std::string(segmented ? "**The segmentation found no " : "**No ") + what + ":** `" + file + "` has no voxel of label " + label;
    }
    text += ", so these stages were skipped:";
    std::vector<std::string> missing;
    auto add = [&](const std::string& item) {
        if (std::find(missing.begin(), missing.end(), item) == missing.end()) missing.push_back(item);
    };
    for (std::size_t i = 0; i < stages.size(); ++i) {
        text += std::string(i ? "," : "") + " `" + stages[i] + "`";
        for (const json& s : manifest["stages"]) {
            if (s["name"] != stages[i]) continue;
            const std::string command = s["command"], name = surfaceName(s, config);
            const json options = stageOptions(s, config);
            if (command == "surface" || command == "improve") {
                add("the " + name + " surface and its volume (against the voxels and the truth)");
                if (name.find("jsr") != std::string::npos) add("the jSR thickness (section 4.2)");
            }
            if (command == "pack" && options.value("shape", "") == "sheet" && options.value("mode", "") == "skeleton")
                add("the jSR thickness (section 4.2)");
            if (command == "tetmesh") add("the tetrahedral mesh");
        }
    }
    text += ".";
    if (!missing.empty()) {
        text += " Not available:";
        for (std::size_t i = 0; i < missing.size(); ++i) text += std::string(i ? ";" : "") + " " + missing[i];
        text += ".";
    }
    return text + "\n\n";
}

double percentDifference(double value, double reference) { return reference != 0.0 ? 100.0 * (value / reference - 1.0) : 0.0; }

std::string fmt(double v, int digits = 4)
{
    char text[64];
    std::snprintf(text, sizeof text, "%.*g", digits, v);
    return text;
}

} // namespace

json pipelineKeyNumbers(const json& manifest, const std::string& runDir)
{
    const json& config = manifest["configuration"];
    json k = json::object();
    json truth = readTruth(manifest.value("input", std::string()));
    json voxel = json::object(), surface = json::object(), tets = nullptr, network = nullptr;
    json thickness = json::object();
    std::string graphFile; // the network's graph, to score against a truth
    for (const json& stage : manifest["stages"]) {
        if (!stage.contains("result") || stage["result"].is_null()) continue;
        const json& r = stage["result"];
        const std::string command = stage["command"];
        if (command == "segment" && r.contains("classes"))
            for (const json& c : r["classes"]) voxel[c["name"].get<std::string>()] = c["volume_nm3"];
        if ((command == "surface" || command == "improve")) {
            const json q = command == "improve" ? r["after"] : r;
            const std::string name = surfaceName(stage, config);
            json entry{{"volume_nm3", q["volume"]}, {"area_nm2", q["area"]}, {"stage", stage["name"]},
                       {"min_angle_deg", q["min_angle_deg"]}, {"max_angle_deg", q["max_angle_deg"]},
                       {"triangles", q["triangles"]}, {"genus", q["genus"]}};
            // What the quality improvement (and coarsening) cost in shape.
            if (command == "improve" && r.contains("departure_nm"))
                entry["departure_from_isosurface_nm"] = r["departure_nm"]["input_to_result"];
            if (command == "improve" && r.contains("slabs")) entry["improved_in_slabs"] = r["slabs"].value("count", 0);
            surface[name] = entry; // improve comes after surface, so the improved mesh wins
            // A surface that is not closed and consistently oriented has no volume (null).
            if (name.find("jsr") != std::string::npos && q["volume"].is_number() && q["area"].get<double>() > 0.0)
                thickness["mesh_2V_over_A_nm"] = 2.0 * q["volume"].get<double>() / q["area"].get<double>();
        }
        // The jSR's half thickness: a sheet packed on a surface skeleton (not a boundary layer).
        if (command == "pack" && r.value("shape", "") == "sheet" && stageOptions(stage, config).value("mode", "") == "skeleton" &&
            r.contains("offset_nm"))
            thickness["skeleton_2x_local_radius_nm"] = 2.0 * r["offset_nm"].get<double>();
        if (command == "tetmesh") tets = r;
        if (command == "skeleton" && r.contains("total_length_nm")) {
            network = r;
            const std::string graph = stageOptions(stage, config).value("graph", std::string());
            if (graph.size() > 1 && graph[0] == '@') graphFile = (fs::path(runDir) / graph.substr(1)).string();
        }
    }
    k["voxel_volumes_nm3"] = voxel;
    k["surfaces"] = surface;
    json skipped = json::object();
    for (const json& stage : manifest["stages"])
        if (stage.contains("skipped")) skipped[stage["name"].get<std::string>()] = stage["skipped"];
    if (!skipped.empty()) k["skipped_stages"] = skipped;
    if (!tets.is_null()) {
        k["tetrahedral"] = {{"tetrahedra", tets.value("tetrahedra", 0)}, {"min_dihedral_deg", tets.value("min_dihedral_deg", 0.0)},
                            {"max_dihedral_deg", tets.value("max_dihedral_deg", 0.0)}, {"regions", tets.value("regions", json::array())},
                            {"markers", tets.value("markers", json::array())}};
        // The smallest angle is one tetrahedron's; how many miss the bound says more.
        const json smoothing = tets.value("smoothing", json::object());
        if (smoothing.value("bound_deg", 0.0) > 0 && smoothing.contains("remaining_below")) {
            k["tetrahedral"]["min_dihedral_bound_deg"] = smoothing["bound_deg"];
            k["tetrahedral"]["tetrahedra_below_bound"] = smoothing["remaining_below"];
        }
        if (tets.contains("slabs")) k["tetrahedral"]["slabs"] = tets["slabs"].value("count", 0);
    }
    if (!thickness.empty()) k["jsr_thickness_nm"] = thickness;
    if (!network.is_null()) {
        k["network"] = {{"total_length_nm", network["total_length_nm"]},
                        {"branches", network.value("branches", 0)},
                        {"mean_branch_length_nm", network.value("mean_branch_length_nm", 0.0)},
                        {"median_branch_length_nm", network.value("median_branch_length_nm", 0.0)},
                        {"orientation_fractions_percent", network.value("orientation_fractions_percent", json::object())}};
    }
    // Against the phantom's truth.
    if (!truth.is_null()) {
        json t = json::object();
        if (truth.contains("classes"))
            for (const json& c : truth["classes"]) {
                const std::string name = c["name"];
                json row{{"truth_volume_nm3", c["volume_nm3"]}};
                if (voxel.contains(name)) {
                    row["voxel_volume_nm3"] = voxel[name];
                    row["voxel_vs_truth_percent"] = percentDifference(voxel[name].get<double>(), c["volume_nm3"].get<double>());
                }
                if (surface.contains(name) && surface[name]["volume_nm3"].is_number()) {
                    row["mesh_volume_nm3"] = surface[name]["volume_nm3"];
                    row["mesh_vs_truth_percent"] = percentDifference(surface[name]["volume_nm3"].get<double>(), c["volume_nm3"].get<double>());
                    if (voxel.contains(name))
                        row["mesh_vs_voxel_percent"] = percentDifference(surface[name]["volume_nm3"].get<double>(), voxel[name].get<double>());
                }
                if (row.size() > 1) t[name] = row;
            }
        if (truth.contains("jsr_thickness_nm") && !thickness.empty()) {
            t["jsr_thickness_nm"] = {{"truth", truth["jsr_thickness_nm"]}, {"estimates", thickness}};
        }
        if (truth.contains("total_length_nm") && !network.is_null()) {
            t["total_length_nm"] = {{"truth", truth["total_length_nm"]}, {"measured", network["total_length_nm"]},
                                    {"difference_percent", percentDifference(network["total_length_nm"].get<double>(),
                                                                             truth["total_length_nm"].get<double>())}};
        }
        // The network against the truth's tubes (compare-network at its default tolerance).
        if (truth.contains("segments") && !graphFile.empty() && fs::exists(graphFile)) {
            const std::string truthFile = (fs::path(manifest.value("input", std::string())).parent_path() / "truth.json").string();
            t["network"] = networkComparisonJson(compareNetworks(readNetwork(graphFile), networkFromJson(truth, truthFile)));
        }
        k["against_truth"] = t;
    }
    return k;
}

std::string writePipelineReport(const json& manifest, const std::string& runDir, const std::vector<ReportFigure>* figures)
{
    const json k = manifest.contains("key_numbers") ? manifest["key_numbers"] : pipelineKeyNumbers(manifest, runDir);
    std::ostringstream md;
    const json& config = manifest["configuration"];
    md << "# myomesh run report\n\n";
    md << "- myomesh " << manifest.value("myomesh_version", std::string()) << "; `" << manifest.value("command", std::string()) << "`\n";
    if (config.contains("preset")) md << "- preset: **" << config["preset"].get<std::string>() << "**\n";
    if (manifest.contains("input"))
        md << "- input: `" << manifest["input"].get<std::string>() << "` (FNV-1a 64 checksum " << manifest.value("input_checksum_fnv1a64", "")
           << ")\n";
    md << "- started " << manifest.value("started", "") << ", " << fmt(manifest.value("seconds", 0.0), 3) << " s in all\n\n";

    if (manifest.contains("failed_stage"))
        md << "**The run stopped at stage `" << manifest["failed_stage"]["name"].get<std::string>() << "`:** "
           << manifest["failed_stage"]["error"].get<std::string>() << " (log: `" << manifest["failed_stage"]["log"].get<std::string>()
           << "`). The numbers below are those of the stages before it.\n\n";
    {
        std::vector<std::pair<std::string, std::vector<std::string>>> skipped; // reason, stages
        for (const json& s : manifest["stages"]) {
            if (!s.contains("skipped")) continue;
            const std::string reason = s["skipped"];
            auto group = std::find_if(skipped.begin(), skipped.end(), [&](const auto& g) { return g.first == reason; });
            if (group == skipped.end()) group = skipped.insert(skipped.end(), {reason, {}});
            group->second.push_back(s["name"]);
        }
        for (const auto& [reason, stages] : skipped) md << skippedParagraph(stages, reason, manifest);
        for (const json& s : manifest["stages"])
            if (s.contains("dropped_inputs")) {
                md << "Stage `" << s["name"].get<std::string>() << "` ran without";
                for (const json& f : s["dropped_inputs"]) md << " `" << f.get<std::string>() << "`";
                md << " (made by a skipped stage).\n\n";
            }
    }
    // Doubtful results first: a number below that a warning questions must not be read alone.
    {
        const json warnings = manifest.value("warnings", json::array());
        md << "## Warnings\n\n";
        if (warnings.empty()) md << "None: every stage's plausibility checks passed.\n\n";
        for (const json& w : warnings)
            md << "- **" << w.value("stage", "") << "** (" << w.value("subject", "") << "): " << w.value("message", "") << "\n";
        if (!warnings.empty()) md << "\n";
    }
    const std::vector<ReportFigure> drawn = figures ? std::vector<ReportFigure>() : writeReportFigures(manifest, runDir);
    for (const ReportFigure& f : figures ? *figures : drawn) md << "![" << f.caption << "](" << f.file << ")\n\n*" << f.caption << "*\n\n";

    if (k.contains("against_truth") && !k["against_truth"].empty()) {
        md << "## Against the phantom's truth\n\n";
        const json& t = k["against_truth"];
        bool header = false;
        for (const auto& [name, row] : t.items()) {
            if (!row.contains("truth_volume_nm3")) continue;
            if (!header) {
                md << "| class | truth (nm³) | voxels (nm³) | voxels vs truth | mesh (nm³) | mesh vs truth | mesh vs voxels |\n|---|---|---|---|---|---|---|\n";
                header = true;
            }
            auto cell = [&](const char* key, bool percent) {
                if (!row.contains(key)) return std::string("–");
                const double v = row[key].get<double>();
                return percent ? (v >= 0 ? "+" : "") + fmt(v, 3) + " %" : fmt(v, 6);
            };
            md << "| " << name << " | " << cell("truth_volume_nm3", false) << " | " << cell("voxel_volume_nm3", false) << " | "
               << cell("voxel_vs_truth_percent", true) << " | " << cell("mesh_volume_nm3", false) << " | "
               << cell("mesh_vs_truth_percent", true) << " | " << cell("mesh_vs_voxel_percent", true) << " |\n";
        }
        if (header) md << "\n";
        if (t.contains("jsr_thickness_nm")) {
            md << "jSR thickness (section 4.2): truth " << fmt(t["jsr_thickness_nm"]["truth"].get<double>()) << " nm";
            for (const auto& [name, v] : t["jsr_thickness_nm"]["estimates"].items()) md << "; " << name << " " << fmt(v.get<double>()) << " nm";
            md << "\n\n";
        }
        if (t.contains("total_length_nm"))
            md << "Total network length (section 4.3): truth " << fmt(t["total_length_nm"]["truth"].get<double>(), 6) << " nm, measured "
               << fmt(t["total_length_nm"]["measured"].get<double>(), 6) << " nm (" << fmt(t["total_length_nm"]["difference_percent"].get<double>(), 3)
               << " %)\n\n";
        if (t.contains("network")) {
            const json& c = t["network"];
            const json &sk = c["skeleton"], &ref = c["reference"];
            auto f = [&](const json& v, int digits = 4) { return fmt(v.get<double>(), digits); };
            md << "Network against the truth (`compare-network`, " << f(c["tolerance_nm"]) << " nm): length recall "
               << f(c["length_recall"], 3) << ", precision " << f(c["length_precision"], 3) << ".\n\n"
               << "| | skeleton | truth |\n|---|---|---|\n"
               << "| branches | " << sk["branches"] << " | " << ref["branches"] << " |\n"
               << "| tips (matched) | " << sk["tips"] << " (" << c["tips_matched"] << ") | " << ref["tips"] << " |\n"
               << "| junctions (matched) | " << sk["junctions"] << " (" << c["junctions_matched"] << ") | " << ref["junctions"] << " |\n"
               << "| total length (nm) | " << f(sk["total_length_nm"], 6) << " | " << f(ref["total_length_nm"], 6) << " |\n"
               << "| mean / median branch length (nm) | " << f(sk["mean_branch_length_nm"]) << " / " << f(sk["median_branch_length_nm"])
               << " | " << f(ref["mean_branch_length_nm"]) << " / " << f(ref["median_branch_length_nm"]) << " |\n"
               << "| orientation 0-30 / 30-60 / 60-90 deg (% of length) | " << f(sk["orientation_percent"]["0-30"], 3) << " / "
               << f(sk["orientation_percent"]["30-60"], 3) << " / " << f(sk["orientation_percent"]["60-90"], 3) << " | "
               << f(ref["orientation_percent"]["0-30"], 3) << " / " << f(ref["orientation_percent"]["30-60"], 3) << " / "
               << f(ref["orientation_percent"]["60-90"], 3) << " |\n"
               << "| Betti numbers [b0, b1] | " << sk["betti"].dump() << " | " << ref["betti"].dump() << " |\n\n"
               << "Branch lengths: Wasserstein distance " << f(c["length_wasserstein_nm"]) << " nm, Kolmogorov-Smirnov "
               << f(c["length_kolmogorov_smirnov"], 3) << ".\n\n";
        }
    }
    if (!k["voxel_volumes_nm3"].empty() || !k["surfaces"].empty()) {
        md << "## Volumes (section 4.1)\n\n| object | voxel volume (nm³) | surface volume (nm³) | surface area (nm²) | triangles | angles (deg) | genus | "
              "departure from the isosurface, mean / max (nm) |\n|---|---|---|---|---|---|---|---|\n";
        json names = json::object();
        for (const auto& [n, v] : k["voxel_volumes_nm3"].items()) names[n] = true;
        for (const auto& [n, v] : k["surfaces"].items()) names[n] = true;
        for (const auto& [n, unused] : names.items()) {
            md << "| " << n << " | " << (k["voxel_volumes_nm3"].contains(n) ? fmt(k["voxel_volumes_nm3"][n].get<double>(), 6) : "–") << " | ";
            if (k["surfaces"].contains(n)) {
                const json& s = k["surfaces"][n];
                md << (s["volume_nm3"].is_number() ? fmt(s["volume_nm3"].get<double>(), 6) : std::string("n/a")) << " | " << fmt(s["area_nm2"].get<double>(), 6) << " | " << s["triangles"] << " | "
                   << fmt(s["min_angle_deg"].get<double>(), 3) << " to " << fmt(s["max_angle_deg"].get<double>(), 3) << " | " << s["genus"] << " | ";
                if (s.contains("departure_from_isosurface_nm"))
                    md << fmt(s["departure_from_isosurface_nm"]["mean"].get<double>(), 3) << " / "
                       << fmt(s["departure_from_isosurface_nm"]["max"].get<double>(), 3) << " |\n";
                else
                    md << "– |\n";
            } else {
                md << "– | – | – | – | – | – |\n";
            }
        }
        for (const auto& [n, s] : k["surfaces"].items())
            if (s.contains("improved_in_slabs"))
                md << "\n" << n << " was improved in " << s["improved_in_slabs"]
                   << " slabs and the windows around their cuts (docs/meshing.md, \"Slabs\"): the surface is too large for one "
                      "half-edge mesh.\n";
        md << "\n";
    }
    if (k.contains("tetrahedral")) {
        const json& t = k["tetrahedral"];
        md << "## Tetrahedral mesh\n\n" << t["tetrahedra"] << " tetrahedra; dihedral angles " << fmt(t["min_dihedral_deg"].get<double>(), 3)
           << " to " << fmt(t["max_dihedral_deg"].get<double>(), 3) << " degrees";
        if (t.contains("tetrahedra_below_bound"))
            md << "; " << t["tetrahedra_below_bound"] << " tetrahedra with an angle below the " << fmt(t["min_dihedral_bound_deg"].get<double>())
               << "-degree bound (TetGen cannot refine against the kept surfaces"
               << (t.contains("slabs") ? " and, meshing in slabs, against the cut faces a second slab keeps" : "") << ")";
        if (t.contains("slabs"))
            md << "; meshed in " << t["slabs"] << " slabs, two TetGen runs at a time (docs/tetmesh.md: the volume differs from one run's by the vertices moved off the cuts)";
        // The names are those the mesh files carry (MSH physical names, VTU field data, MDL
        // objects); a solver's boundary conditions refer to the numbers.
        md << ".\n\n| region | name | tetrahedra | volume (nm³) |\n|---|---|---|---|\n";
        for (const json& r : t["regions"])
            md << "| " << r.value("id", 0) << " | " << r.value("name", std::string("–")) << " | " << r.value("tetrahedra", 0) << " | "
               << fmt(r.value("volume", 0.0), 6) << " |\n";
        if (!t.value("markers", json::array()).empty()) {
            md << "\n| face marker | name | faces |\n|---|---|---|\n";
            for (const json& m : t["markers"])
                md << "| " << m.value("id", 0) << " | " << m.value("name", std::string("–")) << " | " << m.value("faces", 0) << " |\n";
        }
        md << "\n";
    }
    if (k.contains("jsr_thickness_nm")) {
        md << "## jSR thickness (section 4.2)\n\n";
        for (const auto& [name, v] : k["jsr_thickness_nm"].items()) md << "- " << name << ": " << fmt(v.get<double>()) << " nm\n";
        md << "\n";
    }
    if (k.contains("network")) {
        const json& n = k["network"];
        md << "## Network (section 4.3)\n\n- total length " << fmt(n["total_length_nm"].get<double>(), 6) << " nm in " << n["branches"]
           << " branches\n- branch length: mean " << fmt(n["mean_branch_length_nm"].get<double>()) << " nm, median "
           << fmt(n["median_branch_length_nm"].get<double>()) << " nm\n";
        for (const auto& [bin, v] : n["orientation_fractions_percent"].items())
            md << "- orientation " << bin << " degrees to the long axis: " << fmt(v.get<double>(), 3) << " % of the length\n";
        md << "\n";
    }
    // CPU seconds over wall seconds shows how many cores a stage kept busy.
    md << "## Stages\n\n| stage | command | seconds | CPU seconds | peak memory (MiB) | output |\n|---|---|---|---|---|---|\n";
    double stageSeconds = 0.0, stageCpuSeconds = 0.0; // of the stages whose CPU time is known
    for (const json& s : manifest["stages"]) {
        md << "| " << s["name"].get<std::string>() << " | " << s["command"].get<std::string>() << " | ";
        if (s.contains("skipped")) {
            md << "– | – | – | skipped |\n";
            continue;
        }
        const bool cpuKnown = s.contains("cpu_seconds");
        if (cpuKnown) {
            stageSeconds += s.value("seconds", 0.0);
            stageCpuSeconds += s["cpu_seconds"].get<double>();
        }
        md << fmt(s.value("seconds", 0.0), 3) << " | " << (cpuKnown ? fmt(s["cpu_seconds"].get<double>(), 3) : "–") << " | "
           << fmt(s.value("peak_memory_mib", 0.0), 4) << " | " << (s.contains("error") ? "failed" : s.value("output", std::string()))
           << " |\n";
    }
    if (stageSeconds > 0.0)
        md << "\nThe stages above took " << fmt(stageSeconds, 4) << " s and " << fmt(stageCpuSeconds, 4) << " s of CPU time: "
           << fmt(stageCpuSeconds / stageSeconds, 3) << " cores busy on average.\n";
    md << "\nEvery stage's command line, result and log are in `manifest.json`, `<stage>.json` and `<stage>.log`; "
          "rerun one with `myomesh run ... --stage NAME`.\n";
    // Histograms the stages wrote.
    for (const char* file : {"network_orientation.svg", "network_length.svg"})
        if (fs::exists(fs::path(runDir) / file)) md << "\n![" << file << "](" << file << ")\n";

    const std::string path = runDir + "/report.md";
    writeFileAtomically(path, md.str());
    return path;
}

} // namespace myomesh

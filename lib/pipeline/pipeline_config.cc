#include "pipeline/pipeline_config.h"

#include "core/error.h"

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace myomesh {

using nlohmann::json;

const std::vector<std::string>& pipelineCommands()
{
    static const std::vector<std::string> commands = {"enhance", "bilateral", "diffuse", "preprocess", "seeds", "segment",
                                                      "skeleton", "pack",     "density", "surface",    "improve", "quality",
                                                      "tetmesh",  "convert", "voxelize"};
    return commands;
}

namespace {

std::string optionValue(const json& value, const std::string& key)
{
    if (value.is_string()) return value.get<std::string>();
    if (value.is_number_integer()) return std::to_string(value.get<long long>());
    if (value.is_number()) {
        std::ostringstream s;
        s.precision(17);
        s << value.get<double>();
        return s.str();
    }
    if (value.is_array()) {
        std::string joined;
        for (std::size_t i = 0; i < value.size(); ++i) {
            if (value[i].is_array() || value[i].is_object() || value[i].is_boolean() || value[i].is_null())
                throw Error(key + "[" + std::to_string(i) + "]", "expected a number or a string");
            joined += (i ? "," : "") + optionValue(value[i], key);
        }
        return joined;
    }
    throw Error(key, "expected a number, a string, a boolean or a list");
}

bool isRunFile(const std::string& s) { return !s.empty() && s != "$input" && s[0] != '/'; }

bool isOutputPrefixOption(const std::string& key) { return key == "histograms" || key == "histogram"; }

/// Whether a relative path stays inside the run folder (no absolute path, no way up).
bool staysInRunFolder(const std::string& path)
{
    const std::filesystem::path p(path);
    if (p.empty() || p.is_absolute() || p.has_root_name() || p.has_root_directory()) return false;
    const std::filesystem::path normal = p.lexically_normal();
    return normal.empty() || *normal.begin() != "..";
}

/// Every file a stage writes stays in the run folder: the options that name outputs must be
/// "@file" there, and the stage's output is given by "output", not by an option. \p where
/// names the stage's key for the errors ("config.json: stages[2]", or "--set").
void checkStageWritesInRunFolder(const StageSpec& stage, const std::string& where)
{
    for (const auto& [key, value] : stage.options.items()) {
        const std::string at = where + ".options." + key;
        if (key == "o" || key == "output" || key == "out")
            throw Error(at, "the stage's output file is its \"output\" (a file name in the run folder), not an option");
        if (!isOutputOption(key) || value.is_boolean()) continue;
        const std::string text = value.is_string() ? value.get<std::string>() : value.dump();
        if (!value.is_string() || text.size() < 2 || text[0] != '@')
            throw Error(at, "'" + text + "': the stage writes this file, so it must be in the run folder, written \"@" +
                                (isOutputPrefixOption(key) ? std::string("prefix_") : std::string("file")) + "\"");
        if (!staysInRunFolder(text.substr(1)))
            throw Error(at, "'" + text + "' is outside the run folder: every file a stage writes must stay in it");
        if (!isOutputPrefixOption(key) && text.back() == '/') throw Error(at, "'" + text + "': expected a file name, not a folder");
    }
}

/// A stage's "skip_unless_label" object; \p where is its key for the errors.
SkipUnlessLabel parseSkipUnlessLabel(const json& j, const std::string& where, const std::set<std::string>& produced)
{
    if (!j.is_object()) throw Error(where, "expected an object {\"file\": \"labels.vdb\", \"label\": 2, \"name\": \"jsr\"}");
    for (const auto& [key, value] : j.items())
        if (key != "file" && key != "label" && key != "name") throw Error(where + "." + key, "unknown key (expected file, label, name)");
    SkipUnlessLabel c;
    if (!j.contains("file") || !j["file"].is_string() || j["file"].get<std::string>().empty())
        throw Error(where + ".file", "expected the label file's name (a file an earlier stage makes)");
    c.file = j["file"].get<std::string>();
    if (!isRunFile(c.file) || !produced.count(c.file))
        throw Error(where + ".file", "'" + c.file + "' is made by no earlier stage");
    if (!j.contains("label") || !j["label"].is_number_integer()) throw Error(where + ".label", "expected an integer label");
    // Read wide and range-checked: get<int>() would truncate 99999999999 to 1215752191.
    const long long label = j["label"].is_number_unsigned() && j["label"].get<unsigned long long>() > 1ull << 62
                                ? std::numeric_limits<long long>::max()
                                : j["label"].get<long long>();
    if (label < std::numeric_limits<int>::min() || label > std::numeric_limits<int>::max())
        throw Error(where + ".label", std::to_string(label) + " is beyond the int32 labels a label grid holds");
    c.label = int(label);
    if (j.contains("name")) {
        if (!j["name"].is_string()) throw Error(where + ".name", "expected a string (what the label is, for the messages)");
        c.name = j["name"].get<std::string>();
    }
    return c;
}

} // namespace

bool isOptionalInput(const std::string& input) { return !input.empty() && input[0] == '?'; }

std::string inputFile(const std::string& input) { return isOptionalInput(input) ? input.substr(1) : input; }

PipelineConfig parsePipelineConfig(const json& config, const std::string& subject)
{
    if (!config.is_object()) throw Error(subject, "the configuration must be a JSON object");
    for (const auto& [key, value] : config.items())
        if (key != "input" && key != "stages" && key != "preset" && key != "description" && key != "input_voxel_size_nm")
            throw Error(subject, "unknown key '" + key + "' (expected input, input_voxel_size_nm, stages, preset, description)");
    PipelineConfig p;
    if (config.contains("input")) {
        if (!config["input"].is_string()) throw Error(subject + ": input", "expected a file name");
        p.input = config["input"].get<std::string>();
    }
    if (config.contains("input_voxel_size_nm")) {
        const json& v = config["input_voxel_size_nm"];
        if (!v.is_array() || (v.size() != 1 && v.size() != 3))
            throw Error(subject + ": input_voxel_size_nm", "expected [x, y, z] or [size] in nm");
        for (const json& x : v) {
            if (!x.is_number() || !(x.get<double>() > 0.0)) throw Error(subject + ": input_voxel_size_nm", "expected positive numbers");
            p.inputVoxelSizeNm.push_back(x.get<double>());
        }
    }
    if (config.contains("preset")) p.preset = config["preset"].is_string() ? config["preset"].get<std::string>() : "";
    if (!config.contains("stages")) throw Error(subject + ": stages", "missing: list the stages to run");
    const json& stages = config["stages"];
    if (!stages.is_array() || stages.empty()) throw Error(subject + ": stages", "expected a non-empty list");
    std::set<std::string> names, produced;
    for (std::size_t i = 0; i < stages.size(); ++i) {
        const std::string where = subject + ": stages[" + std::to_string(i) + "]";
        const json& s = stages[i];
        if (!s.is_object()) throw Error(where, "expected an object");
        for (const auto& [key, value] : s.items())
            if (key != "name" && key != "command" && key != "inputs" && key != "output" && key != "options" && key != "skip_unless_label")
                throw Error(where + "." + key, "unknown key (expected name, command, inputs, output, options, skip_unless_label)");
        StageSpec stage;
        if (!s.contains("command") || !s["command"].is_string()) throw Error(where + ".command", "missing: the myomesh subcommand to run");
        stage.command = s["command"].get<std::string>();
        const auto& known = pipelineCommands();
        if (std::find(known.begin(), known.end(), stage.command) == known.end())
            throw Error(where + ".command", "unknown stage '" + stage.command + "'");
        stage.name = s.contains("name") ? (s["name"].is_string() ? s["name"].get<std::string>() : "") : stage.command;
        if (stage.name.empty()) throw Error(where + ".name", "expected a non-empty string");
        if (!names.insert(stage.name).second) throw Error(where + ".name", "'" + stage.name + "' is used by an earlier stage");
        if (s.contains("inputs")) {
            const json& in = s["inputs"];
            if (!in.is_array()) throw Error(where + ".inputs", "expected a list of files");
            for (std::size_t k = 0; k < in.size(); ++k) {
                const std::string at = where + ".inputs[" + std::to_string(k) + "]";
                if (!in[k].is_string()) throw Error(at, "expected a file name");
                const std::string f = in[k].get<std::string>();
                // Only a file of the run folder can be left out, because only a stage can be skipped.
                if (isOptionalInput(f) && !isRunFile(inputFile(f)))
                    throw Error(at, "'" + f + "': only a file an earlier stage makes can be optional (\"?file\")");
                stage.inputs.push_back(f);
            }
        }
        if (stage.inputs.empty()) throw Error(where + ".inputs", "missing: the stage's input files");
        if (s.contains("output")) {
            if (!s["output"].is_string() || s["output"].get<std::string>().empty()) throw Error(where + ".output", "expected a file name");
            stage.output = s["output"].get<std::string>();
            if (stage.output.find('/') != std::string::npos) throw Error(where + ".output", "must be a file name in the run folder");
        } else if (stage.command != "quality") {
            throw Error(where + ".output", "missing: the file the stage writes");
        }
        if (s.contains("options")) {
            if (!s["options"].is_object()) throw Error(where + ".options", "expected an object of option: value");
            stage.options = s["options"];
            for (const auto& [key, value] : stage.options.items()) {
                if (!value.is_boolean()) optionValue(value, where + ".options." + key);
                if (key.empty() || key[0] == '-') throw Error(where + ".options." + key, "write option names without dashes");
            }
        }
        checkStageWritesInRunFolder(stage, where);
        if (s.contains("skip_unless_label")) stage.skipUnlessLabel = parseSkipUnlessLabel(s["skip_unless_label"], where + ".skip_unless_label", produced);
        for (const std::string& f : stageInputFiles(stage))
            if (!produced.count(f))
                throw Error(where + ".inputs", "'" + f + "' is made by no earlier stage (use \"$input\" for the pipeline's input)");
        for (const std::string& f : stage.inputs)
            if (f == "$input" && p.input.empty()) throw Error(subject + ": input", "missing: the stages read \"$input\"");
        for (const auto& [key, value] : stage.options.items())
            if (value == "$input" && p.input.empty()) throw Error(subject + ": input", "missing: the stages read \"$input\"");
        if (!stage.output.empty()) produced.insert(stage.output);
        p.stages.push_back(std::move(stage));
    }
    return p;
}

PipelineConfig readPipelineConfig(const std::string& path)
{
    std::ifstream in(path);
    if (!in) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    json j;
    try {
        j = json::parse(in); // the whole file: text after the JSON value is an error
    } catch (const json::exception& e) {
        throw Error(path, std::string("not valid JSON: ") + e.what());
    }
    return parsePipelineConfig(j, path);
}

namespace {

StageSpec stage(std::string name, std::string command, std::vector<std::string> inputs, std::string output, json options = json::object())
{
    return {std::move(name), std::move(command), std::move(inputs), std::move(output), std::move(options), std::nullopt};
}

StageSpec skipUnlessLabel(StageSpec s, SkipUnlessLabel condition)
{
    s.skipUnlessLabel = std::move(condition);
    return s;
}

} // namespace

PipelineConfig presetPipeline(const std::string& preset, const std::string& input)
{
    PipelineConfig p;
    p.input = input;
    p.preset = preset;
    if (preset == "em-dyad") {
        p.stages = {
            stage("preprocess", "preprocess", {"$input"}, "preprocessed.vdb"),
            // The thresholds are fitted to the input as read: the pre-processed image's edges are
            // not where the tomogram's are (docs/segmentation.md).
            stage("segment", "segment", {"preprocessed.vdb"}, "labels.vdb", {{"preset", "em-dyad"}, {"fit-image", "$input"}}),
            stage("ttubule_pack", "pack", {"labels.vdb"}, "ttubule.pqr", {{"mode", "boundary"}, {"label", 1}, {"depth", 2}, {"radius", 1}}),
            // A segmentation without a jSR (light microscopy's 59 nm voxels cannot resolve a 16 nm
            // sheet) skips the jSR stages, as they all read this one's files, and tetmesh meshes
            // the T-tubule alone.
            skipUnlessLabel(stage("jsr_skeleton", "skeleton", {"labels.vdb"}, "jsr_skeleton.vdb", {{"mode", "surface"}, {"label", 2}}),
                            {"labels.vdb", 2, "jsr"}),
            stage("jsr_pack", "pack", {"jsr_skeleton.vdb"}, "jsr.pqr",
                  {{"mode", "skeleton"}, {"shape", "sheet"}, {"mask", "@labels.vdb"}, {"label", 2}}),
            stage("ttubule_density", "density", {"ttubule.pqr"}, "ttubule_density.vdb", {{"fit-to", "@labels.vdb"}, {"label", 1}}),
            stage("jsr_density", "density", {"jsr.pqr"}, "jsr_density.vdb", {{"fit-to", "@labels.vdb"}, {"label", 2}}),
            // The improve stages count their input's self-intersections (beside their work): the
            // surface stages skip that count. Each surface's genus is checked against its class's
            // tunnels in the segmentation (a warning when the model closed or opened some).
            stage("ttubule_surface", "surface", {"ttubule_density.vdb"}, "ttubule_surface.ply",
                  {{"name", "ttubule"}, {"no-self-intersections", true}, {"mask", "@labels.vdb"}, {"mask-label", 1}}),
            // Coarsening flat regions to twice the isosurface's mean edge keeps the volume
            // (0.01 %) and the angles and halves TetGen's work: 200 k tetrahedra instead of 325 k.
            stage("ttubule_improve", "improve", {"ttubule_surface.ply"}, "ttubule.off",
                  {{"name", "ttubule"}, {"min-iterations", 3}, {"iterations", 4}, {"coarsen", 0.0}}),
            // Where the segmented jSR touches the T-tubule the two blob models overlap; the jSR
            // density fades out near the T-tubule's surface so that TetGen gets them apart.
            stage("jsr_surface", "surface", {"jsr_density.vdb"}, "jsr_surface.ply",
                  {{"name", "jsr"}, {"outside", "@ttubule.off"}, {"no-self-intersections", true}, {"mask", "@labels.vdb"}, {"mask-label", 2}}),
            stage("jsr_improve", "improve", {"jsr_surface.ply"}, "jsr.off",
                  {{"name", "jsr"}, {"min-iterations", 3}, {"iterations", 4}, {"coarsen", 0.0}}),
            stage("ttubule_mdl", "convert", {"ttubule.off"}, "ttubule.mdl", {{"name", "ttubule"}}),
            stage("jsr_mdl", "convert", {"jsr.off"}, "jsr.mdl", {{"name", "jsr"}}),
            // Fig. 4H: cytosol between the bounding sphere and the membranes, the T-tubule lumen
            // left empty. The improved surfaces are kept as they are (TetGen -Y): the volume
            // mesh's membranes are the MDL's triangles, and TetGen, which otherwise splits the
            // surfaces 2-3x to meet its quality bound next to them, does a third of the work.
            // With -Y a 5 degree bound leaves slivers against the surfaces (1.7 degrees on the
            // phantom); 10 degrees gives 10.0-164 degrees in 94 k tetrahedra.
            stage("tetmesh", "tetmesh", {"ttubule.off", "?jsr.off"}, "dyad.vtu",
                  {{"bound-sphere", 2.0}, {"hole", 1}, {"preserve-surface", true}, {"min-dihedral", 10.0}}),
        };
    } else if (preset == "lm-network") {
        p.stages = {
            stage("preprocess", "preprocess", {"$input"}, "preprocessed.vdb"),
            stage("segment", "segment", {"preprocessed.vdb"}, "labels.vdb", {{"auto-seeds", true}, {"classes", "background,ttubule"}}),
            stage("skeleton", "skeleton", {"labels.vdb"}, "skeleton.vdb",
                  {{"mode", "curve"}, {"label", 2}, {"graph", "@graph.json"}, {"branches", "@branches.csv"}, {"histograms", "@network_"}}),
            // Spheres of 59 nm (one voxel of the paper's stack) whatever the input's voxel size:
            // the 250 nm tube model does not depend on the microscope's sampling (with 3.5 nm EM
            // voxels, r0 = 1 voxel would put the isovalue of eq. 5 below the smallest double).
            stage("pack", "pack", {"skeleton.vdb"}, "network.pqr",
                  {{"mode", "skeleton"}, {"shape", "line"}, {"offset", 125.0}, {"spacing", 30.0}, {"radius-nm", 59.0}}),
            // 40 nm voxels: a 250 nm tube is 6 voxels across (at 59 nm its volume is 2-3 % short).
            stage("density", "density", {"network.pqr"}, "network_density.vdb", {{"voxel-size", 40.0}}),
            // improve counts the isosurface's self-intersections beside its iterations (see em-dyad).
            stage("surface", "surface", {"network_density.vdb"}, "network_surface.ply",
                  {{"name", "ttubule"}, {"no-self-intersections", true}, {"mask", "@labels.vdb"}, {"mask-label", 2}}),
            // Coarsening to edges of up to 150 nm where the surface bends by at most 25 degrees
            // (each collapse departs at most 15 nm from the faces it replaces) cuts the paper-sized
            // network's triangles 4.2x and TetGen's time by a third: volume -6e-5, area +0.75 %, mean
            // departure from the isosurface 2.2 nm, largest 16 nm, a quarter of a 59 nm voxel.
            // With 100 nm: 2.8x, area +0.37 %, largest departure 10 nm (docs/pipeline.md).
            // Above 8 M triangles (a cell's network has 55 M) it works slab by slab, so that its
            // memory follows a slab of 4 M triangles, not the whole surface.
            stage("improve", "improve", {"network_surface.ply"}, "network.off",
                  {{"name", "ttubule"}, {"min-iterations", 3}, {"iterations", 6}, {"coarsen", 150.0}, {"coarsen-flatness", 25.0},
                   {"slabs", 0}}),
            stage("mdl", "convert", {"network.off"}, "network.mdl", {{"name", "ttubule"}}),
            // Section 3.2 / Fig. 4G-H: tetrahedra between the bounding sphere and the network, the
            // tubes empty; the improved surface kept as it is (see em-dyad). Above 1 M triangles
            // (four times the paper-sized network's) TetGen runs in slabs, two at a time, so
            // that a whole cell's network (about 50 M tetrahedra) needs gigabytes, not 34 GB.
            stage("tetmesh", "tetmesh", {"network.off"}, "network.vtu",
                  {{"bound-sphere", 1.5}, {"hole", 1}, {"preserve-surface", true}, {"min-dihedral", 10.0}, {"slabs", 0}}),
        };
    } else {
        throw Error("--preset", "unknown preset '" + preset + "' (em-dyad or lm-network)");
    }
    return p;
}

void setStageOptions(PipelineConfig& config, const std::vector<std::string>& assignments)
{
    for (const std::string& a : assignments) {
        const std::size_t dot = a.find('.'), eq = a.find('=');
        if (dot == std::string::npos || eq == std::string::npos || dot > eq || dot == 0 || eq == dot + 1)
            throw Error("--set", "'" + a + "': expected STAGE.OPTION=VALUE, e.g. preprocess.rate=0");
        const std::string stageName = a.substr(0, dot), key = a.substr(dot + 1, eq - dot - 1), text = a.substr(eq + 1);
        auto stage = std::find_if(config.stages.begin(), config.stages.end(),
                                  [&](const StageSpec& st) { return st.name == stageName; });
        if (stage == config.stages.end()) {
            std::string names;
            for (const StageSpec& st : config.stages) names += (names.empty() ? "" : ", ") + st.name;
            throw Error("--set", "'" + a + "': no stage '" + stageName + "' (stages: " + names + ")");
        }
        json value = json::parse(text, nullptr, false);
        if (value.is_discarded() || !(value.is_number() || value.is_boolean() || value.is_null())) value = text;
        if (value.is_null()) stage->options.erase(key);
        else stage->options[key] = value;
        checkStageWritesInRunFolder(*stage, "--set " + stageName);
    }
}

json pipelineConfigJson(const PipelineConfig& config)
{
    json j;
    j["input"] = config.input;
    if (!config.inputVoxelSizeNm.empty()) j["input_voxel_size_nm"] = config.inputVoxelSizeNm;
    if (!config.preset.empty()) j["preset"] = config.preset;
    j["stages"] = json::array();
    for (const StageSpec& s : config.stages) {
        json st{{"name", s.name}, {"command", s.command}, {"inputs", s.inputs}, {"options", s.options}};
        if (!s.output.empty()) st["output"] = s.output;
        if (s.skipUnlessLabel) {
            st["skip_unless_label"] = {{"file", s.skipUnlessLabel->file}, {"label", s.skipUnlessLabel->label}};
            if (!s.skipUnlessLabel->name.empty()) st["skip_unless_label"]["name"] = s.skipUnlessLabel->name;
        }
        j["stages"].push_back(st);
    }
    return j;
}

std::vector<std::string> stageArguments(const StageSpec& stage, const PipelineConfig& config, const std::string& runDir)
{
    auto resolve = [&](const std::string& f) {
        if (f == "$input") return config.input;
        return isRunFile(f) ? runDir + "/" + f : f;
    };
    std::vector<std::string> args;
    for (const std::string& f : stage.inputs) args.push_back(resolve(inputFile(f)));
    if (!stage.output.empty()) {
        if (stage.command != "convert") args.push_back("-o"); // convert IN OUT
        args.push_back(runDir + "/" + stage.output);
    }
    bool readsInput = std::find(stage.inputs.begin(), stage.inputs.end(), "$input") != stage.inputs.end();
    for (const auto& [key, value] : stage.options.items()) readsInput = readsInput || value == "$input";
    if (readsInput && !config.inputVoxelSizeNm.empty() && !stage.options.contains("voxel-size")) {
        args.push_back("--voxel-size");
        args.push_back(optionValue(json(config.inputVoxelSizeNm), "input_voxel_size_nm"));
    }
    for (const auto& [key, value] : stage.options.items()) {
        if (value.is_boolean()) {
            if (value.get<bool>()) args.push_back("--" + key);
            continue;
        }
        std::string v = optionValue(value, key);
        if (v.size() > 1 && v[0] == '@') v = runDir + "/" + v.substr(1);
        else if (v == "$input") v = config.input; // an option naming the pipeline's input
        args.push_back("--" + key);
        args.push_back(v);
    }
    return args;
}

std::vector<std::string> stageInputFiles(const StageSpec& stage)
{
    std::vector<std::string> files;
    for (const std::string& f : stage.inputs)
        if (isRunFile(inputFile(f))) files.push_back(inputFile(f));
    for (const auto& [key, value] : stage.options.items())
        if (value.is_string()) {
            const std::string v = value.get<std::string>();
            // "@file" options that a stage writes (graph, branches, histograms) are outputs, not inputs.
            if (v.size() > 1 && v[0] == '@' && !isOutputOption(key)) files.push_back(v.substr(1));
        }
    if (stage.skipUnlessLabel) files.push_back(stage.skipUnlessLabel->file);
    return files;
}

bool isOutputOption(const std::string& key)
{
    return key == "graph" || key == "branches" || key == "swc" || key == "arrival" || key == "write-poly" ||
           isOutputPrefixOption(key);
}

std::vector<std::string> stageOutputFiles(const StageSpec& stage)
{
    std::vector<std::string> files;
    if (!stage.output.empty()) files.push_back(stage.output);
    for (const auto& [key, value] : stage.options.items())
        if (isOutputOption(key) && !isOutputPrefixOption(key) && value.is_string()) {
            const std::string v = value.get<std::string>();
            if (v.size() > 1 && v[0] == '@') files.push_back(std::filesystem::path(v.substr(1)).lexically_normal().string());
        }
    return files;
}

} // namespace myomesh

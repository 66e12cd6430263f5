#include "cli_common.h"

#include "core/error.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>

namespace myomesh::cli {

void addCommonFlags(CLI::App& sub, CommonFlags& flags)
{
    sub.add_option("--threads", flags.threads, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
    sub.add_flag("--quiet,-q", flags.quiet, "No progress or informational messages");
    sub.add_flag("--json", flags.json, "Print the key results as one JSON object on stdout");
    sub.add_flag("--strict", flags.strict, "Exit 1 when a result is doubtful (any warning)");
}

void addVolumeInputFlags(CLI::App& sub, VolumeInputFlags& f)
{
    sub.add_option("--voxel-size", f.voxelSize, "Voxel size in nm, X,Y,Z or one value (overrides the file)")
        ->delimiter(',')->expected(1, 3);
    sub.add_option("--as", f.valueType, "Value type of the grid read: float (images), int32 (labels), bool (masks)")
        ->check(CLI::IsMember({"float", "int32", "bool"}));
    sub.add_option("--inactive-below", f.inactiveBelow, "Leave voxels below this value inactive (background)");
    sub.add_option("--inactive-above", f.inactiveAbove, "Leave voxels above this value inactive (background)");
    sub.add_option("--mask", f.maskPath, "Leave voxels outside this mask volume inactive");
    sub.add_option("--raw-dims", f.rawDims, "Raw input: NX,NY,NZ")->delimiter(',')->expected(3);
    sub.add_option("--raw-type", f.rawType, "Raw input sample type (uint8, int16, uint16, int32, float32, ...)");
    sub.add_option("--raw-endian", f.rawEndian, "Raw input byte order")->check(CLI::IsMember({"little", "big"}));
    sub.add_option("--raw-header", f.rawHeaderBytes, "Raw input: bytes to skip before the samples");
    sub.add_option("--grid", f.gridName, "VDB input: the grid to read (default: the first)");
    sub.add_option("--modality", f.modality, "Recorded in the metadata (em, lm, ...)");
}

openvdb::Vec3d voxelSizeFromList(const std::vector<double>& v, const std::string& option)
{
    if (v.size() != 1 && v.size() != 3) throw Error(option, "expected X,Y,Z or one value in nm");
    openvdb::Vec3d s = (v.size() == 1) ? openvdb::Vec3d(v[0]) : openvdb::Vec3d(v[0], v[1], v[2]);
    for (int a = 0; a < 3; ++a)
        if (!(s[a] > 0.0) || !std::isfinite(s[a])) throw Error(option, "voxel sizes must be positive numbers of nm");
    return s;
}

ReadOptions VolumeInputFlags::toReadOptions() const
{
    ReadOptions o;
    if (!voxelSize.empty()) o.voxelSizeNm = voxelSizeFromList(voxelSize, "--voxel-size");
    o.valueType = valueType == "int32" ? VolumeValueType::Int32 : valueType == "bool" ? VolumeValueType::Bool
                                                                                       : VolumeValueType::Float;
    o.active.lo = inactiveBelow;
    o.active.hi = inactiveAbove;
    if (o.active.lo > o.active.hi) throw Error("--inactive-below", "is greater than --inactive-above: nothing would stay active");
    if (!rawDims.empty()) {
        RawLayout raw;
        raw.nx = rawDims[0];
        raw.ny = rawDims[1];
        raw.nz = rawDims[2];
        raw.type = parseSampleType(rawType);
        raw.littleEndian = (rawEndian == "little");
        raw.headerBytes = rawHeaderBytes;
        o.raw = raw;
    }
    o.gridName = gridName;
    o.modality = modality;
    if (!maskPath.empty()) {
        ReadOptions maskOptions;
        maskOptions.valueType = VolumeValueType::Bool;
        VolumePtr mask = readVolume(maskPath, maskOptions);
        auto boolMask = openvdb::GridBase::grid<openvdb::BoolGrid>(convertVolume(*mask, VolumeValueType::Bool));
        // Only voxels that are on and true count as inside.
        for (auto leaf = boolMask->tree().beginLeaf(); leaf; ++leaf)
            for (auto v = leaf->beginValueOn(); v; ++v)
                if (!*v) v.setValueOff();
        o.mask = boolMask;
    }
    return o;
}

nlohmann::json optionsAsJson(const CLI::App& sub)
{
    nlohmann::json j = nlohmann::json::object();
    for (const CLI::Option* opt : sub.get_options()) {
        const std::string name = opt->get_name(false, true);
        if (name == "--help" || name == "-h") continue;
        if (opt->count() == 0) continue;
        const auto& results = opt->results();
        if (results.size() == 1) j[opt->get_name()] = results.front();
        else j[opt->get_name()] = results;
    }
    return j;
}

void rejectNonFiniteNumbers(const CLI::App& sub)
{
    for (const CLI::Option* opt : sub.get_options()) {
        if (opt->count() == 0 || opt->get_type_name().find("FLOAT") == std::string::npos) continue;
        const std::string name = opt->get_name();
        const bool infinityAllowed = name == "--inactive-below" || name == "--inactive-above";
        for (const std::string& result : opt->results()) {
            std::stringstream tokens(result);
            for (std::string token; std::getline(tokens, token, ',');) {
                char* end = nullptr;
                const double v = std::strtod(token.c_str(), &end);
                if (end == token.c_str() || *end != '\0') continue; // CLI11 reports what is not a number
                if (std::isnan(v) || (std::isinf(v) && !infinityAllowed))
                    throw Error(name, "'" + token + "' is not a finite number");
            }
        }
    }
}

namespace {
Warnings& processWarnings()
{
    static Warnings warnings;
    return warnings;
}
} // namespace

void reportWarnings(const Warnings& warnings)
{
    for (const Warning& w : warnings) printWarning(w);
    recordWarnings(warnings);
}

void recordWarnings(const Warnings& warnings)
{
    processWarnings().insert(processWarnings().end(), warnings.begin(), warnings.end());
}

const Warnings& reportedWarnings() { return processWarnings(); }

void printJson(nlohmann::json j)
{
    if (j.is_object()) j["warnings"] = warningsJson(reportedWarnings());
    std::cout << j.dump(2) << std::endl;
}

nlohmann::json vec3Json(const openvdb::Vec3d& v)
{
    return nlohmann::json::array({v[0], v[1], v[2]});
}

} // namespace myomesh::cli

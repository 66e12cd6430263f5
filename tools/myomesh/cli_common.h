#pragma once
// Shared pieces of the myomesh subcommands: common flags, volume input options, JSON out.
// The CLI only parses arguments and calls the library.
#include "core/warnings.h"
#include "io/volume_file.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace myomesh::cli {

/// Flags every subcommand takes (docs/cli.md).
struct CommonFlags {
    int threads = 0; ///< 0: all cores
    bool quiet = false;
    bool json = false;
    bool strict = false; ///< any warning makes the command exit 1
};

/// A registered subcommand: its CLI11 app and what runs it after parsing.
struct Command {
    CLI::App* app = nullptr;
    std::function<void()> run;
};

void addCommonFlags(CLI::App& sub, CommonFlags& flags);

/// Options that say how to read an input volume (voxel size, value type, sparsity, raw layout).
struct VolumeInputFlags {
    std::vector<double> voxelSize;      ///< --voxel-size X,Y,Z (or one value for all axes)
    std::string valueType = "float";    ///< --as float|int32|bool
    double inactiveBelow = -std::numeric_limits<double>::infinity();
    double inactiveAbove = std::numeric_limits<double>::infinity();
    std::string maskPath;
    std::vector<int> rawDims;
    std::string rawType = "float32";
    std::string rawEndian = "little";
    std::uint64_t rawHeaderBytes = 0;
    std::string gridName;
    std::string modality;

    /// Builds the library's ReadOptions (reads the mask file if one is given).
    ReadOptions toReadOptions() const;
};

void addVolumeInputFlags(CLI::App& sub, VolumeInputFlags& flags);

/// "X,Y,Z" or "X" in nm; throws Error naming the option on bad values.
openvdb::Vec3d voxelSizeFromList(const std::vector<double>& values, const std::string& option);

/// The parsed options of a subcommand as JSON (for provenance).
nlohmann::json optionsAsJson(const CLI::App& sub);

/// Rejects NaN, and infinities except for the range bounds that allow them
/// (--inactive-below/-above), in every numeric option of \p sub: CLI11 parses "nan" as a
/// double, and NaN passes every comparison a library check makes.
/// \throws Error(option, "'nan' is not a finite number")
void rejectNonFiniteNumbers(const CLI::App& sub);

/// A stage's warnings: printed on stderr now and kept for --json's "warnings" and --strict.
void reportWarnings(const Warnings& warnings);
/// Keeps warnings that were printed already (by `run`, as its stages finished).
void recordWarnings(const Warnings& warnings);
/// Every warning reported or recorded so far in this process.
const Warnings& reportedWarnings();

/// Prints one JSON object on stdout, with the warnings reported so far as "warnings".
void printJson(nlohmann::json j);

/// A std::array-like [x,y,z] for JSON.
nlohmann::json vec3Json(const openvdb::Vec3d& v);

} // namespace myomesh::cli

#pragma once
/// \file provenance.h
/// What made an output: the myomesh version, the command line and the parameters.
/// Writers record it in each output's metadata (VDB metadata, MRC labels, TIFF tags,
/// comment lines of text formats).
#include <nlohmann/json.hpp>
#include <string>

namespace myomesh {

struct Provenance {
    std::string version;     ///< myomesh version
    std::string commandLine; ///< the command line, arguments joined by spaces
    nlohmann::json parameters = nlohmann::json::object(); ///< parameters of the step

    /// One line: "myomesh <version>: <command line>".
    std::string summary() const;
    /// The whole record as compact JSON.
    std::string toJson() const;
};

/// The provenance of this process (set once by the CLI; library callers may set their own).
Provenance& processProvenance();

/// Records argv as the command line of this process.
void setProcessCommandLine(int argc, const char* const* argv);

} // namespace myomesh

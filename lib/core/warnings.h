#pragma once
/// \file warnings.h
/// Doubtful results. A stage whose result can be implausible checks it and returns
/// warnings with the result: what is implausible, the figure that says so, and what to try.
/// The CLI prints each as `myomesh: warning: <subject>: <message>` on stderr, lists them in
/// --json's "warnings", and --strict turns any warning into exit 1; `run` collects the
/// stages' warnings into the manifest and the report.
#include <nlohmann/json.hpp>

#include <functional>

#include <string>
#include <vector>

namespace myomesh {

struct Warning {
    std::string subject; ///< the file, stage or class the warning is about
    std::string message; ///< what is implausible and what to try
};

using Warnings = std::vector<Warning>;

/// [{"subject": ..., "message": ...}, ...]
nlohmann::json warningsJson(const Warnings& warnings);

/// Prints `myomesh: warning: <subject>: <message>` on stderr (also under --quiet: a warning
/// is part of the result, not progress).
void printWarning(const Warning& warning);

/// Where the warnings that library code raises on its own (a reader that has to guess a
/// voxel size or a grid) go: printWarning by default; the CLI routes them into its `--json`
/// list and `--strict`. Calls are serialized (a mutex), so a sink need not be thread-safe.
using WarningSink = std::function<void(const Warning&)>;
void setWarningSink(WarningSink sink);
/// Hands \p warning to the sink.
void raiseWarning(const Warning& warning);

/// The inverse of warningsJson (a stage's JSON read back by `run`); ignores malformed entries.
Warnings warningsFromJson(const nlohmann::json& j);

} // namespace myomesh

#include "core/provenance.h"

#include <myomesh/version.h>

namespace myomesh {

std::string Provenance::summary() const
{
    return "myomesh " + version + ": " + commandLine;
}

std::string Provenance::toJson() const
{
    nlohmann::json j;
    j["myomesh_version"] = version;
    j["command"] = commandLine;
    j["parameters"] = parameters;
    return j.dump();
}

Provenance& processProvenance()
{
    static Provenance provenance{kVersion, "", nlohmann::json::object()};
    return provenance;
}

void setProcessCommandLine(int argc, const char* const* argv)
{
    std::string line;
    for (int i = 0; i < argc; ++i) {
        if (i) line += ' ';
        line += argv[i];
    }
    processProvenance().commandLine = line;
}

} // namespace myomesh

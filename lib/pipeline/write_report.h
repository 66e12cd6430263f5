#pragma once
/// \file write_report.h
/// The run folder's report (report.md): the numbers of the paper's validations taken from
/// the stages' results (voxel, surface and tetrahedral volumes, section 4.1; the two jSR
/// thickness estimates, section 4.2; branch lengths and orientation fractions, section 4.3),
/// compared with the phantom's truth when the input folder has a truth.json, the histograms
/// the stages wrote, and figures of the data and the meshes.
#include "pipeline/report_figures.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace myomesh {

/// The key numbers of a finished run (also stored in the manifest under "key_numbers").
nlohmann::json pipelineKeyNumbers(const nlohmann::json& manifest, const std::string& runDir);

/// Writes runDir/report.md (and its figures, unless \p figures gives those already drawn,
/// e.g. by runPipeline); returns its path.
std::string writePipelineReport(const nlohmann::json& manifest, const std::string& runDir,
                                const std::vector<ReportFigure>* figures = nullptr);

} // namespace myomesh

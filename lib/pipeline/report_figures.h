#pragma once
/// \file report_figures.h
/// The figures of a run's report, made from the files the stages left in the run folder:
/// a slice of the (pre-processed) image with the segmentation overlaid, and a rendering of
/// the final surfaces.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace myomesh {

struct ReportFigure {
    std::string file;    ///< relative to the run folder
    std::string caption;
};

/// Writes the figures it can make for this run; a figure whose inputs are missing is skipped.
std::vector<ReportFigure> writeReportFigures(const nlohmann::json& manifest, const std::string& runDir);

/// Whether writeReportFigures reads the output of a stage running \p command (preprocess,
/// segment, surface, improve), so that it cannot run beside such a stage.
bool reportFiguresRead(const std::string& command);

} // namespace myomesh

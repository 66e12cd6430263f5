#include "pipeline/report_figures.h"

namespace myomesh {

std::vector<ReportFigure> writeReportFigures(const nlohmann::json&, const std::string&) { return {}; }

} // namespace myomesh

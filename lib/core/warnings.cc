#include "core/warnings.h"

#include <iostream>
#include <mutex>

namespace myomesh {

nlohmann::json warningsJson(const Warnings& warnings)
{
    nlohmann::json list = nlohmann::json::array();
    for (const Warning& w : warnings) list.push_back({{"subject", w.subject}, {"message", w.message}});
    return list;
}

void printWarning(const Warning& warning)
{
    std::cerr << "myomesh: warning: " << warning.subject << ": " << warning.message << std::endl;
}

namespace {
std::mutex& sinkMutex()
{
    static std::mutex m;
    return m;
}
WarningSink& sink()
{
    static WarningSink s = printWarning;
    return s;
}
} // namespace

void setWarningSink(WarningSink s)
{
    std::lock_guard<std::mutex> lock(sinkMutex());
    sink() = s ? std::move(s) : WarningSink(printWarning);
}

void raiseWarning(const Warning& warning)
{
    std::lock_guard<std::mutex> lock(sinkMutex());
    sink()(warning);
}

Warnings warningsFromJson(const nlohmann::json& j)
{
    Warnings out;
    if (!j.is_array()) return out;
    for (const auto& w : j)
        if (w.is_object() && w.contains("subject") && w.contains("message") && w["subject"].is_string() &&
            w["message"].is_string())
            out.push_back({w["subject"].get<std::string>(), w["message"].get<std::string>()});
    return out;
}

} // namespace myomesh

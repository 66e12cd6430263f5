#include "core/error.h"

#include <cstring>

namespace myomesh {

Error::Error(std::string subject, std::string problem)
    : std::runtime_error(subject + ": " + problem)
    , subject_(std::move(subject))
    , problem_(std::move(problem))
{
}

std::string systemErrorMessage(int errnum)
{
    return std::strerror(errnum);
}

} // namespace myomesh

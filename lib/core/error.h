#pragma once
/// \file error.h
/// The one exception type of myomesh: a problem with a named file (or parameter).
/// The CLI prints it as `myomesh: error: <file>: <problem>` and exits 1.
#include <stdexcept>
#include <string>

namespace myomesh {

class Error : public std::runtime_error {
public:
    /// \param subject  the file (or parameter name) the problem is about
    /// \param problem  what is wrong, in words a user can act on
    Error(std::string subject, std::string problem);
    const std::string& subject() const { return subject_; }
    const std::string& problem() const { return problem_; }

private:
    std::string subject_;
    std::string problem_;
};

/// The system's message for errno, for "cannot open: No such file or directory".
std::string systemErrorMessage(int errnum);

} // namespace myomesh

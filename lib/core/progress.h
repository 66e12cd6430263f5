#pragma once
/// \file progress.h
/// Progress of long work on stderr: a bar on a terminal, a plain line every 10%
/// otherwise; nothing when quiet (setQuiet) or when the work ends within a second.
/// Call advance() from one thread.
#include <chrono>
#include <cstddef>
#include <string>

namespace myomesh {

/// Silences all progress and informational messages of this process.
void setQuiet(bool quiet);
bool isQuiet();

/// Prints an informational line to stderr unless quiet.
void note(const std::string& message);

class Progress {
public:
    Progress(std::string label, std::size_t total);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;
    void advance(std::size_t steps = 1);

private:
    void draw(bool final);
    std::string label_;
    std::size_t total_, done_ = 0;
    int lastShown_ = -1;
    bool shown_ = false;
    bool terminal_;
    std::chrono::steady_clock::time_point start_;
};

} // namespace myomesh

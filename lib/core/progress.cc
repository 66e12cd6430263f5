#include "core/progress.h"

#include <atomic>
#include <cstdio>
#include <unistd.h>

namespace myomesh {

namespace {
std::atomic<bool> quietFlag{false};
}

void setQuiet(bool quiet) { quietFlag = quiet; }
bool isQuiet() { return quietFlag; }

void note(const std::string& message)
{
    if (!quietFlag) std::fprintf(stderr, "%s\n", message.c_str());
}

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label))
    , total_(total ? total : 1)
    , terminal_(::isatty(STDERR_FILENO) == 1)
    , start_(std::chrono::steady_clock::now())
{
}

Progress::~Progress()
{
    if (done_ < total_) done_ = total_;
    draw(true);
}

void Progress::advance(std::size_t steps)
{
    done_ += steps;
    if (done_ > total_) done_ = total_;
    draw(false);
}

void Progress::draw(bool final)
{
    if (quietFlag) return;
    // Work that ends within a second shows nothing: progress is for long work.
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (!shown_ && elapsed < 1.0) return;
    shown_ = true;
    const int percent = int(100.0 * double(done_) / double(total_));
    if (terminal_) {
        if (percent == lastShown_ && !final) return;
        lastShown_ = percent;
        const int width = 30, filled = percent * width / 100;
        std::string bar(std::size_t(filled), '#');
        bar.append(std::size_t(width - filled), '.');
        std::fprintf(stderr, "\r%s [%s] %3d%%", label_.c_str(), bar.c_str(), percent);
        if (final) std::fprintf(stderr, " %.1f s\n", elapsed);
        std::fflush(stderr);
    } else {
        const int decile = percent / 10;
        if (final) {
            std::fprintf(stderr, "%s: done in %.1f s\n", label_.c_str(), elapsed);
        } else if (decile > lastShown_ && decile < 10) {
            lastShown_ = decile;
            std::fprintf(stderr, "%s: %d%%\n", label_.c_str(), decile * 10);
        }
    }
}

} // namespace myomesh

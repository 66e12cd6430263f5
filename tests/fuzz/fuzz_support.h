#pragma once
/// \file fuzz_support.h
/// Shared by the libFuzzer targets in this folder. The readers take paths, so each input
/// is written to a per-process temporary file (in $MYOMESH_FUZZ_TMPDIR, else /dev/shm when
/// it exists, else $TMPDIR or /tmp; named with the pid) and the public reader is called.
///
/// The contract under test: a reader either returns or throws myomesh::Error whose subject
/// is the file it was given (or that file's sidecar), alone or followed by ": " and a key
/// ("config.json: stages[2].name"). Anything else -- another exception
/// type (std::bad_alloc, nlohmann::json::exception, openvdb::Exception, ...) or an Error
/// naming something else -- is reported on stderr and abort()s, so libFuzzer records it as
/// a crash. MYOMESH_FUZZ_ANY_SUBJECT=1 accepts an Error with any subject (to keep looking
/// for memory errors past a known message bug).
#include "core/error.h"
#include "core/progress.h"

#include <cxxabi.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <initializer_list>
#include <string>
#include <typeinfo>

namespace myomesh_fuzz {

inline std::string tempDir()
{
    if (const char* d = std::getenv("MYOMESH_FUZZ_TMPDIR"); d && *d) return d;
    if (access("/dev/shm", W_OK) == 0) return "/dev/shm";
    if (const char* d = std::getenv("TMPDIR"); d && *d) return d;
    return "/tmp";
}

/// The per-process temporary path with the given suffix (".mrc", ".raw.json", ...).
/// The file is removed at normal exit; a crash leaves it (it holds the crashing input).
inline std::string tempPath(const std::string& suffix)
{
    return tempDir() + "/myomesh-fuzz-" + std::to_string(getpid()) + suffix;
}

inline void writeFile(const std::string& path, const std::uint8_t* data, std::size_t size)
{
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) {
        std::perror(path.c_str());
        std::abort();
    }
    if (size && std::fwrite(data, 1, size, f) != size) {
        std::perror(path.c_str());
        std::abort();
    }
    if (std::fclose(f) != 0) {
        std::perror(path.c_str());
        std::abort();
    }
}

/// Removes \p path when the process exits normally.
inline void removeAtExit(const std::string& path)
{
    static std::string paths[4];
    static int count = 0;
    if (count == 4) return;
    paths[count++] = path;
    if (count == 1) std::atexit([] {
        for (int i = 0; i < count; ++i) std::remove(paths[i].c_str());
    });
}

inline void quietLibrary()
{
    static bool done = false;
    if (!done) myomesh::setQuiet(true);
    done = true;
}

[[noreturn]] inline void contractBroken(const std::string& what)
{
    std::fprintf(stderr, "==myomesh-fuzz== error contract broken: %s\n", what.c_str());
    std::fflush(stderr);
    std::abort();
}

/// Calls \p read(); returns normally when it returns or throws myomesh::Error naming one of
/// \p subjects; aborts otherwise.
template <typename Read>
void expectReaderContract(Read&& read, std::initializer_list<std::string> subjects)
{
    try {
        read();
    } catch (const myomesh::Error& e) {
        static const bool anySubject = [] {
            const char* v = std::getenv("MYOMESH_FUZZ_ANY_SUBJECT");
            return v && *v && *v != '0';
        }();
        if (anySubject) return;
        for (const std::string& s : subjects)
            if (e.subject() == s || e.subject().rfind(s + ": ", 0) == 0) return;
        contractBroken("myomesh::Error names \"" + e.subject() + "\", not the file read: " + e.what());
    } catch (const std::exception& e) {
        int status = 0;
        char* name = abi::__cxa_demangle(typeid(e).name(), nullptr, nullptr, &status);
        const std::string type = status == 0 && name ? name : typeid(e).name();
        std::free(name);
        contractBroken("exception " + type + " is not a myomesh::Error: " + e.what());
    } catch (...) {
        const std::type_info* t = abi::__cxa_current_exception_type();
        contractBroken(std::string("non-std exception of type ") + (t ? t->name() : "?"));
    }
}

/// The common case: \p data is the whole file, \p suffix its extension; \p read(path) reads it.
template <typename Read>
void fuzzOneFile(const std::uint8_t* data, std::size_t size, const std::string& suffix, Read&& read)
{
    quietLibrary();
    static const std::string path = [&] {
        std::string p = tempPath(suffix);
        removeAtExit(p);
        return p;
    }();
    writeFile(path, data, size);
    expectReaderContract([&] { read(path); }, {path});
}

} // namespace myomesh_fuzz

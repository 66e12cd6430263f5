#include "model/pqr.h"

#include "core/atomic_output.h"
#include "core/error.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace myomesh {

namespace {

constexpr double kAngstromPerNm = 10.0;

const char* shapeName(BlobShape shape) { return shape == BlobShape::Sheet ? "sheet" : "line"; }

} // namespace

void writePqr(const std::string& path, const PseudoMolecule& molecule, const Provenance& provenance)
{
    AtomicOutput output(path);
    std::FILE* f = std::fopen(output.temporaryPath().c_str(), "w");
    if (!f) throw Error(path, "cannot create: " + systemErrorMessage(errno));
    std::fprintf(f, "REMARK   1 %s\n", provenance.summary().c_str());
    std::fprintf(f, "REMARK   1 provenance %s\n", provenance.toJson().c_str());
    std::fprintf(f, "REMARK   1 pseudo-molecule: %zu spheres; lengths in Angstrom (nm x 10)\n",
                 molecule.spheres.size());
    if (const auto& p = molecule.isovalueParams)
        std::fprintf(f, "REMARK   2 myomesh-isovalue shape=%s radius_nm=%.17g spacing_nm=%.17g offset_nm=%.17g blobbyness=%.17g\n",
                     shapeName(p->shape), p->radius, p->spacing, p->offset, p->blobbyness);
    const std::string residue = molecule.residueName.substr(0, 3);
    std::size_t serial = 1;
    for (const Sphere& s : molecule.spheres) {
        const openvdb::Vec3d a = s.centerNm * kAngstromPerNm;
        std::fprintf(f, "ATOM %7zu  C   %-3s %5zu %11.4f %11.4f %11.4f %7.4f %7.4f\n", serial, residue.c_str(),
                     (serial - 1) % 100000 + 1, a.x(), a.y(), a.z(), 0.0, s.radiusNm * kAngstromPerNm);
        ++serial;
    }
    std::fprintf(f, "END\n");
    const bool failed = std::ferror(f) != 0;
    if (std::fclose(f) != 0 || failed) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    output.commit();
}

PseudoMolecule readPqr(const std::string& path)
{
    std::ifstream in(path);
    if (!in) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    PseudoMolecule molecule;
    std::string line;
    std::size_t lineNumber = 0;
    while (std::getline(in, line)) {
        ++lineNumber;
        const std::string where = "line " + std::to_string(lineNumber) + ": ";
        if (line.rfind("REMARK", 0) == 0) {
            const auto at = line.find("myomesh-isovalue");
            if (at == std::string::npos) continue;
            IsovalueParams p;
            char shape[16] = {0};
            if (std::sscanf(line.c_str() + at, "myomesh-isovalue shape=%15s radius_nm=%lf spacing_nm=%lf offset_nm=%lf blobbyness=%lf",
                            shape, &p.radius, &p.spacing, &p.offset, &p.blobbyness) != 5 ||
                (std::strcmp(shape, "sheet") != 0 && std::strcmp(shape, "line") != 0))
                throw Error(path, where + "malformed myomesh-isovalue remark");
            p.shape = std::strcmp(shape, "sheet") == 0 ? BlobShape::Sheet : BlobShape::Line;
            molecule.isovalueParams = p;
            continue;
        }
        if (line.rfind("ATOM", 0) != 0 && line.rfind("HETATM", 0) != 0) continue;
        // Fields from the end: x y z charge radius are the last five (free format, as APBS reads it).
        std::istringstream fields(line);
        std::vector<std::string> tokens;
        for (std::string t; fields >> t;) tokens.push_back(t);
        if (tokens.size() < 8) throw Error(path, where + "an ATOM record needs at least 8 fields, found " + std::to_string(tokens.size()));
        double v[5];
        for (int k = 0; k < 5; ++k) {
            const std::string& t = tokens[tokens.size() - 5 + k];
            char* end = nullptr;
            v[k] = std::strtod(t.c_str(), &end);
            if (end == t.c_str() || *end != '\0' || !std::isfinite(v[k]))
                throw Error(path, where + "'" + t + "' is not a finite number");
        }
        if (!(v[4] > 0.0)) throw Error(path, where + "sphere radius must be > 0");
        if (molecule.spheres.empty() && tokens.size() >= 4) molecule.residueName = tokens[3];
        molecule.spheres.push_back({openvdb::Vec3d(v[0], v[1], v[2]) / kAngstromPerNm, v[4] / kAngstromPerNm});
    }
    if (in.bad()) throw Error(path, "read error: " + systemErrorMessage(errno));
    if (molecule.spheres.empty()) throw Error(path, "no ATOM records: not a PQR file, or an empty one");
    return molecule;
}

} // namespace myomesh

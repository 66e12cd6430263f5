// myomesh tetmesh SURFACE... -o MESH: a TetGen volumetric mesh of closed surfaces in a
// bounding sphere or box, with regions, holes and face markers (the paper's Fig. 4H).
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "mesh/mesh_file.h"
#include "tetmesh/tet_mesh_file.h"
#include "tetmesh/tet_mesh_warnings.h"
#include "tetmesh/tetrahedralize.h"
#include "tetmesh/tetrahedralize_in_slabs.h"

#include <cctype>
#include <iostream>
#include <map>
#include <memory>
#include <set>

namespace myomesh::cli {

namespace {

struct TetmeshArgs {
    std::vector<std::string> surfaces;
    std::string output, polyPath;
    double boundSphere = 2.0, boundBox = 0.0;
    bool noBound = false;
    int boundSubdivisions = 3;
    int slabs = 1;
    double maxVolume = 0.0, minDihedral = 5.0, optMaxDihedral = 150.0, radiusEdge = 2.0, timeLimit = 0.0;
    bool preserveSurface = false, noSmoothing = false;
    std::vector<int> holes;              ///< 1-based surface numbers whose inside is left empty
    std::vector<double> regionMaxVolume; ///< one per surface, 0: none
    std::vector<std::string> names;      ///< one per surface (default: the name each file records)
    std::string boundName = "bound", outsideName = "cytosol";
};

/// True for a name every format takes (an MDL identifier): a letter, then letters, digits, '_'.
bool isPlainName(const std::string& name)
{
    bool ok = !name.empty() && std::isalpha(static_cast<unsigned char>(name[0]));
    for (char c : name) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_');
    return ok;
}

/// \p name (recorded in a surface file by another program, perhaps) as a plain name: other
/// characters become '_', and a name not starting with a letter gets an 's' before it.
std::string plainName(std::string name)
{
    for (char& c : name)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') c = '_';
    if (!name.empty() && !std::isalpha(static_cast<unsigned char>(name[0]))) name = "s" + name;
    return name;
}

/// The names of the mesh's face markers and regions, from the surfaces' names: surface i's
/// marker (i + 2, or "<name>_<m>" for each of its own markers) is its name, its interior
/// region (i + 2) "<name>_lumen"; the bound's marker 1 and region 1 (the space between the
/// bound and the surfaces) are \p boundName and \p outsideName. Unnamed surfaces keep the
/// writers' fallbacks (surface_<m>, region_<id>).
struct MeshNames {
    std::map<int, std::string> markers, regions;
    std::map<int, std::string> insideOfMarker; ///< the region name inside each marker's surface

    MeshNames(const TetrahedralizeOptions& options, const std::vector<std::string>& surfaceNames, const TetmeshArgs& args)
    {
        std::set<int> ownMarkers;
        for (std::size_t i = 0; i < options.surfaces.size(); ++i) {
            const TriangleMesh& m = options.surfaces[i].mesh;
            const std::string& name = surfaceNames[i];
            const int id = static_cast<int>(i) + 2;
            ownMarkers.insert(m.markers.begin(), m.markers.end());
            if (name.empty()) continue;
            if (m.markers.empty()) {
                markers[id] = name;
                insideOfMarker[id] = name + "_lumen";
            } else {
                for (int k : std::set<int>(m.markers.begin(), m.markers.end())) {
                    markers[k] = name + "_" + std::to_string(k);
                    insideOfMarker[k] = name + "_lumen";
                }
            }
            if (options.surfaces[i].interior == SurfaceInterior::Region) regions[id] = name + "_lumen";
        }
        if (options.bound != BoundingDomain::None && !ownMarkers.count(options.boundMarker)) {
            markers[options.boundMarker] = args.boundName;
            insideOfMarker[options.boundMarker] = args.outsideName;
        }
        if (options.bound != BoundingDomain::None) regions[options.boundRegion] = args.outsideName;
    }

    /// Names the regions TetGen numbered itself (a pocket: another component of a surface
    /// than the one its seed is in) after the surface they lie in, "<inside name>_<id>", and
    /// makes every name unique (meshio keys Gmsh's physical groups by name alone).
    void completeFor(const TetMesh& mesh)
    {
        const std::map<int, std::set<int>> enclosing = enclosingMarkers(mesh);
        for (int r : std::set<int>(mesh.regions.begin(), mesh.regions.end())) {
            if (regions.count(r)) continue;
            const auto e = enclosing.find(r);
            if (e != enclosing.end() && e->second.size() == 1 && insideOfMarker.count(*e->second.begin()))
                regions[r] = insideOfMarker.at(*e->second.begin()) + "_" + std::to_string(r);
        }
        std::set<std::string> used;
        for (auto* names : {&markers, &regions})
            for (auto& [id, name] : *names)
                if (!used.insert(name).second) used.insert(name += "_" + std::to_string(id));
    }
};

/// [{id, name, faces}] of the mesh's face markers (name only when known).
nlohmann::json markerTable(const TetMesh& mesh, const std::map<int, std::string>& names)
{
    std::map<int, std::size_t> faces;
    for (int m : mesh.faceMarkers) ++faces[m];
    nlohmann::json table = nlohmann::json::array();
    for (const auto& [m, n] : faces) {
        nlohmann::json row{{"id", m}, {"faces", n}};
        if (names.count(m)) row["name"] = names.at(m);
        table.push_back(row);
    }
    return table;
}

void runTetmesh(const TetmeshArgs& args, const CommonFlags& flags)
{
    tetMeshFormatOf(args.output);
    for (const std::string& p : tetMeshOutputPaths(args.output)) checkWritableOutput(p);
    if (!args.polyPath.empty()) checkWritableOutput(args.polyPath);
    if (args.boundBox > 0 && args.noBound) throw Error("--bound-box", "cannot be combined with --no-bound");
    if (!args.regionMaxVolume.empty() && args.regionMaxVolume.size() != args.surfaces.size())
        throw Error("--region-max-volume", "expected one value per surface (" + std::to_string(args.surfaces.size()) + ")");
    const std::set<int> holes(args.holes.begin(), args.holes.end());
    for (int h : holes)
        if (h < 1 || h > static_cast<int>(args.surfaces.size()))
            throw Error("--hole", "surface number " + std::to_string(h) + " is not between 1 and " + std::to_string(args.surfaces.size()));

    if (!args.names.empty() && args.names.size() != args.surfaces.size())
        throw Error("--names", "expected one name per surface (" + std::to_string(args.surfaces.size()) + ")");
    for (const std::string& n : {args.boundName, args.outsideName})
        if (!isPlainName(n)) throw Error("--bound-name/--outside-name", "'" + n + "' must start with a letter and hold only letters, digits and '_'");
    for (const std::string& n : args.names)
        if (!isPlainName(n)) throw Error("--names", "'" + n + "' must start with a letter and hold only letters, digits and '_'");

    TetrahedralizeOptions options;
    std::vector<std::string> surfaceNames;
    for (std::size_t i = 0; i < args.surfaces.size(); ++i) {
        TetSurface s;
        MeshFileInfo info;
        s.mesh = readMesh(args.surfaces[i], &info);
        // "surface" is what writers put where a name must be: no name.
        surfaceNames.push_back(!args.names.empty() ? args.names[i] : info.name == "surface" ? "" : plainName(info.name));
        s.name = args.surfaces[i];
        s.interior = holes.count(static_cast<int>(i) + 1) ? SurfaceInterior::Hole : SurfaceInterior::Region;
        if (!args.regionMaxVolume.empty()) s.maxVolume = args.regionMaxVolume[i];
        options.surfaces.push_back(std::move(s));
    }
    if (args.noBound) {
        options.bound = BoundingDomain::None;
    } else if (args.boundBox > 0) {
        options.bound = BoundingDomain::Box;
        options.boundFactor = args.boundBox;
    } else {
        options.bound = BoundingDomain::Sphere;
        options.boundFactor = args.boundSphere;
    }
    options.boundSubdivisions = args.boundSubdivisions;
    options.maxVolume = args.maxVolume;
    options.minDihedralDeg = args.minDihedral;
    options.optMaxDihedralDeg = args.optMaxDihedral;
    options.smoothSlivers = !args.noSmoothing;
    options.radiusEdgeRatio = args.radiusEdge;
    options.preserveSurface = args.preserveSurface;
    options.timeLimitSeconds = args.timeLimit;
    options.subject = args.output;

    MeshNames names(options, surfaceNames, args);
    nlohmann::json markers;
    TetMeshWriteOptions write;
    write.provenance = processProvenance();
    TetrahedralizeSteps steps;
    if (!args.polyPath.empty())
        steps.beforeTetgen = [&](const TetgenPlc& plc, const std::string& switches) {
            write.provenance.parameters["tetgen_switches"] = switches;
            writeTetgenPoly(args.polyPath, plc, write.provenance);
        };
    steps.besideReport = [&](const TetMesh& mesh, const std::string& switches) {
        write.provenance.parameters["tetgen_switches"] = switches; // with A if TetGen had to label a pocket
        names.completeFor(mesh);
        write.markerNames = names.markers;
        write.regionNames = names.regions;
        markers = markerTable(mesh, names.markers);
        writeTetMesh(args.output, mesh, write);
    };
    TetMeshReport report;
    TetgenRun run;
    SlabReport slabReport;
    if (args.slabs != 1) {
        SlabOptions slabs;
        slabs.slabs = args.slabs;
        write.provenance.parameters["slabs"] = args.slabs;
        tetrahedralizeInSlabs(options, slabs, &report, &run, steps, &slabReport);
    } else {
        tetrahedralizeSurfaces(options, &report, &run, steps);
    }
    const double seconds = run.seconds;
    reportWarnings(tetMeshWarnings(report, args.output));

    nlohmann::json j = tetMeshReportJson(report);
    for (nlohmann::json& r : j["regions"])
        if (names.regions.count(r["id"].get<int>())) r["name"] = names.regions.at(r["id"].get<int>());
    j["markers"] = markers;
    j["output"] = args.output;
    j["outputs"] = tetMeshOutputPaths(args.output);
    j["switches"] = run.switches;
    j["tetrahedra_per_second"] = seconds > 0 ? static_cast<double>(report.tetrahedra) / seconds : 0.0;
    if (!args.polyPath.empty()) j["poly"] = args.polyPath;
    if (!slabReport.cuts.empty())
        j["slabs"] = {{"count", slabReport.cuts.size() + 1}, {"axis", std::string(1, "xyz"[slabReport.axis])}, {"cuts_nm", slabReport.cuts},
                      {"nudged_vertices", slabReport.nudged}, {"cut_face_points", slabReport.cutFacePoints},
                      {"tetrahedra", slabReport.tetrahedra}, {"tetgen_seconds", slabReport.seconds}};
    if (flags.json) printJson(j);
    else if (!isQuiet()) {
        std::cerr << "wrote " << args.output << ": " << report.tetrahedra << " tetrahedra, " << report.points
                  << " points, dihedral angles " << report.minDihedralDeg << " to " << report.maxDihedralDeg << " deg, "
                  << seconds << " s (TetGen -" << run.switches
                  << (slabReport.cuts.empty() ? std::string() : ", in " + std::to_string(slabReport.cuts.size() + 1) + " slabs") << ")\n";
        for (const TetRegionReport& r : report.regions)
            std::cerr << "  region " << r.id << (names.regions.count(r.id) ? " (" + names.regions.at(r.id) + ")" : std::string())
                      << ": " << r.tetrahedra << " tetrahedra, " << r.volume << " nm^3\n";
    }
}

} // namespace

Command addTetmeshCommand(CLI::App& app, CommonFlags& flags)
{
    auto a = std::make_shared<TetmeshArgs>();
    CLI::App* sub = app.add_subcommand("tetmesh", "TetGen volumetric mesh of closed surfaces with regions, holes and face markers");
    sub->add_option("SURFACE", a->surfaces, "Closed surfaces (.off .obj .ply .stl .vtk); surface i gets region and face marker i+1, the bound 1")
        ->required()->expected(1, -1);
    sub->add_option("-o,--output", a->output, "Tetrahedral mesh: .vtu .msh .node (TetGen set) .xml (DOLFIN) .mcsf/.m (FETK) .mdl (MCell surfaces)")
        ->required();
    auto* sphere = sub->add_option("--bound-sphere", a->boundSphere, "Bounding sphere radius as a multiple of the surfaces' half-diagonal")
                       ->capture_default_str();
    auto* box = sub->add_option("--bound-box", a->boundBox, "Bounding box: the surfaces' bounding box scaled by this factor");
    box->excludes(sphere);
    sub->add_flag("--no-bound", a->noBound, "No bounding domain: mesh only inside the surfaces")->excludes(sphere);
    sub->add_option("--bound-subdivisions", a->boundSubdivisions, "Icosphere level of the bounding sphere")->capture_default_str();
    sub->add_option("--max-volume", a->maxVolume, "Largest tetrahedron volume (nm^3), everywhere");
    sub->add_option("--region-max-volume", a->regionMaxVolume, "Largest tetrahedron volume (nm^3) inside each surface, one value per surface (0: none)")
        ->delimiter(',');
    sub->add_option("--min-dihedral", a->minDihedral,
                    "Lower bound on dihedral angles (degrees): TetGen's -q ratio/D, then sliver smoothing of the tetrahedra still below it (0: neither)")
        ->capture_default_str();
    sub->add_option("--opt-max-dihedral", a->optMaxDihedral,
                    "TetGen's mesh optimization (-o/D) flips away dihedral angles above this (degrees; 0: TetGen's 165; not used with volume bounds)")
        ->capture_default_str();
    sub->add_flag("--no-smoothing", a->noSmoothing, "No sliver smoothing after TetGen (TetGen's mesh as it is)");
    sub->add_option("--radius-edge", a->radiusEdge, "Upper bound on radius-edge ratio (0: no quality refinement)")->capture_default_str();
    sub->add_flag("--preserve-surface", a->preserveSurface, "No Steiner points on the input surfaces (TetGen -Y)");
    sub->add_option("--hole", a->holes, "Leave the inside of these surfaces (1-based numbers) empty")->delimiter(',');
    sub->add_option("--slabs", a->slabs,
                    "Mesh in this many slabs across the longest axis, two TetGen runs at a time (memory follows the slabs; needs "
                    "--preserve-surface, a bound and every surface a --hole); 0: one run up to 1 M surface triangles, else a slab per 500 k")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    sub->add_option("--time-limit", a->timeLimit, "Stop TetGen after this many seconds (0: no limit)");
    sub->add_option("--write-poly", a->polyPath, "Also write the piecewise linear complex as a TetGen .poly file");
    sub->add_option("--names", a->names,
                    "Surface names, one per surface (ttubule,jsr): face marker names and, with _lumen, the regions inside "
                    "(default: the name each file records, as surface/improve/convert --name write it)")
        ->delimiter(',');
    sub->add_option("--bound-name", a->boundName, "Name of the bound's face marker (1)")->capture_default_str();
    sub->add_option("--outside-name", a->outsideName, "Name of the region between the bound and the surfaces (1)")->capture_default_str();
    addCommonFlags(*sub, flags);
    return {sub, [a, &flags] { runTetmesh(*a, flags); }};
}

} // namespace myomesh::cli

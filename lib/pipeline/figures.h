#pragma once
/// \file figures.h
/// Figures of the pipeline's report: a slice through an image with the segmentation
/// overlaid (PNG, with the provenance in a tEXt chunk) and an orthographic rendering of
/// surface meshes (SVG, painter's algorithm, flat shading). Both are written atomically
/// and are byte-for-byte deterministic.
#include "core/provenance.h"
#include "mesh/triangle_mesh.h"

#include <openvdb/openvdb.h>

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace myomesh {

using Rgb = std::array<unsigned char, 3>;

/// The axis a slice is perpendicular to. Pixel columns and rows run along
/// (x: y, z), (y: x, z), (z: x, y); row 0 is the lowest index of the row axis.
enum class SliceAxis { X, Y, Z };

struct SliceOptions {
    SliceAxis axis = SliceAxis::Z;
    /// Index along \c axis; unset = the middle of the image's index box (volumeIndexBox).
    std::optional<int> index;
    /// Grey levels: the slice's values at these percentiles map to black and white.
    double lowPercentile = 1.0;
    double highPercentile = 99.0;
    /// Weight of the label colour over the grey level (0 = labels invisible, 1 = opaque).
    double labelOpacity = 0.5;
    /// Integer upscaling of the image; 0 = the smallest factor that makes it at least
    /// \c minWidthPx wide (never beyond \c maxSizePx on either side).
    int scale = 0;
    int minWidthPx = 400;
    int maxSizePx = 4096;
    /// Recorded in the PNG's tEXt chunks.
    Provenance provenance = processProvenance();
};

/// The overlay colour of \p label: a distinct hue per |label| (golden-angle steps), drawn
/// darker for negative (boundary) labels; black for 0, which is never drawn.
Rgb labelColour(int label);

/// "#rrggbb" of \p colour, for SVG and Markdown legends.
std::string colourHex(const Rgb& colour);

/// The slice's pixel size: columns x rows of voxels, and the pixels one voxel covers along
/// each (so anisotropic voxels keep their aspect ratio). Throws Error naming \p image's
/// name when the image is empty or the slice index lies outside its index box.
struct SliceGeometry {
    int index = 0;         ///< index along the slice axis
    int columns = 0, rows = 0; ///< voxels along the column and row axes
    int width = 0, height = 0; ///< pixels
};
SliceGeometry sliceGeometry(const openvdb::FloatGrid& image, const SliceOptions& options);

/// The non-zero labels of \p labels that the slice of \p image shows, sorted by value
/// (for the figure's legend with labelColour).
std::vector<int> labelsInSlice(const openvdb::FloatGrid& image, const openvdb::Int32Grid& labels,
                               const SliceOptions& options);

/// Writes a slice of \p image as an RGB PNG at \p path: grey levels scaled between the
/// options' percentiles of the slice's values, and, when \p labels is given, each non-zero
/// label blended on top in labelColour. Labels are looked up at the world position of each
/// image voxel, so the label grid may have its own transform. Throws Error (leaving no
/// file) when \p path cannot be written or the slice is empty.
void writeSliceOverlayPng(const std::string& path, const openvdb::FloatGrid& image,
                          const openvdb::Int32Grid* labels, const SliceOptions& options = {});

/// One surface of a rendering.
struct RenderedMesh {
    const TriangleMesh* mesh = nullptr;
    std::string name;
    Rgb colour{{160, 160, 160}};
    double opacity = 1.0;
};

struct RenderOptions {
    /// From the scene towards the viewer (need not be unit length); the default is an
    /// oblique three-quarter view from +x, -y, +z.
    Vec3 towardViewer = Vec3(1.0, -1.0, 0.8);
    /// World direction drawn upwards (projected; a fallback is used when parallel to the view).
    Vec3 up = Vec3(0.0, 0.0, 1.0);
    int widthPx = 800;
    int heightPx = 600;
    std::string title;
    /// Flat Lambert shading with a headlight: ambient + (1 - ambient) * cos(angle).
    double ambient = 0.3;
    /// Above this many triangles in all, only front-facing triangles are drawn (open meshes
    /// too) and coordinates are written with one decimal instead of two.
    std::size_t largeTriangleCount = 60000;
    /// Triangles whose drawn area is below this many square pixels are skipped (0 = keep
    /// all); saves space on dense meshes at the price of possible pinholes.
    double minTriangleAreaPx = 0.0;
    Provenance provenance = processProvenance();
};

/// Counts of a rendering, for reports and tests.
struct RenderStats {
    std::size_t drawnTriangles = 0;   ///< polygons written
    std::size_t culledTriangles = 0;  ///< back faces left out
    std::size_t skippedTriangles = 0; ///< below minTriangleAreaPx
};

/// Whether every edge of \p mesh is shared by exactly two triangles of opposite winding
/// (a closed, consistently oriented surface, whose back faces are hidden).
bool isClosedSurface(const TriangleMesh& mesh);

/// The SVG text of an orthographic rendering of \p meshes viewed from
/// options.towardViewer: triangles sorted back to front (ties by mesh, then triangle
/// order), back faces of closed meshes culled, flat shaded, with a title, a legend of the
/// meshes' names and colours and a scale bar. \p stats receives the counts when given.
std::string meshRenderingSvg(const std::vector<RenderedMesh>& meshes, const RenderOptions& options = {},
                             RenderStats* stats = nullptr);

/// Writes meshRenderingSvg(meshes, options) to \p path atomically; throws Error (leaving no
/// file) when \p path cannot be written or a mesh pointer is null.
void writeMeshRenderingSvg(const std::string& path, const std::vector<RenderedMesh>& meshes,
                           const RenderOptions& options = {});

} // namespace myomesh

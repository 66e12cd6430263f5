#pragma once
/// \file phantom.h
/// Synthetic test volumes with ground truth, deterministic for a given seed.
///
/// em: an electron-tomogram-like dyad (the paper's Fig. 1): a curved T-tubule of
///     elliptic cross-section with a thinner neck, junctional SR sheets ~16 nm thick at a
///     12.5 nm cleft partly covering it, one small SR island; T-tubule darkest, SR
///     intermediate, textured background; blur and noise at a stated SNR.
///     3.5 nm voxels, 101 x 91 x 51 at scale 1.
/// lm: a two-photon-like T-tubule network at 59 nm voxels: 250 nm tubes, mostly
///     transverse elements on Z-disks ~1.8 um apart with axial connectors, anisotropic
///     blur (z worse) and noise.
#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>

#include <cstdint>
#include <string>
#include <vector>

namespace myomesh {

struct PhantomOptions {
    std::uint64_t seed = 1;
    double scale = 1.0; ///< em: voxels per axis x scale (voxel size / scale); lm: field of view x scale
    /// lm only: the stack's size in voxels (x, y, z); empty: 153 x scale, 102, 51. The paper's
    /// stack (21.1 x 10.7 x 5.0 um at 59 nm) is 358 x 181 x 85.
    std::vector<int> dims;

    /// lm only: the image model, what real stacks vary in (the defaults are the standard
    /// phantom, bit for bit).
    struct LmImageModel {
        openvdb::Vec3d voxelSizeNm{59.0, 59.0, 59.0}; ///< anisotropic allowed (z steps of 150-300 nm)
        double psfSigmaXyNm = 120.0, psfSigmaZNm = 350.0; ///< the Gaussian PSF
        double tubeRadiusNm = 125.0;
        /// Uneven illumination: the brightness falls linearly by this share across the field
        /// along y (0: even), and with depth as exp(-z / depthAttenuationNm) (0: none).
        double illuminationGradient = 0.0;
        double depthAttenuationNm = 0.0;
        /// Detector counts: > 0 makes the image Poisson counts with this many expected photons
        /// at intensity 1, plus Gaussian read noise of readNoiseCounts, rounded and clamped to
        /// uint16 (the file is uint16); 0: Gaussian noise at the phantom's SNR, float32.
        double photons = 0.0;
        double readNoiseCounts = 0.0;
    };
    LmImageModel lm = {};
};

struct Phantom {
    std::string kind;                            ///< "em" or "lm"
    openvdb::FloatGrid::Ptr image;               ///< the noisy, blurred image
    openvdb::FloatGrid::Ptr cleanImage;          ///< the blurred image before noise (what a denoiser should recover)
    openvdb::Int32Grid::Ptr labels;              ///< true labels (grid named `labels`, class names in metadata)
    /// Per structure, the analytic signed distance (nm, negative inside) at every voxel of
    /// the box and of a 4-voxel margin around it (the index box metadata is the image's box):
    /// the ground truth the tests compare with (exact for the T-tubules away from the em
    /// neck, sign-exact elsewhere). Not a level set: `sdf.vdb` holds the narrow-band level
    /// sets made from them (signedDistanceLevelSets). Background: the band's half-width
    /// (3 voxels) in nm. Grid names `sdf_<class>`.
    std::vector<openvdb::FloatGrid::Ptr> signedDistances;
    nlohmann::json truth;                        ///< the contents of truth.json
    /// The sample type image.* is written with (detector counts: uint16); empty: float32.
    std::string imageSampleType;
};

Phantom makeEmPhantom(const PhantomOptions& options);
Phantom makeLmPhantom(const PhantomOptions& options);

/// The phantom's structures as OpenVDB narrow-band level sets, what `sdf.vdb` holds: true
/// (Euclidean) distances to the zero crossing of each of \p phantom.signedDistances within
/// a band of 3 voxels, only the band inside the box active, background = the half-width in
/// nm (+ outside, - inside), grid class level set, the same names and metadata.
std::vector<openvdb::FloatGrid::Ptr> signedDistanceLevelSets(const Phantom& phantom);

/// Writes a phantom into \p dir (created if missing) following the file contract of
/// docs/cli.md: `image.mrc` (em) or `image.tif` (lm), `image_clean.*`, `labels.vdb`,
/// `sdf.vdb` (the narrow-band level sets) and `truth.json`. Returns the paths written.
std::vector<std::string> writePhantom(const Phantom& phantom, const std::string& dir);

} // namespace myomesh

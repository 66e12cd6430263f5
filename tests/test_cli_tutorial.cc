// The tutorial stays true: docs/tutorial.md's commands, run on the phantom it uses, print the
// numbers it shows. Each expected text must appear both in the command's output and in the
// tutorial, so a change of either that the other does not follow fails here.
#include "test_support.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace myomesh::test;

namespace {

std::string tutorialText()
{
    static const std::string text = readFileBytes(std::string(MYOMESH_SOURCE_DIR) + "/docs/tutorial.md");
    return text;
}

/// A text the command prints and the text the tutorial shows for it: the same unless the
/// tutorial says it in its prose (then the same number in other words).
struct Expected {
    std::string printed, shown;
    Expected(const char* both) : printed(both), shown(both) {}
    Expected(const char* printed, const char* shown) : printed(printed), shown(shown) {}
};

struct Step {
    std::string command;           ///< after `myomesh`, with $E (phantom) and $T (scratch) to fill in
    std::vector<Expected> expected;
};

std::string filled(std::string s, const std::string& phantom, const std::string& scratch)
{
    for (const auto& [key, value] : {std::pair<std::string, std::string>{"$E", phantom}, {"$T", scratch}})
        for (std::size_t at = s.find(key); at != std::string::npos; at = s.find(key, at + value.size()))
            s.replace(at, key.size(), value);
    return s;
}

/// Runs \p steps in order; each must exit 0 and print its expected texts, which the tutorial
/// must show too.
void runSteps(const std::vector<Step>& steps, const std::string& phantom, const std::string& scratch)
{
    ASSERT_FALSE(tutorialText().empty()) << "docs/tutorial.md not found";
    for (const Step& step : steps) {
        const std::string command = filled(step.command, phantom, scratch);
        const CommandResult r = runMyomesh(command);
        ASSERT_EQ(r.exitCode, 0) << command << "\n" << r.err;
        const std::string output = r.out + r.err;
        for (const Expected& e : step.expected) {
            EXPECT_NE(output.find(e.printed), std::string::npos) << command << " does not print: " << e.printed << "\n" << output;
            EXPECT_NE(tutorialText().find(e.shown), std::string::npos) << "docs/tutorial.md does not show: " << e.shown;
        }
    }
}

TEST(Tutorial, EmPhantomStageByStage)
{
    // Sections 0-6: the stages one by one.
    ScratchDir dir;
    const std::vector<Step> steps = {
        {"phantom em --out $E --seed 1 --quiet", {}},
        {"info $E/image.mrc",
         {"dims          101 x 91 x 51 (index from 0,0,0)", "voxel size    3.5 x 3.5 x 3.5 nm",
          "values        min -0.324214  max 1.32557  mean 0.699548  std 0.190339", "active voxels 468741 of 468741"}},
        {"preprocess $E/image.mrc -o $T/pre.vdb", {"noise sigma 0.120189 -> 0.0066562, range sigma 0.492688"}},
        {"segment $T/pre.vdb --preset em-dyad --fit-image $E/image.mrc -o $T/labels.vdb",
         {"ttubule <= 0.416019 (rule 0.525423), jsr < 0.767892 (rule 0.735022); PSF sigma 3.48699 nm",
          "ttubule (label 1): 33360 voxels, 1.43031e+06 nm^3", "jsr (label 2): 11747 voxels, 503653 nm^3"}},
        {"pack $T/labels.vdb --label 1 -o $T/ttubule.pqr", {"6677 spheres"}},
        {"density $T/ttubule.pqr -o $T/ttubule_density.vdb --fit-to $T/labels.vdb --label 1", {"50217 active voxels"}},
        {"surface $T/ttubule_density.vdb -o $T/ttubule_surface.off --name ttubule",
         {"(isovalue 1.94672; removed 0 small components and 1 voids)",
          "9994 vertices, 19984 triangles; angles 0.38 to 134.77 deg (14 below 15, 0 above 150)",
          "1 components, genus 0; area 91019.4 nm^2, volume 1.43035e+06 nm^3"}},
        {"improve $T/ttubule_surface.off -o $T/ttubule.off --min-iterations 3 --name ttubule",
         {"after:  9988 vertices, 19972 triangles; angles 32.11 to 112.49 deg (0 below 15, 0 above 150)",
          "1 components, genus 0; area 91015.9 nm^2, volume 1.43024e+06 nm^3"}},
        {"voxelize $T/ttubule.off -o $T/ttubule_mask.vdb --voxel-size 3.5", {"32504 voxels"}},
        {"skeleton $T/labels.vdb --label 2 --mode surface -o $T/jsr_skeleton.vdb", {"1527 skeleton voxels of 11747"}},
        {"pack $T/jsr_skeleton.vdb --mode skeleton --shape sheet --mask $T/labels.vdb --label 2 -o $T/jsr.pqr",
         {{"1527 spheres", "(1527\nspheres)"}}},
        {"density $T/jsr.pqr -o $T/jsr_density.vdb --fit-to $T/labels.vdb --label 2", {}},
        {"surface $T/jsr_density.vdb -o $T/jsr_surface.off --name jsr",
         {"isovalue 0.234896", {"removed 8 small components", "8\nsmall components removed"}, "15140 triangles", {"volume 503657 nm^3", "volume 503657 nm³"}}},
        {"improve $T/jsr_surface.off -o $T/jsr.off --min-iterations 3 --name jsr",
         {"21.97 to 131.07", "15074 triangles"}},
        {"tetmesh $T/ttubule.off -o $T/ttubule.msh --hole 1", {"137556 tetrahedra, 36192 points, dihedral angles"}},
    };
    runSteps(steps, dir.file("em"), dir.path());

    // Section 7: all of it at once; the report's table and figures.
    const CommandResult run = runMyomesh("run --preset em-dyad " + dir.file("em/image.mrc") + " -o " + dir.file("run") + " --quiet");
    ASSERT_EQ(run.exitCode, 0) << run.err;
    const std::string report = readFileBytes(dir.file("run/report.md"));
    for (const std::string text : {"| jsr | 499605 | 503653 | +0.81 % | 503671 | +0.814 % | +0.00357 % |",
                                   "| ttubule | 1.42744e+06 | 1.43031e+06 | +0.201 % | 1.43021e+06 | +0.194 % | -0.00718 % |",
                                   "95002 tetrahedra", "15.67 nm", "16.87 nm"}) {
        EXPECT_NE(report.find(text), std::string::npos) << "report.md does not show: " << text;
        EXPECT_NE(tutorialText().find(text), std::string::npos) << "docs/tutorial.md does not show: " << text;
    }
}

} // namespace

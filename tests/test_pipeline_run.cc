// runPipeline driven by a fake StageRunner (no myomesh binary, no real stage): which stages
// it runs, skips and reruns, what it passes them, and what the manifest says; and the
// process runner (runStageProcess) on small programs.
#include "core/error.h"
#include "core/warnings.h"
#include "io/volume_file.h"
#include "pipeline/run_pipeline.h"
#include "pipeline/stage_process.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <openvdb/openvdb.h>

#include <algorithm>
#include <csignal>
#include <fstream>
#include <iostream>
#include <map>

using myomesh::test::fileExists;
using myomesh::test::ScratchDir;
using nlohmann::json;

namespace myomesh {
namespace {

/// A pipeline shaped like the em-dyad recipe's end: a label volume, a stage that runs only
/// when label 2 is there, a stage that reads that stage's output, one that does not, and
/// one that takes the skippable output as an optional input.
PipelineConfig fakePipeline(const std::string& input)
{
    PipelineConfig config;
    config.input = input;
    const auto stage = [](std::string name, std::vector<std::string> inputs, std::string output) {
        StageSpec s;
        s.name = name;
        s.command = name;
        s.inputs = std::move(inputs);
        s.output = std::move(output);
        return s;
    };
    config.stages.push_back(stage("segment", {"$input"}, "labels.vdb"));
    config.stages.push_back(stage("jsr", {"labels.vdb"}, "jsr.off"));
    config.stages.back().skipUnlessLabel = SkipUnlessLabel{"labels.vdb", 2, "jsr"};
    config.stages.push_back(stage("tetmesh_jsr", {"jsr.off"}, "jsr.node"));
    config.stages.push_back(stage("cell", {"labels.vdb"}, "cell.off"));
    config.stages.push_back(stage("compare", {"cell.off", "?jsr.off"}, "compare.txt"));
    return config;
}

/// A StageRunner that records its calls and writes each stage's output: "segment" writes a
/// label grid with the labels in `labels`. A stage in `outcomes` returns that instead.
struct FakeRunner {
    std::string dir;
    std::vector<int> labels{1, 2};
    std::map<std::string, StageRun> outcomes;
    std::map<std::string, json> results; ///< a stage's result, instead of {"stage": name}
    std::vector<std::string> calls;
    std::map<std::string, std::vector<std::string>> arguments;

    StageRunner runner()
    {
        return [this](const StageSpec& stage, const std::vector<std::string>& args, const std::string& logPath) {
            calls.push_back(stage.name);
            arguments[stage.name] = args;
            std::ofstream(logPath) << "running " << stage.name << "\n";
            if (outcomes.count(stage.name)) return outcomes.at(stage.name);
            const std::string output = dir + "/" + stage.output;
            if (stage.name == "segment") {
                openvdb::Int32Grid grid(0);
                for (std::size_t i = 0; i < labels.size(); ++i) grid.tree().setValue(openvdb::Coord(int(i), 0, 0), labels[i]);
                writeVolume(grid, output);
            } else {
                std::ofstream(output) << stage.name << "\n";
            }
            StageRun run;
            run.seconds = 0.25;
            run.peakMemoryMiB = 12.0;
            run.cpuSeconds = 0.5;
            run.result = results.count(stage.name) ? results.at(stage.name) : json{{"stage", stage.name}};
            return run;
        };
    }
};

class PipelineRun : public ::testing::Test {
protected:
    void SetUp() override
    {
        openvdb::initialize();
        std::ofstream(input.file("input.raw")) << "input bytes";
        fake.dir = run.path();
        options.runDir = run.path();
        options.quiet = true;
    }
    json runIt() { return runPipeline(config, options, fake.runner()); }
    static const json& stageEntry(const json& manifest, const std::string& name)
    {
        for (const json& s : manifest["stages"])
            if (s["name"] == name) return s;
        throw std::runtime_error("no stage " + name + " in the manifest");
    }

    ScratchDir input, run;
    PipelineConfig config = fakePipeline(input.file("input.raw"));
    RunPipelineOptions options;
    FakeRunner fake;
};

const std::vector<std::string> allStages = {"segment", "jsr", "tetmesh_jsr", "cell", "compare"};

TEST_F(PipelineRun, RunsEveryStageInOrderAndRecordsItsRun)
{
    const json manifest = runIt();
    EXPECT_EQ(fake.calls, allStages);
    ASSERT_EQ(manifest["stages"].size(), 5u);
    const json& segment = stageEntry(manifest, "segment");
    EXPECT_EQ(segment["seconds"], 0.25);
    EXPECT_EQ(segment["peak_memory_mib"], 12.0);
    EXPECT_EQ(segment["cpu_seconds"], 0.5);
    EXPECT_EQ(segment["result"], (json{{"stage", "segment"}}));
    EXPECT_EQ(segment["output"], "labels.vdb");
    EXPECT_EQ(segment["command_line"], "myomesh segment " + input.file("input.raw") + " -o " + run.file("labels.vdb"));
    EXPECT_EQ(manifest["input"], input.file("input.raw"));
    EXPECT_EQ(manifest["input_checksum_fnv1a64"], fileChecksum(input.file("input.raw")));
    EXPECT_FALSE(manifest.contains("failed_stage"));
    EXPECT_FALSE(stageEntry(manifest, "compare").contains("dropped_inputs"));
    EXPECT_EQ(manifest["warnings"], json::array());
    EXPECT_EQ(readJsonFile(run.file("manifest.json")), manifest);
    const json segmentJson = readJsonFile(run.file("segment.json"));
    EXPECT_EQ(segmentJson["result"], segment["result"]);
    EXPECT_EQ(segmentJson["seconds_wall"], 0.25);
    // Optional inputs are passed as plain files when their stage ran.
    const std::vector<std::string>& compareArgs = fake.arguments["compare"];
    EXPECT_NE(std::find(compareArgs.begin(), compareArgs.end(), run.file("jsr.off")), compareArgs.end());
}

TEST_F(PipelineRun, SkipsByLabelAndDropsOptionalInputs)
{
    fake.labels = {1}; // no jSR
    std::ofstream(run.file("jsr.off")) << "left by an earlier run on other data\n";
    const json manifest = runIt();
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"segment", "cell", "compare"}));
    const std::string reason = "labels.vdb has no voxel of label 2 (jsr)";
    EXPECT_EQ(stageEntry(manifest, "jsr")["skipped"], reason);
    // A stage that reads a skipped stage's output is skipped for the same reason.
    EXPECT_EQ(stageEntry(manifest, "tetmesh_jsr")["skipped"], reason);
    EXPECT_EQ(readJsonFile(run.file("jsr.json")), (json{{"skipped", reason}}));
    EXPECT_FALSE(fileExists(run.file("jsr.off"))) << "a skipped stage's old output is removed";
    const json& compare = stageEntry(manifest, "compare");
    EXPECT_FALSE(compare.contains("skipped"));
    EXPECT_EQ(compare["dropped_inputs"], json::array({"jsr.off"}));
    const std::vector<std::string>& args = fake.arguments["compare"];
    EXPECT_EQ(std::find(args.begin(), args.end(), run.file("jsr.off")), args.end());
    EXPECT_NE(std::find(args.begin(), args.end(), run.file("cell.off")), args.end());
}

TEST_F(PipelineRun, ResumesFromTheFirstStageThatIsNotUpToDate)
{
    runIt();
    fake.calls.clear();
    json manifest = runIt();
    EXPECT_TRUE(fake.calls.empty());
    for (const std::string& name : allStages) {
        EXPECT_EQ(stageEntry(manifest, name)["up_to_date"], true) << name;
        EXPECT_EQ(stageEntry(manifest, name)["rerun"], false) << name;
    }
    // A changed output makes its stage, and only it, out of date (the later stages' inputs
    // are then rewritten, which makes them out of date in turn).
    std::ofstream(run.file("cell.off")) << "edited\n";
    manifest = runIt();
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"cell", "compare"}));
    EXPECT_EQ(stageEntry(manifest, "segment")["up_to_date"], true);
    EXPECT_FALSE(stageEntry(manifest, "cell").contains("up_to_date"));
}

TEST_F(PipelineRun, FromStageRunsItAndTheLaterOnes)
{
    runIt();
    fake.calls.clear();
    options.fromStage = "cell";
    const json manifest = runIt();
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"cell", "compare"}));
    const json& segment = stageEntry(manifest, "segment");
    EXPECT_EQ(segment["rerun"], false);
    EXPECT_FALSE(segment.contains("up_to_date"));
    EXPECT_EQ(segment["result"], (json{{"stage", "segment"}})) << "read back from segment.json";
    EXPECT_EQ(segment["seconds"], 0.25);
    EXPECT_FALSE(stageEntry(manifest, "cell").contains("rerun"));

    options.fromStage = "nonesuch";
    EXPECT_THROW(runIt(), Error);
}

TEST_F(PipelineRun, SingleStageRunsOnlyThatStage)
{
    runIt();
    fake.calls.clear();
    options.onlyStages = {"jsr"};
    const json manifest = runIt();
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"jsr"}));
    EXPECT_EQ(stageEntry(manifest, "compare")["rerun"], false);
    EXPECT_EQ(manifest["stages"].size(), 5u);

    options.onlyStages = {"nonesuch"};
    EXPECT_THROW(runIt(), Error);
}

TEST_F(PipelineRun, PartialRunNeedsTheEarlierStagesFiles)
{
    options.onlyStages = {"cell"};
    try {
        runIt();
        FAIL() << "ran without labels.vdb";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("run the earlier stages first"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(fake.calls.empty());
}

TEST_F(PipelineRun, FailedStageEndsTheRunAndKeepsTheEarlierStages)
{
    StageRun failed;
    failed.exitCode = 1;
    failed.seconds = 0.1;
    failed.errorMessage = "cell.off: no triangles";
    fake.outcomes["cell"] = failed;
    const json manifest = runIt();
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"segment", "jsr", "tetmesh_jsr", "cell"}));
    ASSERT_EQ(manifest["stages"].size(), 4u) << "the stages after the failed one are not listed";
    EXPECT_EQ(manifest["failed_stage"], (json{{"name", "cell"}, {"error", "cell.off: no triangles"}, {"log", run.file("cell.log")}}));
    const json& cell = stageEntry(manifest, "cell");
    EXPECT_EQ(cell["exit_code"], 1);
    EXPECT_EQ(cell["error"], "cell.off: no triangles");
    EXPECT_FALSE(cell.contains("result"));
    EXPECT_FALSE(fileExists(run.file("cell.json"))) << "a failed stage is never taken for done";
    EXPECT_TRUE(fileExists(run.file("segment.json")));
    EXPECT_TRUE(fileExists(run.file("labels.vdb")));
    EXPECT_EQ(readJsonFile(run.file("manifest.json")), manifest);

    // Without an error line the exit status is the error; the run resumes at the failed stage.
    failed.errorMessage.clear();
    failed.exitCode = 3;
    fake.outcomes["cell"] = failed;
    fake.calls.clear();
    const json again = runIt();
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"cell"}));
    EXPECT_EQ(again["failed_stage"]["error"], "failed with exit status 3");
}

TEST_F(PipelineRun, CrashedStageIsAFailedStageWithItsSignal)
{
    // The real process runner on a child that dies of SIGSEGV.
    const StageRunner crashing = [this](const StageSpec& stage, const std::vector<std::string>& args, const std::string& logPath) {
        if (stage.name != "jsr") return fake.runner()(stage, args, logPath);
        fake.calls.push_back(stage.name);
        StageProcessOptions process;
        process.executable = "/bin/sh";
        process.argv = {"sh", "-c", "ulimit -c 0; kill -SEGV $$"};
        process.logPath = logPath;
        process.stdoutPath = logPath + ".stdout";
        return runStageProcess(process);
    };
    const json manifest = runPipeline(config, options, crashing);
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"segment", "jsr"}));
    const json& jsr = stageEntry(manifest, "jsr");
    EXPECT_EQ(jsr["exit_code"], 128 + SIGSEGV);
    EXPECT_EQ(jsr["error"], std::string("crashed (") + strsignal(SIGSEGV) + ")");
    EXPECT_EQ(manifest["failed_stage"]["name"], "jsr");
    EXPECT_FALSE(fileExists(run.file("jsr.log.stdout")));
}

TEST_F(PipelineRun, InterruptedStageStopsTheRun)
{
    StageRun interrupted;
    interrupted.exitCode = 128 + SIGINT;
    interrupted.interruptedBy = SIGINT;
    fake.outcomes["cell"] = interrupted;
    const json manifest = runIt();
    EXPECT_EQ(fake.calls.back(), "cell");
    EXPECT_EQ(manifest["interrupted"],
              (json{{"signal", "SIGINT"}, {"signal_number", SIGINT}, {"stage", "cell"}, {"stage_finished", false}}));
    EXPECT_EQ(stageEntry(manifest, "cell")["interrupted"], "SIGINT");
    EXPECT_FALSE(manifest.contains("failed_stage"));
}

TEST_F(PipelineRun, GathersTheStagesWarnings)
{
    fake.results["segment"] = {{"warnings", warningsJson({{"labels", "only 3 voxels of label 2"}})}};
    fake.results["cell"] = {{"warnings", warningsJson({{"cell.off", "open surface"}, {"cell.off", "thin"}})}};
    json manifest = runIt();
    EXPECT_EQ(fake.calls, allStages);
    EXPECT_EQ(manifest["warnings"], (json{{{"stage", "segment"}, {"subject", "labels"}, {"message", "only 3 voxels of label 2"}},
                                          {{"stage", "cell"}, {"subject", "cell.off"}, {"message", "open surface"}},
                                          {{"stage", "cell"}, {"subject", "cell.off"}, {"message", "thin"}}}));
    // Resumed stages' warnings are read back from their results.
    fake.calls.clear();
    EXPECT_EQ(runIt()["warnings"], manifest["warnings"]);
    EXPECT_TRUE(fake.calls.empty());

    // --strict: the first stage with warnings is the failed stage, its result kept.
    options.strict = true;
    options.fromStage = "segment";
    fake.calls.clear();
    manifest = runIt();
    EXPECT_EQ(fake.calls, (std::vector<std::string>{"segment"}));
    EXPECT_EQ(manifest["failed_stage"]["name"], "segment");
    EXPECT_EQ(manifest["failed_stage"]["error"], "--strict: 1 warning, the first: labels: only 3 voxels of label 2");
    EXPECT_EQ(manifest["warnings"].size(), 1u);
}

// ------------------------------------------------------------------ the process runner

StageRun runProgram(const ScratchDir& dir, const std::string& executable, std::vector<std::string> argv)
{
    StageProcessOptions process;
    process.executable = executable;
    process.argv = std::move(argv);
    process.logPath = dir.file("stage.log");
    process.stdoutPath = dir.file("stage.stdout");
    return runStageProcess(process);
}

TEST(StageProcess, ExitStatusTimesAndMemory)
{
    ScratchDir dir;
    const StageRun ok = runProgram(dir, "/bin/true", {"true"});
    EXPECT_EQ(ok.exitCode, 0);
    EXPECT_TRUE(ok.result.is_null()) << "an empty stdout is no result";
    EXPECT_EQ(ok.errorMessage, "");
    EXPECT_EQ(ok.interruptedBy, 0);
    EXPECT_GT(ok.seconds, 0.0);
    EXPECT_GE(ok.cpuSeconds, 0.0);
    EXPECT_GT(ok.peakMemoryMiB, 0.0);
    EXPECT_FALSE(fileExists(dir.file("stage.stdout")));
    EXPECT_TRUE(fileExists(dir.file("stage.log")));

    EXPECT_EQ(runProgram(dir, "/bin/false", {"false"}).exitCode, 1);
    EXPECT_EQ(runProgram(dir, "/nonexistent/program", {"program"}).exitCode, 127);
}

TEST(StageProcess, ResultAndErrorLine)
{
    ScratchDir dir;
    const StageRun ok = runProgram(dir, "/bin/sh", {"sh", "-c", "echo '{\"cells\": 2}'; echo note >&2"});
    EXPECT_EQ(ok.result, (json{{"cells", 2}}));
    EXPECT_EQ(myomesh::test::readFileBytes(dir.file("stage.log")), "note\n");

    const StageRun failed = runProgram(
        dir, "/bin/sh", {"sh", "-c", "echo '{}'; echo 'myomesh: error: first' >&2; echo 'myomesh: error: in.vdb: bad' >&2; exit 2"});
    EXPECT_EQ(failed.exitCode, 2);
    EXPECT_EQ(failed.errorMessage, "in.vdb: bad");
    EXPECT_TRUE(failed.result.is_null()) << "a failed stage has no result";

    const StageRun killed = runProgram(dir, "/bin/sh", {"sh", "-c", "kill -KILL $$"});
    EXPECT_EQ(killed.exitCode, 128 + SIGKILL);
    EXPECT_EQ(killed.errorMessage, std::string("crashed (") + strsignal(SIGKILL) + ")");
}

TEST(StageProcess, ForkRunsChildMainOnlyWithoutNewThreads)
{
    ScratchDir dir;
    StageProcessOptions process;
    process.executable = "/bin/false";
    process.argv = {"myomesh", "stage"};
    process.logPath = dir.file("stage.log");
    process.stdoutPath = dir.file("stage.stdout");
    process.childMain = [](int argc, const char* const* argv) {
        std::cout << json{{"argc", argc}, {"command", argv[1]}} << "\n";
        std::cerr << "in the fork\n";
        return 0;
    };
    process.forkableThreads = processThreadCount();
    ASSERT_GT(process.forkableThreads, 0u);
    const StageRun forked = runStageProcess(process);
    EXPECT_EQ(forked.exitCode, 0);
    EXPECT_EQ(forked.result, (json{{"argc", 2}, {"command", "stage"}}));
    EXPECT_EQ(myomesh::test::readFileBytes(dir.file("stage.log")), "in the fork\n");

    // With threads the fork would not carry, the child execs the executable instead.
    process.forkableThreads = processThreadCount() + 1;
    EXPECT_EQ(runStageProcess(process).exitCode, 1);
}

} // namespace
} // namespace myomesh

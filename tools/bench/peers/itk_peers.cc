// The ITK peers of the myomesh benchmarks, timed on the same volume (a MetaImage .mhd):
// BilateralImageFilter, CurvatureAnisotropicDiffusionImageFilter (per iteration) and
// FastMarchingImageFilter (one seed at the centre, speed image given). Prints JSON.
// Built and run by tools/bench/run_preprocess.sh; not part of the myomesh build.
#include <itkBilateralImageFilter.h>
#include <itkCurvatureAnisotropicDiffusionImageFilter.h>
#include <itkFastMarchingImageFilter.h>
#include <itkImageFileReader.h>
#include <itkMultiThreaderBase.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <iostream>

using Image = itk::Image<float, 3>;

static double since(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int main(int argc, char** argv)
{
    if (argc < 2) { std::cerr << "usage: itk_peers VOLUME.mhd [threads] [diffusion-iterations] [filters|fast-marching]\n"; return 2; }
    const int threads = argc > 2 ? std::atoi(argv[2]) : 2;
    const int iterations = argc > 3 ? std::atoi(argv[3]) : 5;
    const bool filters = !(argc > 4 && std::string(argv[4]) == "fast-marching");
    itk::MultiThreaderBase::SetGlobalDefaultNumberOfThreads(threads);
    auto reader = itk::ImageFileReader<Image>::New();
    reader->SetFileName(argv[1]);
    reader->Update();
    Image::Pointer image = reader->GetOutput();

    std::cout << "{\n  \"threads\": " << threads << ",\n";
    if (filters) {
        auto f = itk::BilateralImageFilter<Image, Image>::New();
        f->SetInput(image);
        f->SetDomainSigma(1.0);
        f->SetDomainMu(2.0); // radius = ceil(mu * sigma) = 2: the same 5^3 window as myomesh
        f->SetRangeSigma(0.24);
        const auto t0 = std::chrono::steady_clock::now();
        f->Update();
        std::cout << "  \"bilateral_seconds\": " << since(t0) << ",\n";
    }
    if (filters) {
        auto f = itk::CurvatureAnisotropicDiffusionImageFilter<Image, Image>::New();
        f->SetInput(image);
        f->SetNumberOfIterations(iterations);
        f->SetTimeStep(0.0625); // ITK's stable bound for 3D
        f->SetConductanceParameter(1.0);
        const auto t0 = std::chrono::steady_clock::now();
        f->Update();
        std::cout << "  \"diffusion_seconds_per_iteration\": " << since(t0) / iterations << ",\n";
    }
    {
        using FM = itk::FastMarchingImageFilter<Image, Image>;
        auto f = FM::New();
        f->SetInput(image); // the speed image
        auto seeds = FM::NodeContainer::New();
        FM::NodeType node;
        const auto size = image->GetLargestPossibleRegion().GetSize();
        Image::IndexType centre;
        for (int a = 0; a < 3; ++a) centre[a] = long(size[a] / 2);
        node.SetIndex(centre);
        node.SetValue(0.0);
        seeds->InsertElement(0, node);
        f->SetTrialPoints(seeds);
        f->SetOutputSize(size);
        f->SetStoppingValue(1e30);
        const auto t0 = std::chrono::steady_clock::now();
        f->Update();
        std::cout << "  \"fast_marching_seconds\": " << since(t0) << "\n";
    }
    std::cout << "}" << std::endl;
    return 0;
}

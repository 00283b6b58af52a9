// The depth estimators compared on the built-in scenes (bench/depth_compare.h):
//   build/bench/ibr_depth_compare [--size WxH] [--samples N] [--only sweep|patchmatch]
//                                 [--geometric-iterations N] [SCENE ...]
// prints a markdown table.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "bench/depth_compare.h"

int main(int argc, char** argv) {
  ibr::DepthCompareOptions options;
  std::string only;
  int geometric = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--size" && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%dx%d", &options.width, &options.height) != 2) return 2;
    } else if (arg == "--samples" && i + 1 < argc) {
      options.samples = std::atoi(argv[++i]);
    } else if (arg == "--geometric-iterations" && i + 1 < argc) {
      geometric = std::atoi(argv[++i]);
    } else if (arg == "--only" && i + 1 < argc) {
      only = argv[++i];
    } else if (!arg.empty() && arg[0] == '-') {
      std::cerr << "usage: ibr_depth_compare [--size WxH] [--samples N] "
                   "[--only sweep|patchmatch] [--geometric-iterations N] [SCENE ...]\n";
      return 2;
    } else {
      options.scenes.push_back(arg);
    }
  }
  if (options.samples < 1) return 2;
  ibr::ReferenceDepthOptions sweep, patch_match;
  patch_match.estimator = ibr::DepthEstimator::kPatchMatch;
  if (geometric >= 0) patch_match.patch_match.geometric_iterations = geometric;
  std::vector<ibr::ReferenceDepthOptions> estimators;
  if (only != "patchmatch") estimators.push_back(sweep);
  if (only != "sweep") estimators.push_back(patch_match);
  std::cout << ibr::DepthCompareTable(ibr::CompareDepthEstimators(options, estimators));
  return 0;
}

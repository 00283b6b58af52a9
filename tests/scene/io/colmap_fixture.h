#ifndef IBR_TESTS_SCENE_IO_COLMAP_FIXTURE_H_
#define IBR_TESTS_SCENE_IO_COLMAP_FIXTURE_H_

#include <map>

#include "scene/camera.h"
#include "scene/io/colmap_model.h"

namespace ibr::testing {

// A small reconstruction: cameras 1 (SIMPLE_PINHOLE) and 3 (`second_model`,
// PINHOLE or OPENCV), four images with sparse ids 10, 12, 14, 16 named
// views/im{0..3}.{jpg,png}, and 40 points at depths 3 to 7 that every image
// observes exactly (COLMAP pixel convention, which is ours), plus one
// untriangulated observation each.
struct ColmapFixture {
  ColmapModel model;
  std::map<CameraId, Intrinsics> pinhole;  // the cameras' pinhole part
};

ColmapFixture MakeColmapFixture(ColmapCameraModel second_model = ColmapCameraModel::kPinhole);

// Every field of two models, exactly: the binary format keeps doubles bit for
// bit and the text format writes 17 significant digits, so both read back equal.
void ExpectSameColmapModel(const ColmapModel& a, const ColmapModel& b);

}  // namespace ibr::testing

#endif  // IBR_TESTS_SCENE_IO_COLMAP_FIXTURE_H_

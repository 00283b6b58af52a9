// Links the tracker library alone, so that layering_test.sh can check with
// ldd what it pulls in (no OpenCV, no OpenMP).
#include "tracker/memory_directory.h"
#include "tracker/tracker_service.h"

int main() {
  ibr::MemoryDirectory directory;
  ibr::TrackerService service(&directory);
  return 0;
}

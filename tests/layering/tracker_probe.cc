// Links the tracker library alone, so that layering_test.sh can check with
// ldd what it pulls in (no OpenCV, no OpenMP).
#include "tracker/directory.h"
#include "tracker/tracker_service.h"

int main() {
  ibr::Directory directory;
  ibr::TrackerService service(&directory);
  return 0;
}

#ifndef IBR_BUFFER_TWO_LEVEL_BUFFER_H_
#define IBR_BUFFER_TWO_LEVEL_BUFFER_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "common/ids.h"

namespace ibr {

// The states of a reference image in the local buffer (thesis §4.3.2, Fig. 4.1).
enum class ImageState {
  kRemote,        // not here
  kTransmission,  // required: holds a communication slot, bytes arriving
  kBuffered,      // fully arrived, in the communication buffer
  kTexture,       // in the texture buffer, read by the renderer
};
const char* ImageStateName(ImageState state);

// The payload of a buffered image, opaque to the buffer (decoded pixels in the
// viewer, nothing in the simulator).
using ImagePayload = std::shared_ptr<const void>;

// The two-level buffer of thesis §4.2-4.3: one pool of slots split by a
// slot-pointer array into a texture buffer (the first `texture_slots`
// positions: what one rendering uses) and a communication buffer (the rest:
// transfers in progress and arrived images waiting). Images are their scene
// indices, RefIndex 0..num_images-1; a metadata array indexed by image holds each
// image's state and position, so every action is O(1) and moving an image
// between the buffers swaps two pointers, never image data.
//
// Each action of Fig. 4.1 is a method; one that Fig. 4.1 does not allow from
// the image's current state (or that has no slot to use) changes nothing and
// returns FAILED_PRECONDITION naming the action, the image and its state.
// Not thread-safe: the buffer manager owns it on one thread.
class TwoLevelBuffer {
 public:
  TwoLevelBuffer(int num_images, int texture_slots, int communication_slots);

  int num_images() const { return static_cast<int>(meta_.size()); }
  int texture_slots() const { return texture_slots_; }
  int communication_slots() const {
    return static_cast<int>(slot_of_position_.size()) - texture_slots_;
  }
  ImageState state(RefIndex image) const { return meta(image).state; }
  // Bytes received and expected of an image in transmission (0, 0 otherwise).
  uint64_t received(RefIndex image) const;
  uint64_t expected(RefIndex image) const;
  // The slot (0..texture+communication-1) an image occupies, -1 if remote.
  // A slot stays with its image across promotion and demotion.
  int slot(RefIndex image) const;
  const ImagePayload& payload(RefIndex image) const;

  int FreeTextureSlots() const;
  int FreeCommunicationSlots() const;
  // Images in the texture buffer, by position.
  std::vector<RefIndex> TextureImages() const;
  // Images in the communication buffer in the given state, by position.
  std::vector<RefIndex> CommunicationImages(ImageState state) const;

  // Require: Remote -> Transmission, into a free communication slot.
  absl::Status Require(RefIndex image, uint64_t expected_bytes = 0);
  // Arrive: bytes of an image in transmission. While `received` < `expected`
  // it is a partial arrival (progress only); at `received` == `expected` the
  // image is Buffered with its payload.
  absl::Status Arrive(RefIndex image, uint64_t received, uint64_t expected,
                      ImagePayload payload = {});
  // Promote: Buffered -> Texture, into a free texture slot.
  absl::Status Promote(RefIndex image);
  // Demote: Texture -> Buffered, into a free communication slot.
  absl::Status Demote(RefIndex image);
  // Promote and Demote at once, swapping the two images' positions: needs no
  // free slot (the usual case once the buffer is full).
  absl::Status Swap(RefIndex promote, RefIndex demote);
  // Remove: Buffered -> Remote, freeing its communication slot. Images in the
  // texture buffer are never removed directly (demote them first), so the
  // texture set stays consistent.
  absl::Status Remove(RefIndex image);
  // Cancel: Transmission -> Remote, freeing the slot. Active (the image is no
  // longer ideal) and passive (the transfer failed, or its bytes did not verify
  // or decode) cancels are the same move; the buffer manager counts them apart.
  absl::Status Cancel(RefIndex image);

 private:
  struct Slot {
    RefIndex image;  // invalid when the slot is free
    uint64_t received = 0;
    uint64_t expected = 0;
    ImagePayload payload;
  };
  struct Meta {
    ImageState state = ImageState::kRemote;
    int position = -1;  // index into slot_of_position_, -1 when remote
  };

  const Meta& meta(RefIndex image) const { return meta_[image.value()]; }
  Meta& meta(RefIndex image) { return meta_[image.value()]; }
  absl::Status Forbidden(const char* action, RefIndex image, const char* why) const;
  int FreePosition(int begin, int end) const;
  void SwapPositions(int a, int b);
  void Release(RefIndex image);

  int texture_slots_;
  std::vector<Slot> slots_;            // the buffer slots array
  std::vector<int> slot_of_position_;  // the slot pointer array: first texture_slots_ are texture
  std::vector<Meta> meta_;             // the metadata array, indexed by image
};

}  // namespace ibr

#endif  // IBR_BUFFER_TWO_LEVEL_BUFFER_H_

#include "buffer/two_level_buffer.h"

#include <glog/logging.h>

#include "absl/strings/str_format.h"

namespace ibr {

const char* ImageStateName(ImageState state) {
  switch (state) {
    case ImageState::kRemote:
      return "Remote";
    case ImageState::kTransmission:
      return "Transmission";
    case ImageState::kBuffered:
      return "Buffered";
    case ImageState::kTexture:
      return "Texture";
  }
  return "?";
}

TwoLevelBuffer::TwoLevelBuffer(int num_images, int texture_slots, int communication_slots)
    : texture_slots_(texture_slots),
      slots_(static_cast<size_t>(texture_slots + communication_slots)),
      slot_of_position_(slots_.size()),
      meta_(static_cast<size_t>(num_images)) {
  CHECK_GE(num_images, 0);
  CHECK_GE(texture_slots, 1);
  CHECK_GE(communication_slots, 1);
  for (size_t i = 0; i < slot_of_position_.size(); ++i) slot_of_position_[i] = static_cast<int>(i);
}

uint64_t TwoLevelBuffer::received(RefIndex image) const {
  return meta(image).state == ImageState::kTransmission
             ? slots_[slot_of_position_[meta(image).position]].received
             : 0;
}

uint64_t TwoLevelBuffer::expected(RefIndex image) const {
  return meta(image).state == ImageState::kTransmission
             ? slots_[slot_of_position_[meta(image).position]].expected
             : 0;
}

int TwoLevelBuffer::slot(RefIndex image) const {
  const int position = meta(image).position;
  return position < 0 ? -1 : slot_of_position_[position];
}

const ImagePayload& TwoLevelBuffer::payload(RefIndex image) const {
  static const ImagePayload kNone;
  const int s = slot(image);
  return s < 0 ? kNone : slots_[s].payload;
}

int TwoLevelBuffer::FreePosition(int begin, int end) const {
  for (int p = begin; p < end; ++p) {
    if (!slots_[slot_of_position_[p]].image.IsValid()) return p;
  }
  return -1;
}

int TwoLevelBuffer::FreeTextureSlots() const {
  int n = 0;
  for (int p = 0; p < texture_slots_; ++p) n += !slots_[slot_of_position_[p]].image.IsValid();
  return n;
}

int TwoLevelBuffer::FreeCommunicationSlots() const {
  int n = 0;
  for (size_t p = texture_slots_; p < slot_of_position_.size(); ++p) {
    n += !slots_[slot_of_position_[p]].image.IsValid();
  }
  return n;
}

std::vector<RefIndex> TwoLevelBuffer::TextureImages() const {
  std::vector<RefIndex> images;
  for (int p = 0; p < texture_slots_; ++p) {
    const RefIndex image = slots_[slot_of_position_[p]].image;
    if (image.IsValid()) images.push_back(image);
  }
  return images;
}

std::vector<RefIndex> TwoLevelBuffer::CommunicationImages(ImageState state) const {
  std::vector<RefIndex> images;
  for (size_t p = texture_slots_; p < slot_of_position_.size(); ++p) {
    const RefIndex image = slots_[slot_of_position_[p]].image;
    if (image.IsValid() && meta(image).state == state) images.push_back(image);
  }
  return images;
}

absl::Status TwoLevelBuffer::Forbidden(const char* action, RefIndex image, const char* why) const {
  return absl::FailedPreconditionError(absl::StrFormat(
      "%s image %d: %s (it is %s)", action, image.value(), why, ImageStateName(meta(image).state)));
}

void TwoLevelBuffer::SwapPositions(int a, int b) {
  std::swap(slot_of_position_[a], slot_of_position_[b]);
  for (int p : {a, b}) {
    const RefIndex image = slots_[slot_of_position_[p]].image;
    if (image.IsValid()) meta(image).position = p;
  }
}

void TwoLevelBuffer::Release(RefIndex image) {
  slots_[slot_of_position_[meta(image).position]] = Slot();
  meta(image) = Meta();
}

absl::Status TwoLevelBuffer::Require(RefIndex image, uint64_t expected_bytes) {
  CHECK_LT(image.value(), meta_.size()) << image;
  if (meta(image).state != ImageState::kRemote) {
    return Forbidden("Require", image, "only a remote image can be required");
  }
  const int p = FreePosition(texture_slots_, static_cast<int>(slot_of_position_.size()));
  if (p < 0) return Forbidden("Require", image, "no free communication slot");
  slots_[slot_of_position_[p]] = Slot{image, 0, expected_bytes, {}};
  meta(image) = Meta{ImageState::kTransmission, p};
  return absl::OkStatus();
}

absl::Status TwoLevelBuffer::Arrive(RefIndex image, uint64_t received, uint64_t expected,
                                    ImagePayload payload) {
  CHECK_LT(image.value(), meta_.size()) << image;
  if (meta(image).state != ImageState::kTransmission) {
    return Forbidden("Arrive", image, "only an image in transmission can arrive");
  }
  Slot& slot = slots_[slot_of_position_[meta(image).position]];
  if (received > expected || received < slot.received) {
    return Forbidden("Arrive", image, "received bytes must grow up to the expected size");
  }
  slot.received = received;
  slot.expected = expected;
  if (received == expected) {
    slot.payload = std::move(payload);
    meta(image).state = ImageState::kBuffered;
  }
  return absl::OkStatus();
}

absl::Status TwoLevelBuffer::Promote(RefIndex image) {
  CHECK_LT(image.value(), meta_.size()) << image;
  if (meta(image).state != ImageState::kBuffered) {
    return Forbidden("Promote", image, "only a buffered image can be promoted");
  }
  const int p = FreePosition(0, texture_slots_);
  if (p < 0) return Forbidden("Promote", image, "no free texture slot (swap instead)");
  SwapPositions(p, meta(image).position);
  meta(image).state = ImageState::kTexture;
  return absl::OkStatus();
}

absl::Status TwoLevelBuffer::Demote(RefIndex image) {
  CHECK_LT(image.value(), meta_.size()) << image;
  if (meta(image).state != ImageState::kTexture) {
    return Forbidden("Demote", image, "only a texture image can be demoted");
  }
  const int p = FreePosition(texture_slots_, static_cast<int>(slot_of_position_.size()));
  if (p < 0) return Forbidden("Demote", image, "no free communication slot (swap instead)");
  SwapPositions(p, meta(image).position);
  meta(image).state = ImageState::kBuffered;
  return absl::OkStatus();
}

absl::Status TwoLevelBuffer::Swap(RefIndex promote, RefIndex demote) {
  CHECK_LT(promote.value(), meta_.size()) << promote;
  CHECK_LT(demote.value(), meta_.size()) << demote;
  if (meta(promote).state != ImageState::kBuffered) {
    return Forbidden("Promote", promote, "only a buffered image can be promoted");
  }
  if (meta(demote).state != ImageState::kTexture) {
    return Forbidden("Demote", demote, "only a texture image can be demoted");
  }
  SwapPositions(meta(promote).position, meta(demote).position);
  meta(promote).state = ImageState::kTexture;
  meta(demote).state = ImageState::kBuffered;
  return absl::OkStatus();
}

absl::Status TwoLevelBuffer::Remove(RefIndex image) {
  CHECK_LT(image.value(), meta_.size()) << image;
  if (meta(image).state != ImageState::kBuffered) {
    return Forbidden("Remove", image,
                     "only a buffered image in the communication buffer can be removed");
  }
  Release(image);
  return absl::OkStatus();
}

absl::Status TwoLevelBuffer::Cancel(RefIndex image) {
  CHECK_LT(image.value(), meta_.size()) << image;
  if (meta(image).state != ImageState::kTransmission) {
    return Forbidden("Cancel", image, "only an image in transmission can be cancelled");
  }
  Release(image);
  return absl::OkStatus();
}

}  // namespace ibr

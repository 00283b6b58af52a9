#ifndef IBR_COMMON_IDS_H_
#define IBR_COMMON_IDS_H_

#include <compare>
#include <cstdint>
#include <functional>
#include <limits>
#include <ostream>

namespace ibr {

// A strongly typed integer id with an invalid sentinel, so that an image id can
// never be passed where a camera id is expected, and "no id" is explicit.
template <typename Tag>
class Id {
 public:
  using ValueType = uint32_t;
  static constexpr ValueType kInvalidValue = std::numeric_limits<ValueType>::max();

  constexpr Id() = default;
  constexpr explicit Id(ValueType value) : value_(value) {}

  static constexpr Id Invalid() { return Id(); }
  constexpr bool IsValid() const { return value_ != kInvalidValue; }
  constexpr ValueType value() const { return value_; }

  constexpr auto operator<=>(const Id&) const = default;

 private:
  ValueType value_ = kInvalidValue;
};

template <typename Tag>
std::ostream& operator<<(std::ostream& os, Id<Tag> id) {
  return id.IsValid() ? (os << id.value()) : (os << "<invalid>");
}

using ImageId = Id<struct ImageIdTag>;
using CameraId = Id<struct CameraIdTag>;
// A reference image's position in its scene manifest's `images` (0-based): the
// dense index the ranking and the buffer work with, where ImageId is the name
// the manifest and the wire give the image.
using RefIndex = Id<struct RefIndexTag>;

}  // namespace ibr

template <typename Tag>
struct std::hash<ibr::Id<Tag>> {
  size_t operator()(ibr::Id<Tag> id) const noexcept { return std::hash<uint32_t>()(id.value()); }
};

#endif  // IBR_COMMON_IDS_H_

#ifndef IBR_COMMON_SHA256_H_
#define IBR_COMMON_SHA256_H_

#include <memory>
#include <string>
#include "absl/strings/string_view.h"

namespace ibr {

// SHA-256 of `data` as 64 lower-case hexadecimal characters.
std::string Sha256Hex(absl::string_view data);

// Incremental SHA-256, for data that arrives in chunks.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void Update(absl::string_view data);
  // Returns the digest as lower-case hex; the object must not be used afterwards.
  std::string FinishHex();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace ibr

#endif  // IBR_COMMON_SHA256_H_

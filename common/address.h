#ifndef IBR_COMMON_ADDRESS_H_
#define IBR_COMMON_ADDRESS_H_

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace ibr {

// Checks a network address as peers announce it: `host:port`, the host a DNS
// name or IPv4 address (letters, digits, '.', '-', '_'), or `[IPv6]:port`;
// the port 1..65535. INVALID_ARGUMENT says what is wrong, quoting at most the
// first 64 bytes of the address (ClipForMessage).
absl::Status ValidateHostPort(absl::string_view address);

// Text from a request, made safe to put in an error or a log line: at most
// `max_bytes` of it, then "...(N bytes)". A caller must not make a server
// echo megabytes back, or keep them in its logs.
std::string ClipForMessage(absl::string_view text, size_t max_bytes = 64);

}  // namespace ibr

#endif  // IBR_COMMON_ADDRESS_H_

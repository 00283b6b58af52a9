#ifndef IBR_TRACKER_REDIS_TLS_H_
#define IBR_TRACKER_REDIS_TLS_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace ibr {

// TLS to a Redis server (rediss://) for hiredis 0.14, which has none of its
// own: the connection to the server is OpenSSL's, and hiredis talks to one
// end of a socket pair (redisConnectFd) whose other end a thread relays to
// it. The thread ends, closing both, when either side closes.
struct RedisTls {
  std::string ca_pem;  // the CA the server's certificate must chain to
  // This client's certificate and key, for a Redis that asks for one
  // (tls-auth-clients); empty: none.
  std::string cert_pem, key_pem;
};

// Connects to host:port over TLS within `timeout`, the server's certificate
// checked against `tls.ca_pem` and `host` (a DNS name or an IP address in its
// subjectAltName); the descriptor hiredis is to use. UNAVAILABLE saying
// what failed (the connection, the handshake, the certificate).
absl::StatusOr<int> ConnectRedisTls(const std::string& host, int port, const RedisTls& tls,
                                    absl::Duration timeout);

}  // namespace ibr

#endif  // IBR_TRACKER_REDIS_TLS_H_

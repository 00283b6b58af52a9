#include "tracker/redis_tls.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <thread>

#include "absl/strings/str_cat.h"

namespace ibr {
namespace {

absl::Status Unavailable(const std::string& what) {
  char buffer[256] = "";
  if (const unsigned long code = ERR_get_error(); code != 0) {
    ERR_error_string_n(code, buffer, sizeof buffer);
  }
  ERR_clear_error();
  return absl::UnavailableError(buffer[0] ? absl::StrCat(what, ": ", buffer) : what);
}

// A TCP connection to host:port within `timeout`, blocking, with `timeout`
// on each read and write.
absl::StatusOr<int> ConnectTcp(const std::string& host, int port, absl::Duration timeout) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (const int error = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found);
      error != 0) {
    return absl::UnavailableError(absl::StrCat("cannot resolve ", host, ": ", gai_strerror(error)));
  }
  const int timeout_ms = static_cast<int>(absl::ToInt64Milliseconds(timeout));
  std::string why = "no address";
  int fd = -1;
  for (addrinfo* a = found; a != nullptr && fd < 0; a = a->ai_next) {
    fd = socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) continue;
    int error = connect(fd, a->ai_addr, a->ai_addrlen) == 0 ? 0 : errno;
    if (error == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      socklen_t size = sizeof error;
      error =
          poll(&p, 1, timeout_ms) == 1 && getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &size) == 0
              ? error
              : ETIMEDOUT;
    }
    if (error != 0) {
      why = std::strerror(error);
      close(fd);
      fd = -1;
    }
  }
  freeaddrinfo(found);
  if (fd < 0) return absl::UnavailableError(absl::StrCat("cannot connect: ", why));
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  const timeval tv{timeout_ms / 1000, (timeout_ms % 1000) * 1000};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  return fd;
}

// An SSL_CTX that trusts the certificates of `tls.ca_pem` and presents
// `tls`'s certificate, if any.
absl::StatusOr<SSL_CTX*> NewContext(const RedisTls& tls) {
  SSL_CTX* ctx = SSL_CTX_new(TLS_client_method());
  if (ctx == nullptr) return Unavailable("TLS");
  auto fail = [&](const std::string& what) {
    SSL_CTX_free(ctx);
    return Unavailable(what);
  };
  SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
  SSL_CTX_set_verify(ctx, SSL_VERIFY_PEER, nullptr);
  BIO* bio = BIO_new_mem_buf(tls.ca_pem.data(), static_cast<int>(tls.ca_pem.size()));
  int added = 0;
  while (X509* ca = PEM_read_bio_X509(bio, nullptr, nullptr, nullptr)) {
    added += X509_STORE_add_cert(SSL_CTX_get_cert_store(ctx), ca);
    X509_free(ca);
  }
  BIO_free(bio);
  ERR_clear_error();  // the end of the PEM
  if (added == 0) return fail("the CA for Redis's certificate holds no PEM certificate");
  if (!tls.cert_pem.empty()) {
    bio = BIO_new_mem_buf(tls.cert_pem.data(), static_cast<int>(tls.cert_pem.size()));
    X509* cert = PEM_read_bio_X509(bio, nullptr, nullptr, nullptr);
    BIO_free(bio);
    bio = BIO_new_mem_buf(tls.key_pem.data(), static_cast<int>(tls.key_pem.size()));
    EVP_PKEY* key = PEM_read_bio_PrivateKey(bio, nullptr, nullptr, nullptr);
    BIO_free(bio);
    const bool ok = cert != nullptr && key != nullptr && SSL_CTX_use_certificate(ctx, cert) == 1 &&
                    SSL_CTX_use_PrivateKey(ctx, key) == 1;
    X509_free(cert);
    EVP_PKEY_free(key);
    if (!ok) return fail("the client certificate for Redis");
  }
  return ctx;
}

bool WriteAll(int fd, const char* data, int size) {
  while (size > 0) {
    const ssize_t n = send(fd, data, static_cast<size_t>(size), MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    size -= static_cast<int>(n);
  }
  return true;
}

bool SslWriteAll(SSL* ssl, const char* data, int size) {
  while (size > 0) {
    const int n = SSL_write(ssl, data, size);
    if (n <= 0) return false;
    data += n;
    size -= n;
  }
  return true;
}

// Relays between hiredis's end of the pair (`local`) and the TLS connection
// until either closes, then frees both.
void Relay(SSL* ssl, SSL_CTX* ctx, int tcp, int local) {
  char buffer[16384];
  for (;;) {
    if (SSL_pending(ssl) == 0) {
      pollfd fds[2] = {{tcp, POLLIN, 0}, {local, POLLIN, 0}};
      if (poll(fds, 2, -1) < 0) {
        if (errno == EINTR) continue;
        break;
      }
      if (fds[1].revents != 0) {
        const ssize_t n = read(local, buffer, sizeof buffer);
        if (n <= 0 || !SslWriteAll(ssl, buffer, static_cast<int>(n))) break;
      }
      if (fds[0].revents == 0) continue;
    }
    const int n = SSL_read(ssl, buffer, sizeof buffer);
    if (n <= 0 || !WriteAll(local, buffer, n)) break;
  }
  close(local);
  SSL_shutdown(ssl);
  SSL_free(ssl);
  SSL_CTX_free(ctx);
  close(tcp);
  ERR_clear_error();
}

}  // namespace

absl::StatusOr<int> ConnectRedisTls(const std::string& host, int port, const RedisTls& tls,
                                    absl::Duration timeout) {
  absl::StatusOr<SSL_CTX*> ctx = NewContext(tls);
  if (!ctx.ok()) return ctx.status();
  absl::StatusOr<int> tcp = ConnectTcp(host, port, timeout);
  if (!tcp.ok()) {
    SSL_CTX_free(*ctx);
    return tcp.status();
  }
  SSL* ssl = SSL_new(*ctx);
  auto fail = [&](const std::string& what) {
    const long verify = ssl != nullptr ? SSL_get_verify_result(ssl) : X509_V_OK;
    absl::Status status =
        verify != X509_V_OK
            ? absl::UnavailableError(absl::StrCat(
                  what, ": Redis's certificate: ", X509_verify_cert_error_string(verify)))
            : Unavailable(what);
    SSL_free(ssl);
    SSL_CTX_free(*ctx);
    close(*tcp);
    ERR_clear_error();
    return status;
  };
  if (ssl == nullptr || SSL_set_fd(ssl, *tcp) != 1) return fail("TLS");
  // The name the certificate must carry: the address, or the DNS name (also
  // sent as SNI).
  in6_addr ip{};
  const bool is_ip =
      inet_pton(AF_INET, host.c_str(), &ip) == 1 || inet_pton(AF_INET6, host.c_str(), &ip) == 1;
  const bool named =
      is_ip ? X509_VERIFY_PARAM_set1_ip_asc(SSL_get0_param(ssl), host.c_str()) == 1
            : SSL_set1_host(ssl, host.c_str()) == 1 && SSL_set_tlsext_host_name(ssl, host.c_str());
  if (!named) return fail(absl::StrCat("TLS: the name ", host));
  if (SSL_connect(ssl) != 1) return fail("TLS handshake");
  int pair[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, pair) != 0) {
    return fail(absl::StrCat("socketpair: ", std::strerror(errno)));
  }
  std::thread(Relay, ssl, *ctx, *tcp, pair[1]).detach();
  return pair[0];
}

}  // namespace ibr

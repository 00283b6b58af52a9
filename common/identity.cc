#include "common/identity.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <openssl/bio.h>
#include <openssl/ec.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/status.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

template <typename T, void (*F)(T*)>
struct Deleter {
  void operator()(T* p) const { F(p); }
};
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Cert = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Crl = std::unique_ptr<X509_CRL, Deleter<X509_CRL, X509_CRL_free>>;
using Time = std::unique_ptr<ASN1_TIME, Deleter<ASN1_TIME, ASN1_TIME_free>>;

std::string OpenSslError(absl::string_view what) {
  char buffer[256] = "unknown error";
  if (unsigned long code = ERR_get_error(); code != 0) {
    ERR_error_string_n(code, buffer, sizeof buffer);
  }
  ERR_clear_error();
  return absl::StrCat(what, ": ", buffer);
}

// Writes `data` to `path` with `mode` via a temporary file in the same
// directory and a rename: a reader never sees half a key.
absl::Status WriteFileWithMode(const fs::path& path, absl::string_view data, mode_t mode) {
  const std::string tmp = path.string() + ".tmp-XXXXXX";
  std::vector<char> name(tmp.begin(), tmp.end());
  name.push_back('\0');
  const int fd = mkstemp(name.data());  // 0600
  if (fd < 0) return absl::InternalError(absl::StrCat(tmp, ": ", std::strerror(errno)));
  bool ok = fchmod(fd, mode) == 0;
  size_t done = 0;
  while (ok && done < data.size()) {
    const ssize_t n = write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) done += static_cast<size_t>(n);
  }
  ok = ok && fsync(fd) == 0;
  const int saved = errno;
  ok = close(fd) == 0 && ok;
  if (!ok || rename(name.data(), path.c_str()) != 0) {
    const int error = ok ? errno : saved;
    unlink(name.data());
    return absl::InternalError(absl::StrCat(path.string(), ": ", std::strerror(error)));
  }
  return absl::OkStatus();
}

absl::StatusOr<Key> NewP256Key() {
  Key key(EVP_EC_gen("P-256"));
  if (key == nullptr) return absl::InternalError(OpenSslError("generating a P-256 key"));
  return key;
}

std::string BioString(BIO* bio) {
  char* data = nullptr;
  const long size = BIO_get_mem_data(bio, &data);
  return std::string(data, static_cast<size_t>(size));
}

absl::StatusOr<std::string> KeyPem(EVP_PKEY* key) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_PrivateKey(bio.get(), key, nullptr, nullptr, 0, nullptr, nullptr)) {
    return absl::InternalError(OpenSslError("writing a key"));
  }
  return BioString(bio.get());
}

absl::StatusOr<std::string> CertPem(X509* cert) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_X509(bio.get(), cert)) {
    return absl::InternalError(OpenSslError("writing a certificate"));
  }
  return BioString(bio.get());
}

// The first PEM object of `pem` as `read` (OpenSSL's PEM_read_bio_*) reads
// it; INVALID_ARGUMENT "WHERE: not a PEM WHAT" where there is none.
template <typename Owned, auto read>
absl::StatusOr<Owned> ParsePem(absl::string_view pem, const std::string& where,
                               absl::string_view what) {
  Bio bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  Owned object(read(bio.get(), nullptr, nullptr, nullptr));
  if (object == nullptr) {
    return absl::InvalidArgumentError(OpenSslError(absl::StrCat(where, ": not a PEM ", what)));
  }
  return object;
}

absl::StatusOr<Cert> ParseCert(absl::string_view pem, const std::string& where) {
  return ParsePem<Cert, PEM_read_bio_X509>(pem, where, "certificate");
}

absl::StatusOr<Key> ParseKey(absl::string_view pem, const std::string& where) {
  return ParsePem<Key, PEM_read_bio_PrivateKey>(pem, where, "key");
}

// A certificate with a random serial, valid from an hour ago (clock skew)
// for `days`, with `subject` and `issuer`.
absl::StatusOr<Cert> NewCert(X509_NAME* subject, X509_NAME* issuer, EVP_PKEY* key, int days) {
  Cert cert(X509_new());
  unsigned char serial[16];
  if (cert == nullptr || RAND_bytes(serial, sizeof serial) != 1) {
    return absl::InternalError(OpenSslError("new certificate"));
  }
  serial[0] &= 0x7f;  // positive
  BIGNUM* bn = BN_bin2bn(serial, sizeof serial, nullptr);
  const bool ok = X509_set_version(cert.get(), 2) &&
                  BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(cert.get())) != nullptr &&
                  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -3600) != nullptr &&
                  X509_gmtime_adj(X509_getm_notAfter(cert.get()), 86400L * days) != nullptr &&
                  X509_set_subject_name(cert.get(), subject) &&
                  X509_set_issuer_name(cert.get(), issuer) && X509_set_pubkey(cert.get(), key);
  BN_free(bn);
  if (!ok) return absl::InternalError(OpenSslError("filling a certificate"));
  return cert;
}

absl::Status AddExtension(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str());
  if (ext == nullptr) {
    return absl::InvalidArgumentError(
        OpenSslError(absl::StrCat("certificate extension ", OBJ_nid2sn(nid), "=", value)));
  }
  const bool ok = X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
  if (!ok) return absl::InternalError(OpenSslError("adding an extension"));
  return absl::OkStatus();
}

std::string EntryOf(X509_NAME* name, int nid) {
  const int index = X509_NAME_get_index_by_NID(name, nid, -1);
  if (index < 0) return "";
  ASN1_STRING* data = X509_NAME_ENTRY_get_data(X509_NAME_get_entry(name, index));
  unsigned char* utf8 = nullptr;
  const int size = ASN1_STRING_to_UTF8(&utf8, data);
  if (size < 0) return "";
  std::string out(reinterpret_cast<char*>(utf8), static_cast<size_t>(size));
  OPENSSL_free(utf8);
  return out;
}

// A serial number in hexadecimal, upper case (OpenSSL's BN_bn2hex).
std::string SerialHex(const ASN1_INTEGER* serial) {
  BIGNUM* bn = ASN1_INTEGER_to_BN(serial, nullptr);
  if (bn == nullptr) return "";
  char* hex = BN_bn2hex(bn);
  BN_free(bn);
  if (hex == nullptr) return "";
  std::string out(hex);
  OPENSSL_free(hex);
  return out;
}

// The subjectAltName entries of `cert`, as "DNS:name" and "IP:address".
std::vector<std::string> AltNamesOf(X509* cert) {
  std::vector<std::string> out;
  auto* names =
      static_cast<GENERAL_NAMES*>(X509_get_ext_d2i(cert, NID_subject_alt_name, nullptr, nullptr));
  if (names == nullptr) return out;
  for (int i = 0; i < sk_GENERAL_NAME_num(names); ++i) {
    const GENERAL_NAME* name = sk_GENERAL_NAME_value(names, i);
    if (name->type == GEN_DNS) {
      const ASN1_IA5STRING* dns = name->d.dNSName;
      out.push_back(absl::StrCat(
          "DNS:", absl::string_view(reinterpret_cast<const char*>(ASN1_STRING_get0_data(dns)),
                                    static_cast<size_t>(ASN1_STRING_length(dns)))));
    } else if (name->type == GEN_IPADD) {
      const ASN1_OCTET_STRING* ip = name->d.iPAddress;
      char text[INET6_ADDRSTRLEN] = "";
      const int length = ASN1_STRING_length(ip);
      if ((length == 4 || length == 16) &&
          inet_ntop(length == 4 ? AF_INET : AF_INET6, ASN1_STRING_get0_data(ip), text,
                    sizeof text) != nullptr) {
        out.push_back(absl::StrCat("IP:", text));
      }
    }
  }
  GENERAL_NAMES_free(names);
  return out;
}

absl::StatusOr<Crl> ParseCrl(absl::string_view pem, const std::string& where) {
  return ParsePem<Crl, PEM_read_bio_X509_CRL>(pem, where, "CRL");
}

// The serials `crl` lists, once its issuer and signature are `ca`'s.
absl::StatusOr<std::set<std::string>> SerialsOf(X509_CRL* crl, X509* ca, const std::string& where) {
  if (X509_NAME_cmp(X509_CRL_get_issuer(crl), X509_get_subject_name(ca)) != 0 ||
      X509_CRL_verify(crl, X509_get0_pubkey(ca)) != 1) {
    ERR_clear_error();
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": not a revocation list signed by this swarm's CA"));
  }
  std::set<std::string> serials;
  STACK_OF(X509_REVOKED)* revoked = X509_CRL_get_REVOKED(crl);
  for (int i = 0; i < sk_X509_REVOKED_num(revoked); ++i) {
    serials.insert(SerialHex(X509_REVOKED_get0_serialNumber(sk_X509_REVOKED_value(revoked, i))));
  }
  return serials;
}

}  // namespace

const char* SwarmRoleName(SwarmRole role) {
  switch (role) {
    case SwarmRole::kTracker:
      return "tracker";
    case SwarmRole::kOrigin:
      return "origin";
    case SwarmRole::kViewer:
      return "viewer";
    case SwarmRole::kPeer:
      break;
  }
  return "peer";
}

absl::StatusOr<SwarmRole> ParseSwarmRole(absl::string_view word) {
  for (SwarmRole role :
       {SwarmRole::kTracker, SwarmRole::kOrigin, SwarmRole::kPeer, SwarmRole::kViewer}) {
    if (word == SwarmRoleName(role)) return role;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("role '", word.substr(0, 32), "' is none of tracker, origin, peer, viewer"));
}

absl::Status ValidateIdentityName(absl::string_view name) {
  bool ok = !name.empty() && name.size() <= 63 && absl::ascii_isalnum(name[0]);
  for (char c : name) {
    ok = ok && (absl::ascii_isdigit(c) || (c >= 'a' && c <= 'z') || c == '-');
  }
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrCat("name '", name.substr(0, 64),
                     "' must be 1 to 63 of a-z, 0-9 and '-', starting with a letter or digit"));
  }
  return absl::OkStatus();
}

absl::Status CreateSwarmCa(const fs::path& out, int days) {
  IBR_RETURN_IF_ERROR(CreateDirectories(out));
  if (fs::exists(out / kCaKeyFile)) {
    return absl::AlreadyExistsError(
        absl::StrCat((out / kCaKeyFile).string(), " exists; not overwriting a CA"));
  }
  IBR_ASSIGN_OR_RETURN(Key key, NewP256Key());
  X509_NAME* subject = X509_NAME_new();
  X509_NAME_add_entry_by_txt(subject, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("ibr swarm CA"), -1, -1, 0);
  X509_NAME_add_entry_by_txt(subject, "OU", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("ca"), -1, -1, 0);
  absl::StatusOr<Cert> cert = NewCert(subject, subject, key.get(), days);
  X509_NAME_free(subject);
  if (!cert.ok()) return cert.status();
  IBR_RETURN_IF_ERROR(
      AddExtension(cert->get(), cert->get(), NID_basic_constraints, "critical,CA:TRUE,pathlen:0"));
  IBR_RETURN_IF_ERROR(
      AddExtension(cert->get(), cert->get(), NID_key_usage, "critical,keyCertSign,cRLSign"));
  IBR_RETURN_IF_ERROR(AddExtension(cert->get(), cert->get(), NID_subject_key_identifier, "hash"));
  if (!X509_sign(cert->get(), key.get(), EVP_sha256())) {
    return absl::InternalError(OpenSslError("signing the CA certificate"));
  }
  IBR_ASSIGN_OR_RETURN(const std::string key_pem, KeyPem(key.get()));
  IBR_ASSIGN_OR_RETURN(const std::string cert_pem, CertPem(cert->get()));
  IBR_RETURN_IF_ERROR(WriteFileWithMode(out / kCaKeyFile, key_pem, 0600));
  return WriteFileWithMode(out / kCaCertFile, cert_pem, 0644);
}

absl::Status IssueIdentity(const IssueOptions& o) {
  IBR_RETURN_IF_ERROR(ValidateIdentityName(o.name));
  IBR_ASSIGN_OR_RETURN(const std::string ca_cert_pem, ReadFile(o.ca / kCaCertFile));
  IBR_ASSIGN_OR_RETURN(const std::string ca_key_pem, ReadFile(o.ca / kCaKeyFile));
  IBR_ASSIGN_OR_RETURN(Cert ca_cert, ParseCert(ca_cert_pem, (o.ca / kCaCertFile).string()));
  IBR_ASSIGN_OR_RETURN(Key ca_key, ParseKey(ca_key_pem, (o.ca / kCaKeyFile).string()));
  std::vector<std::string> san = {absl::StrCat("DNS:", o.name)};
  if (o.loopback) {
    san.push_back("DNS:localhost");
    san.push_back("IP:127.0.0.1");
    san.push_back("IP:::1");
  }
  for (const std::string& dns : o.dns) san.push_back(absl::StrCat("DNS:", dns));
  for (const std::string& ip : o.ips) san.push_back(absl::StrCat("IP:", ip));

  IBR_ASSIGN_OR_RETURN(Key key, NewP256Key());
  X509_NAME* subject = X509_NAME_new();
  X509_NAME_add_entry_by_txt(subject, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>(o.name.c_str()), -1, -1, 0);
  X509_NAME_add_entry_by_txt(subject, "OU", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>(SwarmRoleName(o.role)), -1, -1,
                             0);
  absl::StatusOr<Cert> cert =
      NewCert(subject, X509_get_subject_name(ca_cert.get()), key.get(), o.days);
  X509_NAME_free(subject);
  if (!cert.ok()) return cert.status();
  IBR_RETURN_IF_ERROR(
      AddExtension(cert->get(), ca_cert.get(), NID_basic_constraints, "critical,CA:FALSE"));
  IBR_RETURN_IF_ERROR(AddExtension(cert->get(), ca_cert.get(), NID_key_usage,
                                   "critical,digitalSignature,keyAgreement"));
  IBR_RETURN_IF_ERROR(
      AddExtension(cert->get(), ca_cert.get(), NID_ext_key_usage, "serverAuth,clientAuth"));
  IBR_RETURN_IF_ERROR(
      AddExtension(cert->get(), ca_cert.get(), NID_subject_alt_name, absl::StrJoin(san, ",")));
  if (!X509_sign(cert->get(), ca_key.get(), EVP_sha256())) {
    return absl::InternalError(OpenSslError("signing the certificate"));
  }
  IBR_ASSIGN_OR_RETURN(const std::string key_pem, KeyPem(key.get()));
  IBR_ASSIGN_OR_RETURN(const std::string cert_pem, CertPem(cert->get()));
  IBR_RETURN_IF_ERROR(CreateDirectories(o.out));
  IBR_RETURN_IF_ERROR(WriteFileWithMode(o.out / kNodeKeyFile, key_pem, 0600));
  IBR_RETURN_IF_ERROR(WriteFileWithMode(o.out / kNodeCertFile, cert_pem, 0644));
  return WriteFileWithMode(o.out / kCaCertFile, ca_cert_pem, 0644);
}

absl::StatusOr<CertificateIdentity> IdentityFromPem(absl::string_view pem) {
  IBR_ASSIGN_OR_RETURN(Cert cert, ParseCert(pem, "peer certificate"));
  X509_NAME* subject = X509_get_subject_name(cert.get());
  CertificateIdentity identity{
      EntryOf(subject, NID_commonName), EntryOf(subject, NID_organizationalUnitName),
      SerialHex(X509_get0_serialNumber(cert.get())), AltNamesOf(cert.get())};
  if (identity.name.empty()) {
    return absl::InvalidArgumentError("peer certificate: subject has no CN");
  }
  return identity;
}

absl::Status IssueSwarmIdentities(const std::filesystem::path& dir,
                                  const std::vector<std::pair<std::string, SwarmRole>>& members) {
  if (!std::filesystem::exists(dir / "ca" / kCaKeyFile)) {
    IBR_RETURN_IF_ERROR(CreateSwarmCa(dir / "ca"));
  }
  for (const auto& [name, role] : members) {
    IssueOptions issue;
    issue.ca = dir / "ca";
    issue.role = role;
    issue.name = name;
    issue.out = dir / name;
    issue.loopback = true;
    IBR_RETURN_IF_ERROR(IssueIdentity(issue));
  }
  return absl::OkStatus();
}

absl::StatusOr<int> RevokeIdentities(const fs::path& ca, const std::vector<fs::path>& certs) {
  const fs::path ca_cert_path = ca / kCaCertFile, ca_key_path = ca / kCaKeyFile,
                 crl_path = ca / kCrlFile;
  IBR_ASSIGN_OR_RETURN(const std::string ca_cert_pem, ReadFile(ca_cert_path));
  IBR_ASSIGN_OR_RETURN(const std::string ca_key_pem, ReadFile(ca_key_path));
  IBR_ASSIGN_OR_RETURN(Cert ca_cert, ParseCert(ca_cert_pem, ca_cert_path.string()));
  IBR_ASSIGN_OR_RETURN(Key ca_key, ParseKey(ca_key_pem, ca_key_path.string()));
  std::set<std::string> serials;
  if (fs::exists(crl_path)) {
    IBR_ASSIGN_OR_RETURN(const std::string pem, ReadFile(crl_path));
    IBR_ASSIGN_OR_RETURN(Crl old, ParseCrl(pem, crl_path.string()));
    IBR_ASSIGN_OR_RETURN(serials, SerialsOf(old.get(), ca_cert.get(), crl_path.string()));
  }
  for (const fs::path& path : certs) {
    IBR_ASSIGN_OR_RETURN(const std::string pem, ReadFile(path));
    IBR_ASSIGN_OR_RETURN(Cert cert, ParseCert(pem, path.string()));
    if (X509_NAME_cmp(X509_get_issuer_name(cert.get()), X509_get_subject_name(ca_cert.get())) !=
            0 ||
        X509_verify(cert.get(), X509_get0_pubkey(ca_cert.get())) != 1) {
      ERR_clear_error();
      return absl::InvalidArgumentError(
          absl::StrCat(path.string(), ": not a certificate issued by the CA in ", ca.string()));
    }
    serials.insert(SerialHex(X509_get0_serialNumber(cert.get())));
  }
  Crl crl(X509_CRL_new());
  Time now(ASN1_TIME_new()), next(ASN1_TIME_new());
  constexpr long kValidSeconds = 86400L * 3650;  // as long as the CA
  bool ok = crl != nullptr && now != nullptr && next != nullptr &&
            X509_CRL_set_version(crl.get(), 1) &&  // v2
            X509_CRL_set_issuer_name(crl.get(), X509_get_subject_name(ca_cert.get())) &&
            X509_gmtime_adj(now.get(), 0) != nullptr &&
            X509_gmtime_adj(next.get(), kValidSeconds) != nullptr &&
            X509_CRL_set1_lastUpdate(crl.get(), now.get()) &&
            X509_CRL_set1_nextUpdate(crl.get(), next.get());
  for (const std::string& hex : serials) {
    if (!ok) break;
    BIGNUM* bn = nullptr;
    X509_REVOKED* entry = X509_REVOKED_new();
    ASN1_INTEGER* serial = nullptr;
    ok = entry != nullptr && BN_hex2bn(&bn, hex.c_str()) != 0 &&
         (serial = BN_to_ASN1_INTEGER(bn, nullptr)) != nullptr &&
         X509_REVOKED_set_serialNumber(entry, serial) &&
         X509_REVOKED_set_revocationDate(entry, now.get()) &&
         X509_CRL_add0_revoked(crl.get(), entry);
    if (!ok) X509_REVOKED_free(entry);
    ASN1_INTEGER_free(serial);
    BN_free(bn);
  }
  ok = ok && X509_CRL_sort(crl.get()) && X509_CRL_sign(crl.get(), ca_key.get(), EVP_sha256()) > 0;
  if (!ok) return absl::InternalError(OpenSslError("writing the revocation list"));
  Bio bio(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_X509_CRL(bio.get(), crl.get())) {
    return absl::InternalError(OpenSslError("writing the revocation list"));
  }
  IBR_RETURN_IF_ERROR(WriteFileWithMode(crl_path, BioString(bio.get()), 0644));
  return static_cast<int>(serials.size());
}

absl::StatusOr<std::set<std::string>> RevokedSerials(absl::string_view crl_pem,
                                                     absl::string_view ca_pem,
                                                     const std::string& where) {
  IBR_ASSIGN_OR_RETURN(Cert ca, ParseCert(ca_pem, "the swarm CA certificate"));
  IBR_ASSIGN_OR_RETURN(Crl crl, ParseCrl(crl_pem, where));
  return SerialsOf(crl.get(), ca.get(), where);
}

}  // namespace ibr

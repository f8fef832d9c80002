#include "dds/security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <filesystem>
#include <map>
#include <memory>

#include "bsw/process.hpp"

namespace bsw::dds {

namespace fs = std::filesystem;

namespace {

template <class T, void (*F)(T*)> struct Free {
  void operator()(T* p) const { F(p); }
};
using Bio = std::unique_ptr<BIO, Free<BIO, BIO_free_all>>;
using Cert = std::unique_ptr<X509, Free<X509, X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Free<EVP_PKEY, EVP_PKEY_free>>;
using Crl = std::unique_ptr<X509_CRL, Free<X509_CRL, X509_CRL_free>>;
using Store = std::unique_ptr<X509_STORE, Free<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Free<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Free<PKCS7, PKCS7_free>>;

std::string openssl_reason() {
  std::string why;
  while (const unsigned long e = ERR_get_error()) {
    char b[256];
    ERR_error_string_n(e, b, sizeof b);
    why = b;  // the last is the innermost
  }
  return why.empty() ? "no reason given" : why;
}

Bio open(const std::string& path) {
  Bio b(BIO_new_file(path.c_str(), "r"));
  if (!b) throw bsw::RefusedInput("cannot read " + path + ": " + openssl_reason());
  return b;
}

Cert read_cert(const std::string& path, const std::string& what) {
  Cert c(PEM_read_bio_X509(open(path).get(), nullptr, nullptr, nullptr));
  if (!c) throw bsw::RefusedInput(what + " " + path + " is not a PEM certificate: " + openssl_reason());
  return c;
}

std::string subject_of(X509* cert) {
  char b[512];
  X509_NAME_oneline(X509_get_subject_name(cert), b, sizeof b);
  return b;
}

/// The signed text of an S/MIME document signed by `ca`, or a refusal saying why not.
std::string verified_text(const std::string& path, const std::string& what, X509* ca, const std::string& ca_path) {
  BIO* content = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(open(path).get(), &content));
  Bio content_owner(content);
  if (!p7) throw bsw::RefusedInput(what + " " + path + " is not an S/MIME signed document: " + openssl_reason());
  Store store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1) {
    throw bsw::RefusedInput(what + " " + path + " is not signed by the CA " + ca_path + ": " + openssl_reason());
  }
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<size_t>(n));
}

}  // namespace

std::string agent_identity(int id) { return "agent" + std::to_string(id); }

std::string identity_subject(const std::string& identity) { return "CN=" + identity + ",O=BearingSwarm"; }

std::vector<std::pair<std::string, std::string>> credential_files(const Credentials& c) {
  const fs::path dir(c.dir), own = fs::path(c.dir) / c.identity;
  std::vector<std::pair<std::string, std::string>> files{
      {"CA certificate", (dir / "ca" / "ca.pem").string()},
      {"governance", (dir / "governance.p7s").string()},
      {"identity certificate", (own / "cert.pem").string()},
      {"private key", (own / "key.pem").string()},
      {"permissions", (own / "permissions.p7s").string()},
  };
  if (fs::exists(dir / "ca" / "crl.pem")) files.emplace_back("revocation list", (dir / "ca" / "crl.pem").string());
  return files;
}

void check_credentials(const Credentials& c) {
  ERR_clear_error();
  std::map<std::string, std::string> f;
  for (const auto& [what, path] : credential_files(c)) f[what] = path;
  const std::string who = "--secure " + c.dir + ", identity '" + c.identity + "': ";
  try {
    const Cert ca = read_cert(f["CA certificate"], "the CA certificate");
    const Cert cert = read_cert(f["identity certificate"], "the identity certificate");
    const std::string expected = "/O=BearingSwarm/CN=" + c.identity;
    if (subject_of(cert.get()) != expected) {
      throw bsw::RefusedInput("the identity certificate " + f["identity certificate"] + " is " + subject_of(cert.get()) + ", not " + expected);
    }
    Store store(X509_STORE_new());
    X509_STORE_add_cert(store.get(), ca.get());
    if (f.count("revocation list") != 0) {
      Crl crl(PEM_read_bio_X509_CRL(open(f["revocation list"]).get(), nullptr, nullptr, nullptr));
      if (!crl) throw bsw::RefusedInput("the revocation list " + f["revocation list"] + " is not a PEM CRL: " + openssl_reason());
      X509_STORE_add_crl(store.get(), crl.get());
      X509_STORE_set_flags(store.get(), X509_V_FLAG_CRL_CHECK);
    }
    StoreCtx ctx(X509_STORE_CTX_new());
    X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1) {
      throw bsw::RefusedInput("the identity certificate " + f["identity certificate"] + " is refused by the CA " + f["CA certificate"] +
                              ": " + X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get())));
    }
    const Key key(PEM_read_bio_PrivateKey(open(f["private key"]).get(), nullptr, nullptr, nullptr));
    if (!key) throw bsw::RefusedInput("the private key " + f["private key"] + " is not a PEM key: " + openssl_reason());
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      throw bsw::RefusedInput("the private key " + f["private key"] + " does not belong to the certificate " + f["identity certificate"]);
    }
    verified_text(f["governance"], "the governance document", ca.get(), f["CA certificate"]);
    const std::string permissions = verified_text(f["permissions"], "the permissions document", ca.get(), f["CA certificate"]);
    if (permissions.find("<subject_name>" + identity_subject(c.identity) + "</subject_name>") == std::string::npos) {
      throw bsw::RefusedInput("the permissions document " + f["permissions"] + " grants nothing to " + identity_subject(c.identity));
    }
  } catch (const bsw::RefusedInput& e) {
    ERR_clear_error();
    throw bsw::RefusedInput(who + e.what());
  }
}

std::vector<std::pair<std::string, std::string>> security_properties(const Credentials& c, bool check_files) {
  if (c.identity.empty()) throw bsw::RefusedInput("--secure " + c.dir + ": no identity given");
  if (check_files && !fs::is_directory(c.dir)) throw bsw::RefusedInput("--secure " + c.dir + ": no such directory (scripts/make_credentials.sh makes one)");
  std::vector<std::pair<std::string, std::string>> uri;
  for (const auto& [what, path] : credential_files(c)) {
    if (check_files && !fs::is_regular_file(path)) {
      throw bsw::RefusedInput("--secure " + c.dir + ": identity '" + c.identity + "' has no " + what + " (" + path +
                              "); is it in the scenario the credentials were made for?");
    }
    uri.emplace_back(what, "file://" + fs::absolute(path).lexically_normal().string());
  }
  auto file = [&](const std::string& what) {
    for (const auto& [w, u] : uri) {
      if (w == what) return u;
    }
    return std::string();
  };
  const std::string pki = "dds.sec.auth.builtin.PKI-DH.", acc = "dds.sec.access.builtin.Access-Permissions.";
  std::vector<std::pair<std::string, std::string>> p{
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {pki + "identity_ca", file("CA certificate")},
      {pki + "identity_certificate", file("identity certificate")},
      {pki + "private_key", file("private key")},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {acc + "permissions_ca", file("CA certificate")},
      {acc + "governance", file("governance")},
      {acc + "permissions", file("permissions")},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
  if (const std::string crl = file("revocation list"); !crl.empty()) p.emplace_back(pki + "identity_crl", crl);
  return p;
}

}  // namespace bsw::dds

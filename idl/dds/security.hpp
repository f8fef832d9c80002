// DDS-Security for the swarm's participants (Fast DDS's builtin plugins: PKI-DH authentication,
// Access-Permissions access control, AES-GCM-GMAC cryptography): the identities of the swarm's
// processes, the credentials directory's layout, and the participant properties that turn the
// plugins on. scripts/make_credentials.sh writes the directory; permissions.hpp writes the
// documents it signs.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace bsw::dds {

/// The identity of agent `id`: "agent<id>". The others are kLeaderIdentity (the leader process),
/// kMonitorIdentity and kOperatorIdentity (bsw_command).
std::string agent_identity(int id);
inline constexpr const char* kLeaderIdentity = "leader";
inline constexpr const char* kMonitorIdentity = "monitor";
inline constexpr const char* kOperatorIdentity = "operator";

/// The certificate subject of an identity, as its permissions document names it: "CN=<identity>,O=BearingSwarm".
std::string identity_subject(const std::string& identity);

/// The credentials one participant holds. A credentials directory DIR has
///   DIR/ca/ca.pem                 the swarm's CA certificate (it signs every identity
///                                 certificate, the governance and every permissions document)
///   DIR/ca/crl.pem                the identities it revoked (optional)
///   DIR/governance.p7s            the governance, signed by the CA
///   DIR/<identity>/cert.pem       the identity's certificate
///   DIR/<identity>/key.pem        its private key (the only secret a host holds)
///   DIR/<identity>/permissions.p7s  what it may publish and subscribe to, signed by the CA
/// An empty `dir`: security off.
struct Credentials {
  std::string dir;
  std::string identity;
  bool enabled() const { return !dir.empty(); }
};

/// The files of `c` that a participant reads, by role: {"identity CA", path}, ... (the CRL only
/// when the directory has one).
std::vector<std::pair<std::string, std::string>> credential_files(const Credentials& c);

/// Checks, with OpenSSL, what the plugins would refuse without saying why: the identity
/// certificate is signed by the CA, not revoked (the CRL, when there is one), is this identity's
/// and matches the private key; the governance and the permissions are signed by the CA, and the
/// permissions name this identity's subject. Throws bsw::RefusedInput saying which file fails and
/// OpenSSL's reason.
void check_credentials(const Credentials& c);

/// The participant properties that enable the three plugins with these credentials, as
/// (name, value) pairs, the files as absolute file:// URIs. Throws bsw::RefusedInput naming the
/// first file that is missing (`check_files` false: not checked, for a profile written before the
/// files are signed).
std::vector<std::pair<std::string, std::string>> security_properties(const Credentials& c, bool check_files = true);

}  // namespace bsw::dds

"""DDS-Security (scripts/make_credentials.sh, --secure DIR; CTest dds.credentials and
dds.security_refusals; the swarm secured on the LAN is test_lan.py::TestLanSecurity).

The credentials: their layout, that the CA signed everything, the grants by role (the octahedron,
whose graph is not complete, so that "only its neighbours" can fail), the governance, and
revocation. The refusals: credentials the CA did not sign stop a process before it joins, with a
message naming the file; Fast DDS itself refuses them too (a plain participant holding them is
not created)."""
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from harness import SOURCE_DIR, SQUARE, assert_no_leftovers, stop_and_check_shared_memory

MAKE_CREDENTIALS = SOURCE_DIR / "scripts" / "make_credentials.sh"
OCTAHEDRON = SOURCE_DIR / "scenarios" / "octahedron.yaml"
OWN = ("state", "measurements", "truth", "status", "actuators")


def make_credentials(build_dir, scenario, out, *args):
    """scripts/make_credentials.sh into `out`: the finished process."""
    if shutil.which("openssl") is None:
        pytest.fail("openssl is not installed (scripts/setup.sh installs it)")
    return subprocess.run([MAKE_CREDENTIALS, "--scenario", scenario, "--out", out, "--no-build", *map(str, args)],
                          capture_output=True, text=True, timeout=120, env={"BUILD_DIR": str(build_dir), "PATH": "/usr/bin:/bin"})


def topic(kind, agent):
    return f"bsw/v1/sim/agent/{agent}/truth" if kind == "truth" else f"bsw/v1/agent/{agent}/{kind}"


def grants(path):
    """A permissions document's (publish, subscribe) topic lists and its subject."""
    root = ET.parse(path).getroot()
    grant = root.find("permissions/grant")
    rule = grant.find("allow_rule")
    pub = [t.text for t in rule.findall("publish/topics/topic")]
    sub = [t.text for t in rule.findall("subscribe/topics/topic")]
    return pub, sub, grant.findtext("subject_name"), grant.findtext("default")


def edges(scenario):
    """The scenario's undirected edges as (i, j) pairs, read from its adjacency list."""
    text = Path(scenario).read_text().split("adjacency:", 1)[1]
    return [(int(a), int(b)) for a, b in re.findall(r"^\s*- \[(\d+), (\d+)", text, re.M)]


def openssl(*args):
    return subprocess.run(["openssl", *map(str, args)], capture_output=True, text=True, timeout=60)


@pytest.fixture(scope="module")
def octahedron_credentials(build_dir, workdir):
    made = make_credentials(build_dir, OCTAHEDRON, workdir / "oct")
    assert made.returncode == 0, made.stderr
    return workdir / "oct"


class TestCredentials:
    IDENTITIES = [f"agent{i}" for i in range(1, 7)] + ["leader", "monitor", "operator"]

    def test_layout(self, octahedron_credentials):
        d = octahedron_credentials
        assert (d / "identities.txt").read_text().split() == self.IDENTITIES
        for f in ("ca/ca.pem", "ca/ca.key", "ca/crl.pem", "governance.p7s"):
            assert (d / f).is_file(), f
        for i in self.IDENTITIES:
            for f in ("cert.pem", "key.pem", "permissions.p7s", "fastdds_profile.xml"):
                assert (d / i / f).is_file(), (i, f)
            assert (d / i / "key.pem").stat().st_mode & 0o077 == 0, i   # the key is its owner's only

    def test_the_ca_signed_every_certificate_and_document(self, octahedron_credentials):
        d = octahedron_credentials
        for i in self.IDENTITIES:
            v = openssl("verify", "-CAfile", d / "ca/ca.pem", "-crl_check", "-CRLfile", d / "ca/crl.pem", d / i / "cert.pem")
            assert v.returncode == 0, (i, v.stdout, v.stderr)
            subject = openssl("x509", "-in", d / i / "cert.pem", "-noout", "-subject", "-nameopt", "RFC2253").stdout.strip()
            assert subject == f"subject=CN={i},O=BearingSwarm"
            s = openssl("smime", "-verify", "-in", d / i / "permissions.p7s", "-CAfile", d / "ca/ca.pem", "-out", "/dev/null")
            assert s.returncode == 0, (i, s.stderr)
        g = openssl("smime", "-verify", "-in", d / "governance.p7s", "-CAfile", d / "ca/ca.pem", "-out", "/dev/null")
        assert g.returncode == 0, g.stderr

    def test_the_governance(self, octahedron_credentials):
        rule = ET.parse(octahedron_credentials / "governance.xml").getroot().find("domain_access_rules/domain_rule")
        assert rule.findtext("allow_unauthenticated_participants") == "false"
        assert rule.findtext("enable_join_access_control") == "true"
        assert rule.findtext("discovery_protection_kind") == "ENCRYPT"
        assert rule.findtext("liveliness_protection_kind") == "ENCRYPT"
        (topic_rule,) = rule.findall("topic_access_rules/topic_rule")
        assert topic_rule.findtext("topic_expression") == "*"
        for flag in ("enable_discovery_protection", "enable_liveliness_protection", "enable_read_access_control",
                     "enable_write_access_control"):
            assert topic_rule.findtext(flag) == "true", flag
        assert topic_rule.findtext("data_protection_kind") == "ENCRYPT"

    def test_each_agent_publishes_its_own_topics_and_reads_only_its_neighbours(self, octahedron_credentials):
        graph = edges(OCTAHEDRON)
        assert len(graph) == 12
        for i in range(1, 7):
            neighbours = sorted({b for a, b in graph if a == i} | {a for a, b in graph if b == i})
            assert len(neighbours) == 4   # of 5 others: the test can fail
            pub, sub, subject, default = grants(octahedron_credentials / f"agent{i}" / "permissions.xml")
            assert subject == f"CN=agent{i},O=BearingSwarm" and default == "DENY"
            assert pub == [topic(k, i) for k in OWN]
            expected = [topic(k, j) for j in neighbours for k in ("state", "truth", "status")]
            expected += [topic("status", i), "bsw/v1/leader/1/reference", "bsw/v1/leader/3/reference", "bsw/v1/swarm/command"]
            assert sub == expected, i

    def test_the_other_roles(self, octahedron_credentials):
        d = octahedron_credentials
        pub, sub, _, _ = grants(d / "leader" / "permissions.xml")
        assert pub == ["bsw/v1/leader/1/reference", "bsw/v1/leader/3/reference"]
        assert sub == [topic("state", 1), topic("status", 1), topic("state", 3), topic("status", 3), "bsw/v1/swarm/command"]
        pub, sub, _, _ = grants(d / "operator" / "permissions.xml")
        assert pub == ["bsw/v1/swarm/command"] and sub == ["bsw/v1/monitor/summary"]
        pub, sub, _, _ = grants(d / "monitor" / "permissions.xml")
        assert pub == ["bsw/v1/monitor/summary"]
        assert sorted(sub) == sorted([topic(k, i) for i in range(1, 7) for k in OWN] +
                                     ["bsw/v1/leader/1/reference", "bsw/v1/leader/3/reference", "bsw/v1/swarm/command",
                                      "bsw/v1/monitor/summary"])

    def test_a_third_party_profile_holds_the_identity(self, octahedron_credentials):
        d = octahedron_credentials
        ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
        p = ET.parse(d / "monitor" / "fastdds_profile.xml").getroot().find("f:profiles/f:participant", ns)
        assert p.get("is_default_profile") == "true"
        props = {q.findtext("f:name", namespaces=ns): q.findtext("f:value", namespaces=ns) for q in p.iter(f"{{{ns['f']}}}property")}
        assert props["dds.sec.auth.builtin.PKI-DH.identity_certificate"] == f"file://{d}/monitor/cert.pem"
        assert props["dds.sec.access.builtin.Access-Permissions.permissions"] == f"file://{d}/monitor/permissions.p7s"
        assert props["dds.sec.crypto.plugin"] == "builtin.AES-GCM-GMAC"
        assert props["dds.sec.auth.builtin.PKI-DH.identity_crl"] == f"file://{d}/ca/crl.pem"

    def test_revoking_an_identity_lists_it_and_issues_its_replacement(self, build_dir, workdir):
        d = workdir / "revoke"
        assert make_credentials(build_dir, SQUARE, d).returncode == 0
        keys = {i: (d / i / "key.pem").read_bytes() for i in ("agent1", "agent2")}
        old = workdir / "agent2_old.pem"
        shutil.copy(d / "agent2" / "cert.pem", old)
        again = make_credentials(build_dir, SQUARE, d, "--revoke", "agent2")
        assert again.returncode == 0, again.stderr
        assert "revoked agent2" in again.stdout
        v = openssl("verify", "-CAfile", d / "ca/ca.pem", "-crl_check", "-CRLfile", d / "ca/crl.pem", old)
        assert v.returncode != 0 and "certificate revoked" in v.stdout + v.stderr
        v = openssl("verify", "-CAfile", d / "ca/ca.pem", "-crl_check", "-CRLfile", d / "ca/crl.pem", d / "agent2" / "cert.pem")
        assert v.returncode == 0, v.stdout + v.stderr
        assert (d / "agent1" / "key.pem").read_bytes() == keys["agent1"]   # the others keep theirs
        assert (d / "agent2" / "key.pem").read_bytes() != keys["agent2"]
        # Run again for a scenario with more agents (two UAVs added): the keys stay, the new ones come.
        assert not (d / "agent5").exists()
        assert make_credentials(build_dir, OCTAHEDRON, d).returncode == 0
        assert (d / "agent1" / "key.pem").read_bytes() == keys["agent1"]
        assert (d / "agent5" / "cert.pem").is_file() and (d / "agent6" / "cert.pem").is_file()

    def test_rotating_revokes_every_old_certificate(self, build_dir, workdir):
        d = workdir / "rotate"
        assert make_credentials(build_dir, SQUARE, d).returncode == 0
        old = {i: (d / i / "cert.pem").read_bytes() for i in ("agent1", "monitor")}
        for i, pem in old.items():
            (workdir / f"{i}_before_rotation.pem").write_bytes(pem)
        assert make_credentials(build_dir, SQUARE, d, "--rotate").returncode == 0
        for i in old:
            was = openssl("verify", "-CAfile", d / "ca/ca.pem", "-crl_check", "-CRLfile", d / "ca/crl.pem", workdir / f"{i}_before_rotation.pem")
            assert was.returncode != 0 and "certificate revoked" in was.stdout + was.stderr, i
            now = openssl("verify", "-CAfile", d / "ca/ca.pem", "-crl_check", "-CRLfile", d / "ca/crl.pem", d / i / "cert.pem")
            assert now.returncode == 0 and (d / i / "cert.pem").read_bytes() != old[i], i

    def test_bad_input_is_refused(self, build_dir, workdir):
        r = make_credentials(build_dir, workdir / "none.yaml", workdir / "x")
        assert r.returncode == 2 and "no such file" in r.stderr
        r = make_credentials(build_dir, SQUARE, workdir / "y", "--revoke", "agent9")
        assert r.returncode == 2 and "agent9" in r.stderr


class TestSecurityRefusals:
    """Credentials the CA did not sign, or revoked, stop a process at start-up (exit 2) with a
    message that names the file and the reason; a plain Fast DDS participant holding them is not
    created either (the plugins themselves refuse them, not only this project's check)."""

    @pytest.fixture(scope="class")
    def creds(self, build_dir, workdir):
        good, other = workdir / "good", workdir / "other"
        assert make_credentials(build_dir, SQUARE, good).returncode == 0
        assert make_credentials(build_dir, SQUARE, other).returncode == 0   # another swarm's CA
        bad = workdir / "bad"
        shutil.copytree(good, bad)
        # agent 1: permissions signed by the other CA; agent 2: a certificate of the other CA;
        # agent 3: its own permissions edited after they were signed.
        assert openssl("smime", "-sign", "-in", bad / "agent1/permissions.xml", "-text", "-out", bad / "agent1/permissions.p7s",
                       "-signer", other / "ca/ca.pem", "-inkey", other / "ca/ca.key").returncode == 0
        shutil.copy(other / "agent2/cert.pem", bad / "agent2/cert.pem")
        shutil.copy(other / "agent2/key.pem", bad / "agent2/key.pem")
        text = (bad / "agent3/permissions.p7s").read_text()
        assert "bsw/v1/agent/3/state" in text
        (bad / "agent3/permissions.p7s").write_text(text.replace("bsw/v1/agent/3/state", "bsw/v1/agent/4/state", 1))
        return dict(good=good, bad=bad)

    def agent(self, launcher, build_dir, domain, name, agent_id, creds):
        return launcher.run(name, [build_dir / "agent" / "bsw_agent", "--id", agent_id, "--scenario", SQUARE, "--domain", domain,
                                   "--clock", "real", "--duration", 1, "--secure", creds], timeout=60)

    def test_permissions_signed_by_another_ca(self, launcher, build_dir, domain, creds):
        p = self.agent(launcher, build_dir, domain, "agent1_bad", 1, creds["bad"])
        assert p.returncode == 2
        assert f"the permissions document {creds['bad']}/agent1/permissions.p7s is not signed by the CA {creds['bad']}/ca/ca.pem" in p.output()

    def test_a_certificate_of_another_ca(self, launcher, build_dir, domain, creds):
        p = self.agent(launcher, build_dir, domain, "agent2_bad", 2, creds["bad"])
        assert p.returncode == 2
        assert f"the identity certificate {creds['bad']}/agent2/cert.pem is refused by the CA" in p.output()
        assert "unable to get local issuer certificate" in p.output()

    def test_permissions_edited_after_signing(self, launcher, build_dir, domain, creds):
        p = self.agent(launcher, build_dir, domain, "agent3_bad", 3, creds["bad"])
        assert p.returncode == 2
        assert f"the permissions document {creds['bad']}/agent3/permissions.p7s is not signed by the CA" in p.output()

    def test_an_identity_the_directory_does_not_hold(self, launcher, build_dir, domain, creds):
        p = launcher.run("rogue_identity", [build_dir / "tests" / "rogue" / "bsw_rogue", "--target", 3, "--leader", 1, "--scenario", SQUARE,
                                            "--domain", domain, "--secure", creds["good"], "--identity", "agent9",
                                            "--qos-file", build_dir / "share" / "bearingswarm" / "bearingswarm_qos.xml"], timeout=60)
        assert p.returncode == 2
        assert f"identity 'agent9' has no identity certificate ({creds['good']}/agent9/cert.pem)" in p.output()

    def test_a_revoked_identity(self, build_dir, launcher, domain, workdir, creds):
        d = workdir / "revoked"
        shutil.copytree(creds["good"], d)
        stolen = workdir / "stolen"
        shutil.copytree(d / "agent4", stolen)
        assert make_credentials(build_dir, SQUARE, d, "--revoke", "agent4").returncode == 0
        shutil.copy(stolen / "cert.pem", d / "agent4/cert.pem")
        shutil.copy(stolen / "key.pem", d / "agent4/key.pem")
        p = self.agent(launcher, build_dir, domain, "agent4_revoked", 4, d)
        assert p.returncode == 2
        assert "is refused by the CA" in p.output() and "certificate revoked" in p.output()

    def test_fast_dds_itself_refuses_them(self, launcher, build_dir, domain, creds):
        probe = build_dir / "tests" / "probe" / "bsw_probe_participant"
        for identity in ("agent1", "agent3"):
            # The third-party profile points at the good directory's files: the bad ones in place.
            profile = (creds["good"] / identity / "fastdds_profile.xml").read_text().replace(str(creds["good"]), str(creds["bad"]))
            path = creds["bad"] / identity / "bad_profile.xml"
            path.write_text(profile)
            p = launcher.run(f"probe_{identity}_bad", [probe, "--domain", domain, "--seconds", 1],
                             env={"FASTRTPS_DEFAULT_PROFILES_FILE": str(path)}, timeout=60)
            assert p.returncode == 2 and "cannot create a participant" in p.output(), identity
        good = launcher.run("probe_good", [probe, "--domain", domain, "--seconds", 1],
                            env={"FASTRTPS_DEFAULT_PROFILES_FILE": str(creds["good"] / "agent1" / "fastdds_profile.xml")}, timeout=60)
        assert good.returncode == 0, good.output()

    def test_nothing_left(self, launcher, domain):
        assert_no_leftovers(stop_and_check_shared_memory(launcher, domain))

"""The DDS layer's topic registry (idl/dds/topics.cpp, CTest dds.registry): one table maps each
topic to its wire type and to the QoS profile of each endpoint under each clock. These tests hold
it against the three things it must agree with: the QoS file (every profile it names is there,
with the reliability the clock needs, and every profile there is used), the IDL (every type
exists) and docs/dds.md's tables of the topics and of the swarm's readers (what users read)."""
import re
import xml.etree.ElementTree as ET

import pytest

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


@pytest.fixture(scope="module")
def registry(launcher, build_dir):
    done = launcher.run("registry", [build_dir / "tests" / "registry" / "bsw_topic_registry"], timeout=60)
    assert done.returncode == 0, done.tail()
    rows = [line.split() for line in done.output().splitlines()]
    assert all(len(r) == 8 for r in rows), done.tail()
    keys = ("name", "type", "endpoint", "timing", "profile", "found", "reliability", "durability")
    return [dict(zip(keys, r)) for r in rows]


@pytest.fixture(scope="module")
def qos_profiles(source_dir):
    root = ET.parse(source_dir / "idl" / "bearingswarm_qos.xml").getroot()
    profiles = root.find("f:profiles", NS)
    return {kind: {e.get("profile_name") for e in profiles.findall(f"f:{kind}", NS)}
            for kind in ("data_writer", "data_reader")}


def test_every_topic_endpoint_and_clock_has_a_row(registry):
    names = {r["name"] for r in registry}
    assert len(names) == 8
    assert len(registry) == 8 * 3 * 2


def test_every_profile_named_is_in_the_qos_file_as_the_right_kind(registry, qos_profiles):
    for r in registry:
        assert r["found"] == "found", r
        kind = "data_writer" if r["endpoint"] == "writer" else "data_reader"
        assert r["profile"] in qos_profiles[kind], r


def test_every_profile_in_the_qos_file_is_used(registry, qos_profiles):
    used_writers = {r["profile"] for r in registry if r["endpoint"] == "writer"}
    used_readers = {r["profile"] for r in registry if r["endpoint"] != "writer"}
    assert qos_profiles["data_writer"] == used_writers
    assert qos_profiles["data_reader"] == used_readers


def test_the_lockstep_loses_nothing(registry):
    # Under the simulated clock every data topic is reliable and transient-local at both ends, or
    # the lockstep would stall on a lost step (or a late joiner would miss step 0).
    for r in registry:
        if r["timing"] == "lockstep" and r["name"].split("/")[-1] in ("state", "truth", "measurements", "reference", "actuators"):
            assert (r["reliability"], r["durability"]) == ("reliable", "transient_local"), r


def test_real_time_data_is_best_effort_and_commands_are_reliable(registry):
    for r in registry:
        last = r["name"].split("/")[-1]
        if r["timing"] == "realtime" and last in ("state", "truth", "measurements"):
            assert r["reliability"] == "best_effort", r
        if last in ("command", "summary", "reference") and r["timing"] == "realtime":
            assert (r["reliability"], r["durability"]) == ("reliable", "transient_local"), r


def test_every_type_is_in_the_idl(registry, source_dir):
    idl = (source_dir / "idl" / "bearingswarm.idl").read_text()
    structs = set(re.findall(r"^\s*struct\s+(\w+)", idl, re.M))
    for r in registry:
        assert r["type"].startswith("bearingswarm::v1::"), r
        assert r["type"].split("::")[-1] in structs, r


def test_the_docs_topics_table_is_the_registry(registry, source_dir):
    # docs/dds.md rows: | `bsw/v1/agent/<id>/state` | `AgentState` | `bsw.lockstep` / `bsw.realtime` | ...
    readme = (source_dir / "docs" / "dds.md").read_text()
    rows = re.findall(r"^\| `(bsw/v1/[^`]+)` \| `(\w+)`[^|]*\| ([^|]+) \|", readme, re.M)
    documented = {name.replace("<id>", "{id}"): (typ, [p.strip(" `") for p in profiles.split("/")])
                  for name, typ, profiles in rows}
    writers = {}
    for r in registry:
        if r["endpoint"] == "writer":
            writers.setdefault(r["name"], {})[r["timing"]] = r["profile"]
    assert set(documented) == set(writers)
    for name, (typ, profiles) in documented.items():
        assert typ == next(r["type"] for r in registry if r["name"] == name).split("::")[-1], name
        by_clock = writers[name]
        expected = [by_clock["lockstep"]] if by_clock["lockstep"] == by_clock["realtime"] \
            else [by_clock["lockstep"], by_clock["realtime"]]
        assert profiles == expected, name


def test_the_docs_readers_table_is_the_registry(registry, source_dir):
    # docs/dds.md rows: | `state`, `measurements`, ... | `bsw.lockstep` / `bsw.realtime` | `bsw.monitor.lockstep` / ... |
    text = (source_dir / "docs" / "dds.md").read_text()
    rows = re.findall(r"^\| ((?:`\w+`(?:, )?)+) \| ([^|]+) \| ([^|]+) \|$", text, re.M)
    documented = {}
    for topics, readers, monitor in rows:
        for t in re.findall(r"`(\w+)`", topics):
            documented[t] = {"reader": [p.strip(" `") for p in readers.split("/")],
                             "monitor": [p.strip(" `") for p in monitor.split("/")]}
    profiles = {}
    for r in registry:
        if r["endpoint"] != "writer":
            profiles.setdefault(r["name"].split("/")[-1], {}).setdefault(r["endpoint"], {})[r["timing"]] = r["profile"]
    assert set(documented) == set(profiles)
    for topic, by_endpoint in profiles.items():
        for endpoint, by_clock in by_endpoint.items():
            expected = [by_clock["lockstep"]] if by_clock["lockstep"] == by_clock["realtime"] \
                else [by_clock["lockstep"], by_clock["realtime"]]
            assert documented[topic][endpoint] == expected, (topic, endpoint)

"""The run-folder format has one Python reader (scripts/bsw_runfolder.py) and one C++ writer
(common/src/run_folder.cpp). CTest runfolder.format: what the writer writes is what the reader
reads (the files, both CSV headers, the format version), and README.md ("Run folder") documents
the same."""
import json
import re

import pytest

from harness import SOURCE_DIR, read_run

import bsw_runfolder


@pytest.fixture(scope="module")
def written(launcher, build_dir, workdir):
    """A run folder as bsw_simulate writes it."""
    out = workdir / "run"
    p = launcher.run("sim", [build_dir / "sim" / "bsw_simulate", SOURCE_DIR / "scenarios" / "square.yaml",
                             "--duration", 2, "--log-hz", 50, "-q", "--out", out], timeout=60)
    assert p.returncode in (0, 1), p.tail()    # 2 s: phases not reached, the final check may fail
    return out


def test_the_writer_writes_the_files_the_reader_reads(written):
    assert sorted(f.name for f in written.iterdir()) == sorted(bsw_runfolder.FILES)


def test_the_writers_agents_header_is_the_readers_column_list(written):
    header = (written / "agents.csv").read_text().split("\n", 1)[0]
    assert header == ",".join(bsw_runfolder.AGENT_COLUMNS)


def test_the_writers_edges_header_is_the_readers_column_list(written):
    header = (written / "edges.csv").read_text().split("\n", 1)[0]
    assert header == ",".join(bsw_runfolder.EDGE_COLUMNS)


def test_the_writers_format_version_is_the_readers(written):
    assert json.loads((written / "summary.json").read_text())["format_version"] == bsw_runfolder.FORMAT_VERSION


def test_the_reader_accepts_the_written_folder(written):
    run = read_run(written)
    # 2 s at 50 Hz: 101 samples of the square's 4 agents and 6 edges.
    assert (len(run.agents.times), len(run.agents.keys), len(run.edges.keys)) == (101, 4, 6)
    assert run.agents.rows == 404 and run.edges.rows == 606


def test_readme_documents_the_same_headers_and_version():
    text = (SOURCE_DIR / "README.md").read_text()
    section = text[text.index("## Run folder"):]
    section = section[:section.index("\n## ", 1)]
    assert f"`agents.csv`: header `{','.join(bsw_runfolder.AGENT_COLUMNS)}`" in section
    assert f"`edges.csv`: header `{','.join(bsw_runfolder.EDGE_COLUMNS)}`" in section
    assert re.search(rf"`format_version` \({bsw_runfolder.FORMAT_VERSION};", section)

"""The harness's skip rule (tests/py/conftest.py; CTest harness.skips): a session whose every test
skipped exits 77, which CTest reports as skipped, the reasons printed; one with a test that passed
or failed exits as pytest does; under BSW_REQUIRE_ALL=1 a skip fails, its reason kept. Each case
is a small pytest session of its own, in a temporary folder, with conftest.py loaded as a plugin."""
import os
import re
import subprocess
import sys

import pytest

from harness import SOURCE_DIR

SKIPS = '''
import pytest

def test_needs_root():
    pytest.skip("needs root: a reason to be seen")

@pytest.fixture
def namespace():
    pytest.skip("cannot create a network namespace here: another reason")

def test_in_a_namespace(namespace):
    pass
'''
PASSES = "def test_passes():\n    assert 1 + 1 == 2\n"
FAILS = "def test_fails():\n    assert 1 + 1 == 3\n"


def session(folder, files, require_all=False):
    """Runs pytest on the files {name: text} in folder, conftest.py as a plugin: (status, output)."""
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    env = dict(os.environ, PYTHONPATH=str(SOURCE_DIR / "tests" / "py"), BSW_REQUIRE_ALL="1" if require_all else "0")
    p = subprocess.run([sys.executable, "-B", "-m", "pytest", "-p", "conftest", "-p", "no:cacheprovider", "-rA",
                        "--rootdir", str(folder), str(folder)], capture_output=True, text=True, env=env, timeout=120)
    return p.returncode, p.stdout + p.stderr


def test_every_test_skipped_exits_77_and_prints_each_reason(workdir):
    status, out = session(workdir / "skipped", {"test_skips.py": SKIPS})
    assert status == 77, out
    assert "2 skipped" in out
    assert "needs root: a reason to be seen" in out and "cannot create a network namespace here: another reason" in out
    assert "exit status 77, which CTest reports as skipped" in out


def test_a_skip_beside_a_pass_exits_0_the_skip_still_named(workdir):
    status, out = session(workdir / "mixed", {"test_skips.py": SKIPS, "test_passes.py": PASSES})
    assert status == 0, out
    assert "1 passed, 2 skipped" in out and "needs root: a reason to be seen" in out


def test_a_skip_beside_a_failure_exits_1(workdir):
    status, out = session(workdir / "failed", {"test_skips.py": SKIPS, "test_fails.py": FAILS})
    assert status == 1, out


@pytest.mark.parametrize("others", [{}, {"test_passes.py": PASSES}], ids=["alone", "beside_a_pass"])
def test_under_bsw_require_all_a_skip_fails_with_its_reason(workdir, others):
    status, out = session(workdir / f"required_{len(others)}", {"test_skips.py": SKIPS, **others}, require_all=True)
    assert status == 1, out
    assert "BSW_REQUIRE_ALL=1: every test must run here, and this one skipped: needs root: a reason to be seen" in out
    assert ("BSW_REQUIRE_ALL=1: every test must run here, and this one skipped: cannot create a network namespace "
            "here: another reason") in out
    outcome = re.findall(r"^=+ (.*) in [0-9.]+s", out, re.M)[-1]
    assert "skipped" not in outcome and ("failed" in outcome or "error" in outcome), outcome

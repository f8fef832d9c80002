"""The Python test harness of the executables, the report and the multi-process DDS runs.

Run with Debian's interpreter and pytest (python3-pytest, scripts/setup.sh); CTest runs every part
(tests/CMakeLists.txt), by hand for example:

    /usr/bin/python3 -B -m pytest tests/py/test_cli.py --build-dir build
    /usr/bin/python3 -B -m pytest tests/py/test_dds.py::TestCommands --build-dir build --domain 180

--build-dir (or BSW_BUILD_DIR; default SOURCE/build) holds the built executables. --domain (or
BSW_TEST_DOMAIN) is the DDS domain of a DDS test: no default, so that two people's runs on one
machine never meet by accident. BSW_KEEP_TMP=1 keeps the temporary folders.

Every process a test starts (harness.Launcher) gets a process group of its own, a log file and a
deadline; when the test module is done (or a DDS case, which stops its own), every group still
alive gets SIGTERM, then SIGKILL after a grace period. Waiting is polling for a condition under
a deadline, never a fixed sleep.

A skip reads as a skip: a session whose tests all skipped exits with SKIP_EXIT_CODE (77), which
CTest reports as "Skipped" (SKIP_RETURN_CODE, tests/CMakeLists.txt), each reason printed (-rA).
With BSW_REQUIRE_ALL=1 (CI, as root: .ci/run) a skip is a failure instead: there every test must
run, a case that lacks root, a namespace or a tool fails saying which.
"""
import os
import shutil
import tempfile
from pathlib import Path

import pytest

from harness import SOURCE_DIR, Launcher, use_build_dir


SKIP_EXIT_CODE = 77                  # CTest's SKIP_RETURN_CODE for the pytest cases
REQUIRE_ALL = os.environ.get("BSW_REQUIRE_ALL") == "1"
_outcomes = {"passed": 0, "failed": 0, "skipped": 0}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Under BSW_REQUIRE_ALL=1, a skipped test (in its setup or its call) is reported failed,
    with the skip's reason."""
    report = (yield).get_result()
    if REQUIRE_ALL and report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        reason = reason.removeprefix("Skipped: ")
        report.outcome = "failed"
        report.longrepr = f"BSW_REQUIRE_ALL=1: every test must run here, and this one skipped: {reason}"


def pytest_runtest_logreport(report):
    if report.failed:
        _outcomes["failed"] += 1
    elif report.skipped:
        _outcomes["skipped"] += 1
    elif report.passed and report.when == "call":
        _outcomes["passed"] += 1


def all_skipped():
    return _outcomes["skipped"] > 0 and _outcomes["passed"] == 0 and _outcomes["failed"] == 0


def pytest_sessionfinish(session, exitstatus):
    """Every test skipped, none passed or failed: the session exits SKIP_EXIT_CODE, not 0."""
    if exitstatus == pytest.ExitCode.OK and all_skipped():
        session.exitstatus = SKIP_EXIT_CODE


def pytest_terminal_summary(terminalreporter, exitstatus):
    if exitstatus == pytest.ExitCode.OK and all_skipped():
        terminalreporter.write_line(f"every test skipped (the reasons above): exit status {SKIP_EXIT_CODE}, "
                                    "which CTest reports as skipped")


def pytest_addoption(parser):
    parser.addoption("--build-dir", default=os.environ.get("BSW_BUILD_DIR"),
                     help="the build folder (default: BSW_BUILD_DIR, else SOURCE/build)")
    parser.addoption("--domain", type=int, default=os.environ.get("BSW_TEST_DOMAIN"),
                     help="the DDS domain of a DDS test (default: BSW_TEST_DOMAIN; required by DDS tests)")


# ------------------------------------------------------------------------------ paths, domain

@pytest.fixture(scope="session")
def source_dir():
    return SOURCE_DIR


@pytest.fixture(scope="session")
def build_dir(request):
    build = Path(request.config.getoption("--build-dir") or SOURCE_DIR / "build").resolve()
    if not (build / "sim" / "bsw_simulate").is_file():
        pytest.fail(f"{build}: no sim/bsw_simulate (build first: scripts/build.sh, or pass --build-dir)")
    use_build_dir(build)
    return build


@pytest.fixture(scope="session")
def domain(request):
    value = request.config.getoption("--domain")
    if value is None:
        pytest.fail("a DDS test needs its domain: --domain ID or BSW_TEST_DOMAIN")
    value = int(value)
    if not 0 <= value <= 232:
        pytest.fail(f"--domain {value}: Fast DDS's ports allow domains 0-232")
    return value


@pytest.fixture(scope="session")
def spare_domain(domain):
    """A second domain for a case that flies two swarms at once: its domain + 50 (the cases'
    domains are consecutive from 101, fewer than 50 of them, so no spare is another's domain or
    spare, and cases that run at the same time never meet)."""
    value = domain + 50
    if value > 232:
        pytest.fail(f"--domain {domain}: its spare, {value}, is beyond Fast DDS's 232")
    return value


@pytest.fixture(scope="module")
def workdir():
    """A temporary folder for one test module, removed afterwards."""
    path = Path(tempfile.mkdtemp(prefix="bsw_test_"))
    yield path
    if os.environ.get("BSW_KEEP_TMP") == "1":
        print(f"kept {path}")
    else:
        shutil.rmtree(path, ignore_errors=True)


@pytest.fixture(scope="module")
def launcher(workdir):
    launch = Launcher(workdir / "logs")
    yield launch
    killed = launch.stop_all()
    if killed:
        print(f"killed after the grace period: {', '.join(killed)}")

"""Shared test setup: the compile cache lives in a temporary folder for the whole session; `hang_guard`.

`ACAUSAL_CACHE_DIR` is set before any test module is imported, so no test ever reads or writes
`~/.cache/acausal`; the folder is removed when the session ends.

The repository root is put first on `PYTHONPATH` for the session, so that the fresh processes some tests
start (the console script, dask workers) import the checkout under test, as this process does, whatever
clone an installed copy of the package points at.
"""

import contextlib
import os
import shutil
import signal
import sys
import tempfile

import pytest

_CACHE_DIR = None
_OLD_VALUE = None
_OLD_PYTHONPATH = None
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _missing_modules() -> list[str]:
    """The modules the suite needs that this interpreter cannot import: the package's dependencies (through
    importing it) and the test extras (pyproject.toml, `.[test]`)."""
    import importlib
    missing = []
    for name in ("acausal", "hypothesis", "xarray", "dask.distributed", "xdist"):
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            missing.append(exc.name or name)
    return missing


def pytest_configure(config):
    global _CACHE_DIR, _OLD_VALUE, _OLD_PYTHONPATH
    missing = _missing_modules()
    if missing:
        # one message instead of an import error per test module
        raise pytest.UsageError(
            f"this Python ({sys.executable}) cannot import {', '.join(sorted(set(missing)))}: install the "
            f"package with its test extras first, as README.md says: pip install -e \".[test]\"")
    _OLD_PYTHONPATH = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([_ROOT] + ([_OLD_PYTHONPATH] if _OLD_PYTHONPATH else []))
    _OLD_VALUE = os.environ.get("ACAUSAL_CACHE_DIR")
    _CACHE_DIR = tempfile.mkdtemp(prefix="acausal-test-cache-")
    os.environ["ACAUSAL_CACHE_DIR"] = _CACHE_DIR


def pytest_unconfigure(config):
    if _OLD_PYTHONPATH is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = _OLD_PYTHONPATH
    if _OLD_VALUE is None:
        os.environ.pop("ACAUSAL_CACHE_DIR", None)
    else:
        os.environ["ACAUSAL_CACHE_DIR"] = _OLD_VALUE
    if _CACHE_DIR:
        shutil.rmtree(_CACHE_DIR, ignore_errors=True)


@pytest.fixture(scope="session")
def session_cache_dir():
    """The session's cache folder (what `ACAUSAL_CACHE_DIR` points to)."""
    return _CACHE_DIR


class HangGuardTimeout(BaseException):
    """Raised by :func:`hang_guard` when the guarded block runs too long (a BaseException, so that no
    ``except Exception`` in the code under test can turn a hang into an ordinary error)."""


@contextlib.contextmanager
def _hang_guard(seconds):
    """Interrupt the block with HangGuardTimeout after `seconds` of wall time (SIGALRM, main thread only).

    This is not a speed claim: use it only where a hang is the failure being tested, with a generous limit
    (the speed of these paths is measured in benchmarks/failure_paths.py)."""
    def _alarm(signum, frame):
        raise HangGuardTimeout(f"still running after {seconds:g} s: treated as a hang")
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="session")
def hang_guard():
    """``with hang_guard(120): ...`` fails the test if the block has not finished after 120 s."""
    return _hang_guard

import os
import shutil
import tempfile

import pytest

from nnstab_sym.model.dynamics import derive
from nnstab_sym.model.platforms import get_platform

_SESSION_CACHE: list[str] = []


def pytest_configure(config):
    """One derivation cache for the session (NNSTAB_CACHE_DIR, inherited by the commands the tests start), so that
    what one test derived the next process reads back; a cache folder already named in the environment is used as
    it is (a developer's, kept between runs)."""
    if not os.environ.get("NNSTAB_CACHE_DIR"):
        where = tempfile.mkdtemp(prefix="nnstab-test-cache-")
        _SESSION_CACHE.append(where)
        os.environ["NNSTAB_CACHE_DIR"] = where


def pytest_unconfigure(config):
    for where in _SESSION_CACHE:
        shutil.rmtree(where, ignore_errors=True)
        if os.environ.get("NNSTAB_CACHE_DIR") == where:
            del os.environ["NNSTAB_CACHE_DIR"]


@pytest.fixture(scope="session")
def paper_model():
    return derive(get_platform("diffdrive"))

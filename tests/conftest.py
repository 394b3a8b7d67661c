"""The test session's own mesh cache: a temporary folder, so the suite never reads or fills the
user's cache (docs/cache.md), and runs with the cache on as users do. Set before any test module
imports eyelens; subprocesses started by tests inherit it."""
from __future__ import annotations

import os
import shutil
import tempfile

_CACHE = tempfile.mkdtemp(prefix="eyelens-test-cache-")
os.environ["EYELENS_CACHE_DIR"] = _CACHE
os.environ.pop("EYELENS_NO_CACHE", None)
os.environ.pop("EYELENS_CACHE_MAX_MB", None)


def pytest_unconfigure(config):
    shutil.rmtree(_CACHE, ignore_errors=True)  # the folder this file created, nothing else

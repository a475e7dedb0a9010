"""Shared test configuration: hypothesis profiles and the ``--update-golden`` option.

Profiles (pick one with ``HYPOTHESIS_PROFILE=dev``; ``ci`` is the default):
- ``ci``: bounded examples, no deadline, for a 2-core CI machine; failures print a reproduction blob.
- ``dev``: many more examples, for hunting bugs locally.
A test's own ``@settings(max_examples=...)`` overrides the profile's count.

``--update-golden`` makes golden tests rewrite their expected files instead of comparing; tests read it
with ``request.config.getoption("update_golden")`` or the ``update_golden`` fixture.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

sys.path.insert(0, str(Path(__file__).parent))

settings.register_profile("ci", deadline=None, max_examples=60, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, max_examples=1000, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_configure(config):
    """Compile crl's modules once, before any test (and before xdist starts its workers): where
    PYTHONDONTWRITEBYTECODE is set, a fresh clone has no bytecode and would never get any, so every
    `crl` process a test starts would compile crl again (0.3 s of CPU each, measured)."""
    if not hasattr(config, "workerinput"):
        import compileall

        compileall.compile_dir(Path(__file__).resolve().parents[1] / "crl", quiet=2)


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", default=False, dest="update_golden",
                     help="rewrite the expected output of golden tests instead of comparing with it")


@pytest.fixture
def update_golden(request) -> bool:
    """True when the run was asked to rewrite golden expectations."""
    return request.config.getoption("update_golden")

"""Test options shared by the whole suite.

`python -m pytest --fast` skips the tests marked `slow` (end-to-end script runs over hundreds
of seeds, long fuzz campaigns, scenes compiled at many scales): the edit-test loop. CI and the
README's test command run everything.
"""

from __future__ import annotations

import pytest


def pytest_addoption(parser):
    parser.addoption("--fast", action="store_true",
                     help="skip tests marked slow (CI runs them all)")


def pytest_collection_modifyitems(config, items):
    if not config.getoption("--fast"):
        return
    skip = pytest.mark.skip(reason="slow: skipped by --fast")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

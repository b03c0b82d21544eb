"""Plain `pytest` here is Debian's /usr/bin/pytest, which runs outside the
venv that `make python` makes: hilsim's plugin is not loaded then, and no
INI scenario would be collected. Say so, instead of 'fixture hil not found'."""

import sys

import pytest


def pytest_configure(config):
    if not config.pluginmanager.has_plugin("hilsim"):
        raise pytest.UsageError(
            "hilsim's pytest plugin is not loaded: this pytest runs %s, which has no "
            "hilsim package. Run 'make python', then '. build/pyenv/bin/activate' and "
            "'python -m pytest ...' (README, 'From Python')" % sys.executable
        )

"""The hilsim pytest plugin (registered through the ``pytest11`` entry point).

Fixtures:
  ``hil``            a lockstep :class:`hilsim.Session` per test, fresh state
  ``hil_realtime``   a free-run session on the wall clock (the test is marked slow)
  ``hilsim_motor``   the motor the sessions use: ``--hilsim-motor``, or
                     parametrize it (``indirect=True``)

A test configures its session with a marker:
  ``@pytest.mark.hilsim(ecu_args="--stall-ms 20", ecu="manual", axes=2, seed=7)``

Options:
  ``--hilsim-motor M``       preset or config file (default re30-48v)
  ``--hilsim-period-us N``   the sessions' period (default 1000)
  ``--hilsim-record DIR``    keep each failing test's commands in DIR
                             (``hilsim replay`` reads them; the failure
                             report prints the command)
  ``--hilsim-ecu KIND``      run INI scenarios with this [ecu] kind

INI scenarios are test items: ``pytest examples/scenarios/`` collects each
``.ini`` file with a ``[scenario]`` section, one item per file, and a
failure lists every assertion with its figure.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Optional

import pytest

DEFAULT_MOTOR = "re30-48v"


def pytest_addoption(parser) -> None:
    g = parser.getgroup("hilsim", "hilsim HIL sessions")
    g.addoption("--hilsim-motor", default=DEFAULT_MOTOR, help="motor preset or config file (default re30-48v)")
    g.addoption("--hilsim-period-us", type=float, default=1000.0, help="session period in us (default 1000)")
    g.addoption("--hilsim-record", default=None, metavar="DIR", help="keep failing sessions' commands in DIR")
    g.addoption("--hilsim-ecu", default=None, metavar="KIND", help="INI scenarios: replace the file's [ecu] kind")


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "slow: a test that runs on the wall clock (hil_realtime)")
    config.addinivalue_line(
        "markers", "hilsim(**kw): Session keywords for the hil fixtures (ecu, ecu_args, axes, seed, solver)"
    )


def pytest_collection_modifyitems(config, items) -> None:
    for item in items:
        if "hil_realtime" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "_hilsim_rep_" + rep.when, rep)
    if rep.when == "call" and rep.failed:
        for sess in getattr(item, "_hilsim_sessions", []):
            lines = [repr(sess)]
            if sess.record:
                lines.append(f"commands recorded: {sess.record}")
                lines.append(f"replay with: hilsim replay {sess.record} -o replay.csv")
            rep.sections.append(("hilsim session", "\n".join(lines)))


@pytest.fixture
def hilsim_motor(request) -> str:
    """The motor for this test's sessions: a parametrized value, else
    --hilsim-motor."""
    return getattr(request, "param", None) or request.config.getoption("--hilsim-motor")


def _session(request, motor: str, mode: str):
    from .session import Session

    kw = {}
    m = request.node.get_closest_marker("hilsim")
    if m is not None:
        kw.update(m.kwargs)
    rec_dir: Optional[str] = request.config.getoption("--hilsim-record")
    record = None
    if rec_dir:
        os.makedirs(rec_dir, exist_ok=True)
        safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", request.node.nodeid).strip("_")
        record = str(Path(rec_dir) / f"{safe}.rec")
    s = Session(
        motor=motor,
        mode=mode,
        period_us=request.config.getoption("--hilsim-period-us"),
        record=record,
        **kw,
    )
    request.node.__dict__.setdefault("_hilsim_sessions", []).append(s)
    return s


def _finish(request, s) -> None:
    s.close()
    rep = getattr(request.node, "_hilsim_rep_call", None)
    if s.record and rep is not None and not rep.failed:
        try:
            os.unlink(s.record)  # only failing sessions are kept
        except FileNotFoundError:
            pass


@pytest.fixture
def hil(request, hilsim_motor):
    """A lockstep Session, fresh for each test; closed after it."""
    s = _session(request, hilsim_motor, "lockstep")
    yield s
    _finish(request, s)


@pytest.fixture
def hil_realtime(request, hilsim_motor):
    """A free-run Session on the wall clock; the test is marked slow."""
    s = _session(request, hilsim_motor, "free-run")
    yield s
    _finish(request, s)


# ---- INI scenarios as items ----

_SCENARIO = re.compile(r"^\s*\[scenario\]\s*$", re.M)


def pytest_collect_file(file_path: Path, parent):
    if file_path.suffix == ".ini" and file_path.name != "pytest.ini":
        try:
            text = file_path.read_text(errors="replace")
        except OSError:
            return None
        if _SCENARIO.search(text):
            return ScenarioFile.from_parent(parent, path=file_path)
    return None


class ScenarioFailure(Exception):
    pass


class ScenarioFile(pytest.File):
    def collect(self):
        yield ScenarioItem.from_parent(self, name=self.path.stem)


class ScenarioItem(pytest.Item):
    """One scenario file run through hs_scenario_run, as hilsim test runs it."""

    def runtest(self) -> None:
        from .scenario import Scenario

        ecu = self.config.getoption("--hilsim-ecu")
        r = Scenario.load(str(self.path)).run(ecu=ecu)
        self.user_properties.append(("steps", r.steps))
        for a in r.assertions:
            self.user_properties.append((a.name, a.detail))
        if not r.passed:
            raise ScenarioFailure(r.summary())

    def repr_failure(self, excinfo, style=None):
        from ._lib import HilsimError

        if isinstance(excinfo.value, (ScenarioFailure, HilsimError)):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, 0, f"scenario {self.name}"

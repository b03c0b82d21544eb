"""Campaigns from Python: a plan's runs on an engine, through
libhilsim-campaign (the supervisor ``hilsim campaign run`` uses; see
docs/campaigns.md).

>>> out = hilsim.campaign.run("examples/campaigns/stuck-timing.ini", "out", jobs=2)
>>> out.missing, out.runs
(0, 28)

Each run writes ``OUT/ID/result.json`` and ``junit.xml``; ``hilsim campaign
report OUT`` merges them. A second call on the same folder resumes.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field
from typing import Callable, List, Optional

from ._lib import (
    CampaignOpts,
    CampaignOutcome,
    CampaignProgress,
    Err,
    HilsimError,
    Manifest,
    NOTE_FN,
    PROGRESS_FN,
    exe,
    part,
)


@dataclass
class Outcome:
    """What a call did: ``missing`` runs are not done (run again to resume)."""

    runs: int
    done_before: int
    missing: int
    stopped: bool
    notes: List[str] = field(default_factory=list)


def _check(status: int, err: Err) -> None:
    if status != 0:
        raise HilsimError(err.msg.decode(errors="replace"), status)


def run(
    plan: str,
    out: str,
    *,
    jobs: Optional[int] = None,
    engine: str = "local",
    timeout_s: float = 0.0,
    trace: bool = False,
    chunk: int = 25,
    progress: Optional[Callable[[int, int, int], None]] = None,
) -> Outcome:
    """Runs every run of ``plan`` (a PLAN.ini or a RUNS.tsv) not yet done
    into the folder ``out``. ``engine``: local (worker processes), parallel
    (GNU parallel) or slurm; the last two start the ``hilsim`` program, found
    as the package finds its programs. ``timeout_s`` 0: the plan's, else
    120 s a run. ``progress(done, failed, total)`` is called as runs end.
    Raises HilsimError for a bad plan, another campaign's folder or an engine
    that cannot run; the notes the runner gave are in ``Outcome.notes``."""
    lib = part("campaign")
    err = Err()
    m = Manifest()
    _check(lib.hs_manifest_load(plan.encode(), ctypes.byref(m), ctypes.byref(err)), err)
    try:
        o = CampaignOpts()
        lib.hs_campaign_opts_defaults(ctypes.byref(o))
        eng = ctypes.c_int(0)
        if lib.hs_campaign_engine_from_name(engine.encode(), ctypes.byref(eng)) != 0:
            raise HilsimError(f"engine {engine!r}: must be local, parallel or slurm")
        o.engine = eng.value
        out_b = out.encode()
        o.out = out_b
        if jobs is not None:
            o.jobs = jobs
        o.chunk = chunk
        o.timeout_s = timeout_s
        o.trace = trace
        runner = exe("hilsim")
        runner_b = runner.encode() if runner else None
        o.runner = runner_b
        notes: List[str] = []

        def on_note(_ctx, msg):
            notes.append(msg.decode(errors="replace"))

        def on_progress(_ctx, p):
            if progress is not None:
                q = p.contents
                progress(q.done, q.failed, q.total)

        note_cb, progress_cb = NOTE_FN(on_note), PROGRESS_FN(on_progress)
        o.note = note_cb
        o.progress = progress_cb
        oc = CampaignOutcome()
        _check(lib.hs_campaign_run(ctypes.byref(m), ctypes.byref(o), ctypes.byref(oc), ctypes.byref(err)), err)
        return Outcome(oc.runs, oc.done_before, oc.missing, oc.stopped, notes)
    finally:
        lib.hs_manifest_free(ctypes.byref(m))


def stop() -> None:
    """Asks the running campaign to stop (from a signal handler, say): the
    runs under way are killed, what is done stays done."""
    part("campaign").hs_campaign_stop()


__all__ = ["run", "stop", "Outcome", "CampaignProgress"]

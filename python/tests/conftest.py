"""Shared paths for the package's tests: the source tree, and the hilsim
programs of the build whose library the package loaded."""

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hilsim
from hilsim import _lib

ROOT = Path(__file__).resolve().parents[2]

pytest_plugins = ["pytester"]


def program(name: str) -> str:
    p = _lib.exe(name)
    if p is None:
        raise RuntimeError(f"{name} not found beside {hilsim.LIB_PATH} nor on PATH: build the tree first")
    return p


@pytest.fixture(scope="session")
def hilsim_exe() -> str:
    return program("hilsim")


@pytest.fixture(scope="session")
def hilsim_ecu_exe() -> str:
    return program("hilsim-ecu")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def lockstep_server(hilsim_exe, tmp_path):
    """`hilsim run --mode lockstep` on a free loopback port; yields
    (link spec, tmp dir); stopped after the test."""
    procs = []

    def start(*extra: str):
        port = free_udp_port()
        out = tmp_path / f"run-{port}"
        out.mkdir()
        p = subprocess.Popen(
            [hilsim_exe, "run", "--link", f"udp:127.0.0.1:{port}", "--mode", "lockstep", "-q",
             "--status-json", str(out / "status.json"), *extra],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=out,
        )  # fmt: skip
        procs.append(p)
        time.sleep(0.2)
        if p.poll() is not None:
            raise RuntimeError(f"hilsim run exited: {p.stderr.read().decode()}")
        return f"udp:127.0.0.1:{port}", out, p

    yield start
    for p in procs:
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()


__all__ = ["ROOT", "program", "free_udp_port", "shutil", "sys", "os"]

"""Fixtures: a small model built by the partface command on faces drawn from the ICT data."""
import os
import pathlib
import subprocess

import pytest

SOURCE = pathlib.Path(os.environ.get("PARTFACE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[3]))
CLI = os.environ.get("PARTFACE_CLI", str(SOURCE / "build" / "viewer" / "partface"))


def ict_dir():
    d = os.environ.get("PARTFACE_ICT_DIR")
    return pathlib.Path(d) if d else SOURCE.parent / "shared" / "ict-facekit"


def run(*args):
    """The partface command; returns its stdout, fails the test with its stderr."""
    p = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0, f"partface {' '.join(map(str, args))}: {p.stderr}"
    return p.stdout


@pytest.fixture(scope="session")
def cli():
    return run


@pytest.fixture(scope="session")
def model_path(tmp_path_factory):
    if not (ict_dir() / "generic_neutral_mesh.obj").exists():
        pytest.skip("the ICT-FaceKit light model not found (../shared/ict-facekit)")
    d = tmp_path_factory.mktemp("ict")
    run("sample-ict", "-q", "--ict", ict_dir(), "--train", 40, "--validation", 6, "--out", d / "faces")
    run("build", d / "faces" / "manifest.csv", "-q", "--out", d / "model.h5")
    return d / "model.h5"

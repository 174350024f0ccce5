"""The `mtlrp` command line beside the package: the tests compare the two."""
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def mtlrp_binary():
    """$MTLRP, else the release build in $CARGO_TARGET_DIR (or target/), else `mtlrp` on PATH."""
    if os.environ.get("MTLRP"):
        return os.environ["MTLRP"]
    built = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "mtlrp"
    return str(built) if built.exists() else shutil.which("mtlrp")


@pytest.fixture(scope="session")
def cli():
    binary = mtlrp_binary()
    if binary is None:
        pytest.fail("no mtlrp binary: run `cargo build --release` or set MTLRP")

    def run(*args):
        done = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
        assert done.returncode == 0, f"mtlrp {' '.join(map(str, args))}: {done.stderr}"
        return done.stdout

    return run

import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

# Put the repository root on sys.path so that ``import bench`` works.
_ROOT = str(Path(__file__).resolve().parents[1])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)


def wait_until_healthy(proc: subprocess.Popen[bytes], url: str) -> None:
    """Waits up to ~30 s for the server ``proc`` started to answer ``GET {url}/healthz``; fails
    the test if it exits or never comes up."""
    for _ in range(150):
        if proc.poll() is not None:
            pytest.fail(f"server exited with {proc.returncode}")
        try:
            if httpx.get(f"{url}/healthz", timeout=1.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    pytest.fail("server did not come up")

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest

# Put the repository root on sys.path so that ``import bench`` works.
_ROOT = str(Path(__file__).resolve().parents[1])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)

from bench.verifier import verify_mission  # noqa: E402 - needs the path above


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


def verify_window(resp_doc: dict[str, Any], req: dict[str, Any], **kw: Any) -> Any:
    """The independent verifier's report on a ``POST /plan`` answer against its request: the
    request's limits over the core's defaults, as the core reads them; the instantaneous speeds
    are checked whenever the request bounds them (the default)."""
    import uavplan

    limits = {**uavplan.defaults()["limits"], **(req.get("limits") or {})}
    scenario = {
        "start": req["state"]["position"],
        "start_velocity": req["state"].get("velocity"),
        "static_obstacles": req.get("static_obstacles", []),
        "dynamic_obstacles": req.get("dynamic_obstacles", []),
        "limits": limits,
        "goal": req["goal"],
    }
    kw.setdefault("check_speeds", limits["instantaneous_speed_limits"])
    return verify_mission(resp_doc, scenario, check_goal=False, **kw)

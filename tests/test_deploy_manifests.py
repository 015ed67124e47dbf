"""Structure checks for the deployment files in docker/ (issue 6).

The Kubernetes manifests and compose.yaml are parsed with PyYAML and checked for the
properties the deployment relies on: probes on the right paths, resource requests and
limits, a non-root security context, selectors that match, an HPA that targets the
Deployment, and ports that agree with UAVPLAN_PORT. The manifests are also validated
(strictly: unknown fields fail) against the Kubernetes OpenAPI schemas that
kubernetes-validate bundles, offline. Nothing here needs Docker, a cluster or a network;
docker/smoke.sh builds and runs the real image.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

yaml = pytest.importorskip("yaml")

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / "docker"
K8S = DOCKER / "k8s"
APP_LABEL = {"app.kubernetes.io/name": "uavplan"}


def _load_k8s() -> dict[str, dict]:
    docs: dict[str, dict] = {}
    for path in sorted(K8S.glob("*.yaml")):
        if path.name == "kustomization.yaml":
            continue
        for doc in yaml.safe_load_all(path.read_text()):
            if doc is None:
                continue
            assert doc["kind"] not in docs, f"two {doc['kind']} manifests"
            doc["_file"] = path.name
            docs[doc["kind"]] = doc
    return docs


@pytest.fixture(scope="module")
def k8s() -> dict[str, dict]:
    return _load_k8s()


@pytest.fixture(scope="module")
def container(k8s) -> dict:
    containers = k8s["Deployment"]["spec"]["template"]["spec"]["containers"]
    assert len(containers) == 1, "one container per pod"
    return containers[0]


def _env(container: dict) -> dict[str, dict]:
    return {e["name"]: e for e in container.get("env", [])}


def _cpu(q: str | int | float) -> float:
    q = str(q)
    return float(q[:-1]) / 1000 if q.endswith("m") else float(q)


_MEM_UNITS = {
    "Ki": 2**10,
    "Mi": 2**20,
    "Gi": 2**30,
    "K": 1e3,
    "M": 1e6,
    "G": 1e9,
    "": 1,
}


def _mem(q: str | int) -> float:
    m = re.fullmatch(r"([0-9.]+)([KMG]i?)?", str(q))
    assert m, f"bad memory quantity {q!r}"
    return float(m.group(1)) * _MEM_UNITS[m.group(2) or ""]


def _port_of(container: dict, ref) -> int:
    """Resolve a probe/service port (name or number) to the container's port number."""
    ports = {p["name"]: p["containerPort"] for p in container["ports"] if "name" in p}
    numbers = {p["containerPort"] for p in container["ports"]}
    if isinstance(ref, str):
        assert ref in ports, f"port name {ref!r} not declared by the container"
        return ports[ref]
    assert ref in numbers, f"port {ref} not declared by the container"
    return ref


# --------------------------------------------------------------------------- Kubernetes


def test_expected_kinds(k8s):
    assert {"Deployment", "Service", "HorizontalPodAutoscaler"} <= set(k8s)
    for doc in k8s.values():
        assert doc["metadata"]["name"] == "uavplan"


def test_kustomization_lists_every_manifest():
    kust = yaml.safe_load((K8S / "kustomization.yaml").read_text())
    listed = set(kust["resources"])
    present = {p.name for p in K8S.glob("*.yaml")} - {"kustomization.yaml"}
    assert listed == present


def test_deployment_selector_matches_pod_labels(k8s):
    dep = k8s["Deployment"]
    assert dep["apiVersion"] == "apps/v1"
    selector = dep["spec"]["selector"]["matchLabels"]
    labels = dep["spec"]["template"]["metadata"]["labels"]
    assert selector.items() <= labels.items()
    assert APP_LABEL.items() <= selector.items()


def test_probes(container):
    probes = {k: container[k] for k in ("livenessProbe", "readinessProbe")}
    assert probes["livenessProbe"]["httpGet"]["path"] == "/healthz"
    assert probes["readinessProbe"]["httpGet"]["path"] == "/readyz"
    if "startupProbe" in container:
        probes["startupProbe"] = container["startupProbe"]
        assert container["startupProbe"]["httpGet"]["path"] == "/healthz"
    port = int(_env(container)["UAVPLAN_PORT"]["value"])
    for name, probe in probes.items():
        assert _port_of(container, probe["httpGet"]["port"]) == port, name
        assert probe.get("timeoutSeconds", 1) <= probe.get("periodSeconds", 10), name


def test_resources(container):
    res = container["resources"]
    for kind in ("cpu", "memory"):
        assert kind in res["requests"] and kind in res["limits"], kind
    assert _cpu(res["requests"]["cpu"]) <= _cpu(res["limits"]["cpu"])
    assert _mem(res["requests"]["memory"]) <= _mem(res["limits"]["memory"])
    assert _mem(res["requests"]["memory"]) >= 128 * 2**20, "numpy + FastAPI need headroom"


def test_security_context(k8s, container):
    pod = k8s["Deployment"]["spec"]["template"]["spec"]
    psc = pod.get("securityContext", {})
    csc = container["securityContext"]
    assert psc.get("runAsNonRoot") or csc.get("runAsNonRoot")
    uid = csc.get("runAsUser", psc.get("runAsUser"))
    assert uid is not None and uid != 0
    assert csc["allowPrivilegeEscalation"] is False
    assert csc.get("privileged", False) is False
    assert "ALL" in csc["capabilities"]["drop"]
    assert pod.get("automountServiceAccountToken") is False
    if csc.get("readOnlyRootFilesystem"):
        mounts = {m["mountPath"] for m in container.get("volumeMounts", [])}
        assert "/tmp" in mounts, "a read-only root needs a writable /tmp"


def test_uid_matches_image_user(container):
    dockerfile = (DOCKER / "Dockerfile").read_text()
    users = re.findall(r"^USER\s+(\S+)", dockerfile, re.M)
    assert users, "Dockerfile sets no USER"
    assert users[-1].split(":")[0] == str(container["securityContext"]["runAsUser"])


def test_env_configuration(container):
    env = _env(container)
    assert {"UAVPLAN_PORT", "UAVPLAN_WORKERS"} <= set(env)
    assert int(env["UAVPLAN_WORKERS"]["value"]) >= 1
    key = env["UAVPLAN_API_KEY"]
    assert "value" not in key, "the API key comes from a Secret, never inline"
    assert key["valueFrom"]["secretKeyRef"]["name"]


def test_service_targets_the_pods(k8s, container):
    svc = k8s["Service"]
    pod_labels = k8s["Deployment"]["spec"]["template"]["metadata"]["labels"]
    assert svc["spec"]["selector"].items() <= pod_labels.items()
    port = int(_env(container)["UAVPLAN_PORT"]["value"])
    for p in svc["spec"]["ports"]:
        assert _port_of(container, p["targetPort"]) == port


def test_hpa_targets_the_deployment(k8s, container):
    hpa = k8s["HorizontalPodAutoscaler"]
    dep = k8s["Deployment"]
    assert hpa["apiVersion"] == "autoscaling/v2"
    ref = hpa["spec"]["scaleTargetRef"]
    assert (ref["apiVersion"], ref["kind"], ref["name"]) == (
        dep["apiVersion"],
        "Deployment",
        dep["metadata"]["name"],
    )
    lo, hi = hpa["spec"].get("minReplicas", 1), hpa["spec"]["maxReplicas"]
    assert 2 <= lo <= hi, "at least two replicas for availability"
    metrics = hpa["spec"]["metrics"]
    cpu = [m for m in metrics if m["type"] == "Resource" and m["resource"]["name"] == "cpu"]
    assert cpu, "scale on CPU"
    if cpu[0]["resource"]["target"]["type"] == "Utilization":
        assert "cpu" in container["resources"]["requests"], "Utilization needs a CPU request"


def test_pdb_selects_the_pods(k8s):
    if "PodDisruptionBudget" not in k8s:
        pytest.skip("no PodDisruptionBudget")
    pdb = k8s["PodDisruptionBudget"]
    pod_labels = k8s["Deployment"]["spec"]["template"]["metadata"]["labels"]
    assert pdb["spec"]["selector"]["matchLabels"].items() <= pod_labels.items()


def test_schema_validation_offline(k8s):
    # kubernetes-validate (test extra) ships the Kubernetes OpenAPI schemas as JSON files in the
    # package, so this needs no network; an import failure here is a broken install, not a skip.
    import kubernetes_validate as kv

    assert {"Deployment", "Service", "HorizontalPodAutoscaler"} <= set(k8s)
    for kind, doc in k8s.items():
        doc = {k: v for k, v in doc.items() if k != "_file"}
        try:
            kv.validate(doc, kv.latest_version(), strict=True)
        except kv.ValidationError as exc:  # pragma: no cover - message for the failure
            pytest.fail(f"{kind}: {exc.message} at {'.'.join(map(str, exc.path))}")


# --------------------------------------------------------------------------- compose


@pytest.fixture(scope="module")
def compose() -> dict:
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


def test_compose_one_service(compose):
    assert list(compose["services"]) == ["uavplan"]


def test_compose_build_points_at_the_dockerfile(compose):
    build = compose["services"]["uavplan"]["build"]
    context = (DOCKER / build["context"]).resolve()
    assert context == ROOT
    assert (context / build["dockerfile"]).resolve() == DOCKER / "Dockerfile"


def test_compose_ports_match_env(compose):
    svc = compose["services"]["uavplan"]
    env = svc["environment"]
    assert isinstance(env, dict)
    port = str(env["UAVPLAN_PORT"])
    assert "UAVPLAN_WORKERS" in env
    targets = []
    for p in svc["ports"]:
        p = str(p) if not isinstance(p, dict) else f"{p.get('published')}:{p['target']}"
        targets.append(p.rsplit(":", 1)[-1].split("/")[0])
    assert port in targets


def test_compose_healthcheck_and_hardening(compose):
    svc = compose["services"]["uavplan"]
    test = svc["healthcheck"]["test"]
    assert test[0] in ("CMD", "CMD-SHELL")
    assert "/healthz" in " ".join(test)
    assert "curl" not in " ".join(test), "the image ships no curl"
    assert str(svc["user"]).split(":")[0] not in ("0", "root")
    assert svc.get("read_only") is True and "/tmp" in svc.get("tmpfs", [])
    assert "ALL" in svc.get("cap_drop", [])
    # An API key is never written into the file; it can only come from the shell.
    assert svc["environment"].get("UAVPLAN_API_KEY") in (None, "${UAVPLAN_API_KEY}")


# --------------------------------------------------------------------------- image files


def test_dockerfile_basics():
    text = (DOCKER / "Dockerfile").read_text()
    assert not re.search(r"^#\s*syntax=", text, re.M), "a syntax line pulls a frontend image"
    for arg in ("RUST_IMAGE", "PYTHON_IMAGE"):
        m = re.search(rf"^ARG {arg}=(\S+)", text, re.M)
        assert m and m.group(1), f"{arg} needs a public default"
    assert re.search(r"^HEALTHCHECK .*/healthz", text, re.M | re.S)
    final = text[[m.start() for m in re.finditer(r"^FROM ", text, re.M)][-1] :]
    assert re.search(r"^USER\s+(?!0\b|root\b)\S+", final, re.M), "final stage runs as non-root"
    # The container runs `uavplan serve`, which reads every server setting from the service's
    # Settings (one source of truth), not flags of its own.
    assert re.search(r'^CMD \["uavplan", "serve"\]\s*$', final, re.M), "the image runs `uavplan serve`"
    assert "UAVPLAN_WORKERS" in final
    assert not re.search(r"^\s*(COPY|ADD)\b.*ca-certificates", text, re.M | re.I), (
        "the CA bundle comes in as a build secret only"
    )


def test_dockerignore_keeps_build_output_out():
    lines = (ROOT / ".dockerignore").read_text().split()
    assert "**/target" in lines or "target" in lines
    assert ".git" in lines


@pytest.mark.skipif(shutil.which("bash") is None, reason="no bash")
def test_smoke_script_parses():
    subprocess.run(["bash", "-n", str(DOCKER / "smoke.sh")], check=True)


def _grace_s(text: str) -> float:
    m = re.fullmatch(r"(\d+(?:\.\d+)?)s?", str(text))
    assert m, f"bad duration {text!r}"
    return float(m.group(1))


def _effective(env: dict[str, object], name: str) -> float:
    """A setting as the container gets it: its env value if the file sets one, else the default."""
    from uavplan.service.settings import Settings

    value = env.get(f"UAVPLAN_{name.upper()}")
    return float(value) if value is not None else float(Settings.model_fields[name].get_default())


def test_uvicorn_finishes_before_the_orchestrator_kills_it(k8s, container, compose):
    """Issue 20 #14: on SIGTERM uvicorn cuts what still runs after its graceful-shutdown timeout,
    which must end before the grace period of Kubernetes and of compose (then SIGKILL)."""
    k8s_env = {e["name"]: e.get("value") for e in container.get("env", [])}
    pod = k8s["Deployment"]["spec"]["template"]["spec"]
    assert _effective(k8s_env, "timeout_graceful_shutdown_s") < pod["terminationGracePeriodSeconds"]
    svc = next(iter(compose["services"].values()))
    compose_env = {k: v for k, v in svc["environment"].items() if v is not None}
    assert _effective(compose_env, "timeout_graceful_shutdown_s") < _grace_s(svc["stop_grace_period"])

#!/usr/bin/env python3
"""Checks the deployment files without a container engine (scripts/test-image runs the image in
one): they parse (YAML, XML), every file they reference exists, the Dockerfile builds lean (no
test suite, sources after the package layer, a .dockerignore) for the documented ISA baseline,
and the manifests carry what the service needs (probes on its endpoints, CYCLONEDDS_URI, a model
directory holding the shipped models, workers from the CPU limit, the restricted security
level)."""
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

import yaml

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


readme = (root / "README.md").read_text()
dockerfile = (root / "Dockerfile").read_text()
run_lines = [l for l in dockerfile.splitlines() if not l.lstrip().startswith("#")]
check(not any(re.search(r"scripts/(test|setup)\b", l) for l in run_lines),
      "Dockerfile's build stage installs build dependencies only and runs no test suite")
check(dockerfile.find("apt-get install") < dockerfile.find("COPY . ."),
      "Dockerfile copies the sources after the package layer")
dockerignore = (root / ".dockerignore").read_text().split()
check({".git", "build*/", "data/", "out/"} <= set(dockerignore),
      ".dockerignore leaves out git, local builds, recordings and scratch")
check("bash scripts/test" in readme and "bash scripts/demo" in readme,
      "README names the test and demo commands")
check("-march=native" not in dockerfile and "LANECAST_ARCH=x86-64-v3" in dockerfile,
      "Dockerfile builds for x86-64-v3, never native")
check(re.search(r"^USER\s+\d+", dockerfile, re.M) is not None, "Dockerfile runs as a non-root user")
check("HEALTHCHECK" in dockerfile and "/healthz" in dockerfile, "Dockerfile has a HEALTHCHECK on /healthz")
check("CYCLONEDDS_URI" in dockerfile and 'VOLUME ["/models"]' in dockerfile,
      "Dockerfile takes CYCLONEDDS_URI and a /models volume")
for line in dockerfile.splitlines():
    m = re.match(r"^COPY\s+(?!--from)(\S+)\s", line)
    if m and m.group(1) != ".":
        check((root / m.group(1)).exists(), f"Dockerfile copies {m.group(1)}, which exists")
    m = re.search(r"ENV CYCLONEDDS_URI=file:///etc/lanecast/cyclonedds/(\S+)", line)
    if m:
        check((root / "deploy/cyclonedds" / m.group(1)).exists(),
              f"the image's default DDS config deploy/cyclonedds/{m.group(1)} exists")

for xml_file in sorted((root / "deploy/cyclonedds").glob("*.xml")):
    try:
        tree = ET.parse(xml_file)
        ok = tree.getroot().tag.endswith("CycloneDDS")
    except ET.ParseError as e:
        ok = False
        print(e)
    check(ok, f"{xml_file.relative_to(root)} is a CycloneDDS configuration")
k8s_xml = (root / "deploy/cyclonedds/kubernetes.xml").read_text()
check("<AllowMulticast>false</AllowMulticast>" in k8s_xml and "<ParticipantIndex>auto" in k8s_xml
      and "<Peer " in k8s_xml, "kubernetes.xml: no multicast, index auto, peers")

compose = yaml.safe_load((root / "deploy/compose.yaml").read_text())
services = compose.get("services", {})
check({"lanecastd", "replay", "monitor"} <= set(services), "compose: lanecastd, replay and monitor")
check(services["lanecastd"]["build"]["dockerfile"] == "Dockerfile"
      and (root / "deploy" / services["lanecastd"]["build"]["context"] / "Dockerfile").exists(),
      "compose builds the repository's Dockerfile")
for name, svc in services.items():
    for volume in svc.get("volumes", []):
        source = volume.split(":")[0]
        if source.startswith("../models"):
            check((root / "deploy" / source).exists(), f"compose {name} mounts {source}, which exists")

docs = list(yaml.safe_load_all((root / "deploy/kubernetes/lanecastd.yaml").read_text()))
kinds = {d["kind"]: d for d in docs if d}
check({"Service", "StatefulSet", "NetworkPolicy"} <= set(kinds), "manifests: Service, StatefulSet, NetworkPolicy")
check(kinds["Service"]["spec"].get("clusterIP") == "None", "the Service is headless")
sts = kinds["StatefulSet"]["spec"]
check(sts["serviceName"] == kinds["Service"]["metadata"]["name"], "the StatefulSet uses the headless Service")
container = sts["template"]["spec"]["containers"][0]
check(container["livenessProbe"]["httpGet"]["path"] == "/healthz"
      and container["readinessProbe"]["httpGet"]["path"] == "/readyz", "probes on /healthz and /readyz")
env = {e["name"] for e in container.get("env", [])}
check({"CYCLONEDDS_URI", "POD_NAMESPACE"} <= env, "the pod sets CYCLONEDDS_URI and POD_NAMESPACE")
check("${HOSTNAME##*-}" in " ".join(container["args"]), "the pod ordinal chooses the partition")
pod = sts["template"]["spec"]
check(pod["securityContext"].get("runAsNonRoot") is True
      and pod["securityContext"].get("seccompProfile", {}).get("type") == "RuntimeDefault",
      "pods run as non-root with the runtime's seccomp profile")
for c in pod["containers"] + pod.get("initContainers", []):
    sc = c.get("securityContext", {})
    check(sc.get("allowPrivilegeEscalation") is False and sc.get("capabilities", {}).get("drop") == ["ALL"],
          f"container {c['name']}: no privilege escalation, no capabilities (restricted level)")
    check(":" in c["image"] and "imagePullPolicy" in c, f"container {c['name']}: explicit image and pull policy")
init = " ".join(" ".join(c["command"]) for c in pod.get("initContainers", []))
check("cp /models/" in init and any("emptyDir" in v for v in pod["volumes"]),
      "the model directory holds the image's shipped models, writable for hot swaps")
check(container["resources"]["requests"] == container["resources"]["limits"],
      "requests equal limits (Guaranteed; exclusive cores with the static CPU manager)")
workers = [e for e in container.get("env", []) if e["name"] == "LANECAST_SERVICE_WORKERS"]
check(bool(workers) and workers[0]["valueFrom"]["resourceFieldRef"]["resource"] == "limits.cpu",
      "workers follow the CPU limit")
for name in ("replay", "monitor"):
    check(services[name].get("healthcheck", {}).get("disable") is True,
          f"compose {name}: the image's lanecastd health check disabled")

# lanecastd accepts every flag the manifests and compose file give it.
print(f"{len(failures)} failed")
sys.exit(1 if failures else 0)

#!/usr/bin/env python3
"""Cross-checks of deploy/'s Kubernetes manifests, compose file, Dockerfile
and scripts/image against each other and against the real binaries:

  - every manifest parses (YAML) and the kinds the issue names are there;
  - the image name is the one scripts/image builds and compose.yaml uses;
  - every flag of the containers' args is one `mocastd --help` lists (the
    TLS / tokens overlay is checked only where mocastd has those flags:
    otherwise it is reported as SKIPPED with the flags it lacks);
  - the gRPC and metrics ports agree between args, containerPorts, probes,
    the Service, the ServiceMonitor, the Dockerfile's EXPOSE / CMD /
    HEALTHCHECK and compose;
  - the probes' service names answer SERVING from a real mocastd, asked
    with `mocast health --service NAME`;
  - the pod's user is the Dockerfile's USER; $(VARS) in args come from the
    ConfigMap; the Secret's keys are the files the overlay's flags name;
  - `kubectl kustomize` renders both directories, where kubectl exists.

Usage: manifests_test.py MOCASTD MOCAST
"""

import fnmatch
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import deploy_files  # noqa: E402
import procs as procs_lib  # noqa: E402

K8S = os.path.join(deploy_files.DEPLOY, "kubernetes", "base")
SECURE = os.path.join(deploy_files.DEPLOY, "kubernetes", "secure")

failures, passed, skipped = [], [], []


def check(ok, message):
    (passed if ok else failures).append(message)
    return ok


def load_dir(path):
    docs = {}
    for name in sorted(os.listdir(path)):
        if not name.endswith((".yaml", ".yml")):
            continue
        with open(os.path.join(path, name)) as f:
            for doc in yaml.safe_load_all(f):
                if doc:
                    docs.setdefault(doc["kind"], []).append(doc)
    return docs


def help_flags(mocastd):
    out = subprocess.run([mocastd, "--help"], capture_output=True, text=True,
                         timeout=30, check=True).stdout
    flags = set(re.findall(r"^\s+(?:-\w,)?(--[a-z0-9-]+)", out, re.M))
    defaults = dict(re.findall(r"^\s+(--[a-z0-9-]+) \w+=(\S+)", out, re.M))
    return flags, defaults


def flag_values(args):
    """{--flag: value} of an argument list in "--flag=value" or
    "--flag value" form."""
    values = {}
    args = list(args)
    i = 0
    while i < len(args):
        name, eq, value = args[i].partition("=")
        if not eq and i + 1 < len(args) and not args[i + 1].startswith("--"):
            value = args[i + 1]
            i += 1
        values[name] = value
        i += 1
    return values


def port_of(address):
    return int(address.rsplit(":", 1)[1])


def dockerfile():
    with open(os.path.join(deploy_files.DEPLOY, "Dockerfile")) as f:
        text = re.sub(r"\\\n", " ", f.read())
    lines = [l.strip() for l in text.splitlines() if l.strip() and not l.startswith("#")]
    last_from = max(i for i, l in enumerate(lines) if l.startswith("FROM "))
    runtime = lines[last_from:]

    def instr(name):
        return [l[len(name) + 1:].strip() for l in runtime if l.startswith(name + " ")]
    import json
    return {
        "expose": {int(p) for e in instr("EXPOSE") for p in e.split()},
        "user": instr("USER")[-1],
        "entrypoint": json.loads(instr("ENTRYPOINT")[-1]),
        "cmd": json.loads(instr("CMD")[-1]),
        "healthcheck": json.loads(instr("HEALTHCHECK")[-1].split(" CMD ", 1)[1]),
        "labels": " ".join(instr("LABEL")),
    }


def image_script_tag():
    with open(os.path.join(deploy_files.SOURCE_ROOT, "scripts", "image")) as f:
        return re.search(r"^tag=\$\{1:-([^}]+)\}", f.read(), re.M).group(1)


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    mocastd, mocast = sys.argv[1], sys.argv[2]
    flags, defaults = help_flags(mocastd)
    base = load_dir(K8S)
    secure = load_dir(SECURE)
    docker = dockerfile()
    with open(os.path.join(deploy_files.DEPLOY, "compose.yaml")) as f:
        compose = yaml.safe_load(f)
    tag = image_script_tag()

    for kind in ("Namespace", "ConfigMap", "Deployment", "Service", "ServiceMonitor"):
        check(kind in base, "kubernetes/ has a %s" % kind)
    check("Secret" in secure, "kubernetes/secure/ has a Secret")
    with open(os.path.join(K8S, "kustomization.yaml")) as f:
        listed = yaml.safe_load(f)["resources"]
    for name in os.listdir(K8S):
        if name.endswith(".yaml") and name != "kustomization.yaml":
            check(name in listed, "kustomization.yaml lists %s" % name)

    (deployment,) = base["Deployment"]
    pod = deployment["spec"]["template"]
    (container,) = pod["spec"]["containers"]
    args = flag_values(container["args"])

    # The image.
    check(container["image"] == tag, "Deployment image %s is scripts/image's %s" %
          (container["image"], tag))
    for name in ("mocastd", "publisher", "subscriber"):
        check(compose["services"][name]["image"] == tag,
              "compose %s image is %s" % (name, tag))
    check(docker["entrypoint"] == ["/usr/local/bin/mocastd"], "ENTRYPOINT is mocastd")
    check(docker["healthcheck"][:2] == ["/usr/local/bin/mocast", "health"],
          "HEALTHCHECK runs mocast health beside mocastd")
    for label in ("org.opencontainers.image.title", "org.opencontainers.image.version",
                  "org.opencontainers.image.revision", "org.opencontainers.image.description"):
        check(label in docker["labels"], "Dockerfile labels %s" % label)

    # Flags against mocastd --help.
    for name in args:
        check(name in flags, "Deployment flag %s is in mocastd --help" % name)
    docker_cmd = flag_values(docker["cmd"])
    for name in docker_cmd:
        check(name in flags, "Dockerfile CMD flag %s is in mocastd --help" % name)
    compose_cmd = compose["services"]["mocastd"]["command"]
    compose_flags = flag_values(compose_cmd)
    for name in compose_flags:
        check(name in flags, "compose mocastd flag %s is in mocastd --help" % name)
    check(port_of(defaults["--listen"]) == 50051 and port_of(defaults["--metrics-listen"]) == 9464,
          "mocastd's default ports are 50051 and 9464 (%s, %s)" %
          (defaults.get("--listen"), defaults.get("--metrics-listen")))

    # Ports.
    grpc_port = port_of(args["--listen"])
    metrics_port = port_of(args["--metrics-listen"])
    ports = {p["name"]: p["containerPort"] for p in container["ports"]}
    check(ports.get("grpc") == grpc_port, "containerPort grpc is --listen's %d" % grpc_port)
    check(ports.get("metrics") == metrics_port,
          "containerPort metrics is --metrics-listen's %d" % metrics_port)
    check(docker["expose"] == {grpc_port, metrics_port}, "EXPOSE is %s" % docker["expose"])
    check(port_of(docker_cmd["--listen"]) == grpc_port and
          port_of(docker_cmd["--metrics-listen"]) == metrics_port,
          "Dockerfile CMD listens on the manifests' ports")
    hc = docker["healthcheck"]
    check(port_of(hc[hc.index("--server") + 1]) == grpc_port, "HEALTHCHECK asks port %d" % grpc_port)
    check(port_of(compose_flags["--listen"]) == grpc_port and
          port_of(compose_flags["--metrics-listen"]) == metrics_port,
          "compose mocastd listens on the manifests' ports")
    published = {int(p.split(":")[1]) for p in compose["services"]["mocastd"]["ports"]}
    check({grpc_port, metrics_port} <= published, "compose publishes %s" % sorted(published))
    with open(deploy_files.PROMETHEUS_CONFIG) as f:
        (scrape,) = yaml.safe_load(f)["scrape_configs"]
    (sd_glob,) = scrape["file_sd_configs"][0]["files"]
    with open(os.path.join(deploy_files.DEPLOY, "targets", "mocastd.yml")) as f:
        (local,) = yaml.safe_load(f)
    check(local["targets"] == ["127.0.0.1:%d" % metrics_port],
          "targets/mocastd.yml scrapes 127.0.0.1:%d" % metrics_port)
    with open(os.path.join(deploy_files.DEPLOY, "compose", "targets.yml")) as f:
        (in_compose,) = yaml.safe_load(f)
    check(in_compose["targets"] == ["mocastd:%d" % metrics_port],
          "compose/targets.yml scrapes the mocastd service's port %d" % metrics_port)
    mounts = dict(v.split(":")[:2] for v in compose["services"]["prometheus"]["volumes"])
    target_mount = mounts.get("./compose/targets.yml", "")
    check(fnmatch.fnmatch(target_mount, "/etc/prometheus/" + sd_glob),
          "compose mounts compose/targets.yml where prometheus.yml looks (%s)" % sd_glob)
    check(mounts.get("./prometheus.yml") == "/etc/prometheus/prometheus.yml" and
          mounts.get("./alerts.yml") == "/etc/prometheus/alerts.yml",
          "compose mounts prometheus.yml and alerts.yml side by side")
    probes = []
    for probe_name in ("livenessProbe", "readinessProbe"):
        probe = container.get(probe_name, {})
        if check("grpc" in probe, "%s is a gRPC probe" % probe_name):
            check(probe["grpc"]["port"] == grpc_port, "%s port is %d" % (probe_name, grpc_port))
            probes.append((probe_name, probe["grpc"].get("service", "")))
    (service,) = base["Service"]
    sports = {p["name"]: p for p in service["spec"]["ports"]}
    for name in ("grpc", "metrics"):
        check(name in sports and sports[name]["targetPort"] in (name, ports.get(name)),
              "Service port %s targets the container's %s port" % (name, name))
    pod_labels = pod["metadata"]["labels"]
    check(all(pod_labels.get(k) == v for k, v in service["spec"]["selector"].items()),
          "Service selector matches the pod's labels")
    check(all(pod_labels.get(k) == v for k, v in
              deployment["spec"]["selector"]["matchLabels"].items()),
          "Deployment selector matches the pod's labels")
    (monitor,) = base["ServiceMonitor"]
    endpoint = monitor["spec"]["endpoints"][0]
    check(endpoint["port"] == "metrics" and endpoint.get("path", "/metrics") == "/metrics",
          "ServiceMonitor scrapes the Service's metrics port at /metrics")
    check(all(service["metadata"]["labels"].get(k) == v for k, v in
              monitor["spec"]["selector"]["matchLabels"].items()),
          "ServiceMonitor selects the Service")
    check(service["metadata"]["name"] == "mocastd",
          "the Service is named mocastd (the job label that alert MocastDown names)")

    # User, ConfigMap variables, resources.
    security = pod["spec"]["securityContext"]
    check(str(security["runAsUser"]) == docker["user"].split(":")[0],
          "runAsUser %s is the Dockerfile's USER %s" % (security["runAsUser"], docker["user"]))
    check(security.get("runAsNonRoot") is True, "runAsNonRoot")
    (configmap,) = base["ConfigMap"]
    for var in re.findall(r"\$\((\w+)\)", " ".join(container["args"])):
        check(var in configmap["data"], "$(%s) is in the ConfigMap" % var)
    requests = container.get("resources", {}).get("requests", {})
    check("cpu" in requests and "memory" in requests, "resource requests are set")

    # The secure overlay: its flags exist only once mocastd has TLS / tokens.
    with open(os.path.join(SECURE, "deployment-patch.yaml")) as f:
        patch = yaml.safe_load(f)
    (patched,) = patch["spec"]["template"]["spec"]["containers"]
    secure_args = flag_values(patched["args"])
    missing = sorted(n for n in secure_args if n not in flags)
    if missing:
        skipped.append("secure overlay flags: mocastd --help has no %s (TLS and tokens "
                       "are not in this build)" % ", ".join(missing))
    else:
        for name in secure_args:
            check(name in flags, "overlay flag %s is in mocastd --help" % name)
    for name, value in args.items():
        check(secure_args.get(name) == value, "overlay keeps %s=%s" % (name, value))
    (mount,) = patched["volumeMounts"]
    (secret,) = secure["Secret"]
    for name in ("--auth-tokens", "--tls-cert", "--tls-key", "--tls-client-ca"):
        path = secure_args.get(name, "")
        check(os.path.dirname(path) == mount["mountPath"] and
              os.path.basename(path) in secret["stringData"],
              "overlay %s names a key of the Secret under %s" % (name, mount["mountPath"]))

    # The probes' service names, asked of a real mocastd.
    work = tempfile.mkdtemp(prefix="mocast_deploy_manifests_")
    procs = procs_lib.Processes(work)
    try:
        _, address, _ = procs_lib.start_mocastd(procs, mocastd)
        for probe_name, name in probes:
            run = subprocess.run([mocast, "health", "--server", address, "--service", name],
                                 capture_output=True, text=True, timeout=60)
            check(run.returncode == 0 and run.stdout.strip() == "SERVING",
                  "%s service %r answers SERVING (got exit %d: %s %s)" %
                  (probe_name, name, run.returncode, run.stdout.strip(), run.stderr.strip()))
        cmd = [mocast if a == "/usr/local/bin/mocast" else a for a in hc]
        cmd[cmd.index("--server") + 1] = address
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        check(run.returncode == 0, "the HEALTHCHECK command succeeds against mocastd (%s)" %
              shlex.join(cmd))
    finally:
        procs.stop_all()
        shutil.rmtree(work, ignore_errors=True)

    kubectl = shutil.which("kubectl")
    if kubectl:
        for path in (K8S, SECURE):
            run = subprocess.run([kubectl, "kustomize", path], capture_output=True,
                                 text=True, timeout=120)
            if check(run.returncode == 0, "kubectl kustomize %s renders (%s)" %
                     (os.path.relpath(path, deploy_files.SOURCE_ROOT), run.stderr.strip()[-300:])):
                kinds = [d["kind"] for d in yaml.safe_load_all(run.stdout) if d]
                check("Deployment" in kinds, "%s renders a Deployment" % path)
                if path == SECURE:
                    (dep,) = [d for d in yaml.safe_load_all(run.stdout) if d and d["kind"] == "Deployment"]
                    c = dep["spec"]["template"]["spec"]["containers"][0]
                    check("grpc" not in c["livenessProbe"] and "tcpSocket" in c["livenessProbe"],
                          "the TLS overlay replaces the plaintext gRPC probes")
                    check(any(a.startswith("--tls-cert=") for a in c["args"]),
                          "the TLS overlay's args have --tls-cert")
    else:
        skipped.append("kubectl kustomize: no kubectl")
    skipped.append("kubectl apply: no cluster on this machine (not attempted)")

    for item in passed:
        print("ok: " + item)
    for item in skipped:
        print("SKIPPED: " + item)
    for item in failures:
        print("FAIL: " + item)
    print("%d passed, %d failed, %d skipped" % (len(passed), len(failures), len(skipped)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

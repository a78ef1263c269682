#!/usr/bin/env python3
"""Sanity of the provisioned Grafana dashboard (Grafana itself is not in
Debian 12, so its JSON is checked here and its queries by
live_queries_test.py): every panel has the provisioned datasource, a type,
a place and targets with an expr; every $variable used is defined; ids are
unique; the panels the issue asks for are there; the provisioning files
point where compose.yaml mounts them."""

import os
import sys

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import deploy_files  # noqa: E402

failures = []


def fail(message):
    failures.append(message)


def main():
    dashboard = deploy_files.load_dashboard()
    grafana = os.path.join(deploy_files.DEPLOY, "grafana")
    with open(os.path.join(grafana, "provisioning", "datasources", "prometheus.yml")) as f:
        (datasource,) = yaml.safe_load(f)["datasources"]
    with open(os.path.join(grafana, "provisioning", "dashboards", "mocast.yml")) as f:
        (provider,) = yaml.safe_load(f)["providers"]
    with open(os.path.join(deploy_files.DEPLOY, "compose.yaml")) as f:
        compose = yaml.safe_load(f)

    for key in ("uid", "title", "panels", "templating", "schemaVersion"):
        if key not in dashboard:
            fail("dashboard has no %r" % key)
    variables = {v["name"]: v for v in deploy_files.dashboard_variables(dashboard)}
    for name in ("stream", "tier"):
        if name not in variables:
            fail("no variable $%s" % name)
    for name, variable in variables.items():
        if variable.get("datasource", {}).get("uid") != datasource["uid"]:
            fail("variable $%s: datasource is not %s" % (name, datasource["uid"]))
        if not deploy_files.variable_query(variable):
            fail("variable $%s has no query" % name)

    known = set(variables) | set(deploy_files.GRAFANA_BUILTINS)
    ids = set()
    exprs = []
    for panel in deploy_files.dashboard_panels(dashboard):
        title = panel.get("title") or "(untitled)"
        if panel.get("type") == "row":
            continue
        if panel.get("id") in ids:
            fail("panel %r: duplicate id %s" % (title, panel.get("id")))
        ids.add(panel.get("id"))
        if not panel.get("type"):
            fail("panel %r has no type" % title)
        grid = panel.get("gridPos", {})
        if not all(isinstance(grid.get(k), int) for k in ("x", "y", "w", "h")):
            fail("panel %r has no gridPos" % title)
        if panel.get("datasource", {}).get("uid") != datasource["uid"]:
            fail("panel %r: datasource is not the provisioned %s" % (title, datasource["uid"]))
        if panel.get("repeat") and panel["repeat"] not in variables:
            fail("panel %r repeats over unknown $%s" % (title, panel["repeat"]))
        targets = panel.get("targets") or []
        if not targets:
            fail("panel %r has no targets" % title)
        for target in targets:
            expr = target.get("expr")
            if not expr or not expr.strip():
                fail("panel %r target %s has no expr" % (title, target.get("refId")))
                continue
            exprs.append(expr)
            if target.get("datasource", {}).get("uid") != datasource["uid"]:
                fail("panel %r target %s: datasource is not %s" %
                     (title, target.get("refId"), datasource["uid"]))
            for name in deploy_files.variable_names(expr):
                if name not in known:
                    fail("panel %r uses undefined $%s" % (title, name))
        for name in deploy_files.variable_names(title):
            if name not in known:
                fail("panel %r: title uses undefined $%s" % (title, name))

    # What the issue asks the dashboard to show.
    wanted = {
        "PSNR": "mocast_psnr_decibels",
        "VPSNR": "mocast_vpsnr_decibels",
        "measured rate": "mocast_tier_measured_bytes_per_second",
        "target rate": "mocast_tier_target_bytes_per_second",
        "subscribers": "mocast_subscribers",
        "skips": "mocast_frames_skipped_total",
        "latency": "mocast_ingest_to_send_latency_seconds_bucket",
        "rejected calls": "mocast_rejected_total",
    }
    for what, metric in wanted.items():
        if not any(metric in e for e in exprs):
            fail("no panel shows %s (%s)" % (what, metric))
    types = {p.get("type") for p in deploy_files.dashboard_panels(dashboard)}
    if "heatmap" not in types:
        fail("no heat map panel (VPSNR per group)")
    for q in ("0.5", "0.99"):
        if not any("histogram_quantile(%s," % q in e for e in exprs):
            fail("no latency quantile %s" % q)

    # Provisioning against compose.yaml's mounts and ports.
    grafana_service = compose["services"]["grafana"]
    mounts = {v.split(":")[1]: v.split(":")[0] for v in grafana_service["volumes"]}
    if mounts.get(provider["options"]["path"]) != "./grafana/dashboards":
        fail("dashboard provider path %s is not where compose mounts ./grafana/dashboards"
             % provider["options"]["path"])
    if mounts.get("/etc/grafana/provisioning") != "./grafana/provisioning":
        fail("compose does not mount ./grafana/provisioning at /etc/grafana/provisioning")
    home = grafana_service["environment"].get("GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH", "")
    if home != provider["options"]["path"] + "/" + os.path.basename(deploy_files.DASHBOARD):
        fail("Grafana's home dashboard %r is not the provisioned file" % home)
    prometheus = compose["services"]["prometheus"]
    listen = [a for a in prometheus["command"] if a.startswith("--web.listen-address=")]
    port = listen[0].rsplit(":", 1)[1] if listen else "9090"
    host = prometheus.get("network_mode", "service:prometheus").split(":", 1)[1]
    if datasource["url"] != "http://%s:%s" % (host, port):
        fail("datasource url %s is not Prometheus in compose (http://%s:%s)" %
             (datasource["url"], host, port))

    for item in failures:
        print("FAIL: " + item)
    print("%d panels, %d queries, %d variables; %d failed" %
          (len(ids), len(exprs), len(variables), len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

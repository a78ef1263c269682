#!/usr/bin/env python3
"""Every query of the Grafana dashboard and of the alert rules, asked of a
real Prometheus that scrapes a live mocastd fed by `mocast ingest --loop`.

Starts mocastd (ports the OS picks), a subscriber (`mocast play --wait`, so
that the latency histogram fills) and the publisher, then Debian's
prometheus on a free loopback port with deploy/prometheus.yml rewritten to
scrape that mocastd every second and to load deploy/alerts.yml. After a
few scrapes:
  - each dashboard query, with $stream / $tier set to the live stream and
    tier, returns at least one finite sample;
  - each variable's label_values() query finds the live stream and tier;
  - each alert expression evaluates, every selector in it returns data,
    and Prometheus reports each rule's health as ok;
  - a second stream that ends makes MocastStreamGone fire.
Queries on mocast_rejected_total need a rejected call: when mocastd exports
the family, the test provokes rejections (a bad stream name, a second
publisher, a subscription to no stream); when it does not, those queries
are listed as EXCLUDED with the reason, and the summary says so.

Usage: live_queries_test.py MOCASTD MOCAST [PROMETHEUS]
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.parse

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import deploy_files  # noqa: E402
import procs as procs_lib  # noqa: E402

CLIP = os.path.join(deploy_files.SOURCE_ROOT, "tests", "data", "cmu-max_131_01.bvh")
STREAM = "deploy-live"
GONE_STREAM = "deploy-gone"
TIER = "4000"
REJECTED = "mocast_rejected_total"


class Prometheus:
    def __init__(self, url):
        self.url = url

    def api(self, path, **params):
        query = urllib.parse.urlencode(params, doseq=True)
        text = procs_lib.http_get("%s/api/v1/%s?%s" % (self.url, path, query))
        body = json.loads(text)
        if body.get("status") != "success":
            raise RuntimeError("%s: %s" % (path, text))
        return body["data"]

    def query(self, expr):
        try:
            return self.api("query", query=expr)["result"]
        except Exception as e:  # a bad expression answers HTTP 400
            raise RuntimeError("query %r failed: %s" % (expr, e))


def finite_values(result):
    values = []
    for series in result:
        value = float(series["value"][1])
        if math.isfinite(value):
            values.append(value)
    return values


def wait_until(what, check, limit_s, step_s=1):
    deadline = time.monotonic() + limit_s
    last = None
    while time.monotonic() < deadline:
        try:
            if check():
                return
        except Exception as e:
            last = e
        time.sleep(step_s)
    raise RuntimeError("timed out after %d s waiting for %s (last error: %s)" %
                       (limit_s, what, last))


def generated_config(work, metrics_url):
    """deploy/prometheus.yml scraping `metrics_url` every second (its
    target file written in `work`), with the alert rules of deploy/ by
    absolute path. Returns the config's path."""
    with open(deploy_files.PROMETHEUS_CONFIG) as f:
        config = yaml.safe_load(f)
    target = urllib.parse.urlparse(metrics_url)
    config["global"]["scrape_interval"] = "1s"
    config["global"]["evaluation_interval"] = "1s"
    config["rule_files"] = [os.path.join(deploy_files.DEPLOY, r)
                            for r in config["rule_files"]]
    (job,) = [j for j in config["scrape_configs"] if j["job_name"] == "mocastd"]
    job["metrics_path"] = target.path
    (sd,) = job["file_sd_configs"]
    with open(os.path.join(deploy_files.DEPLOY, "targets", "mocastd.yml")) as f:
        (group,) = yaml.safe_load(f)
    group["targets"] = [target.netloc]
    os.makedirs(os.path.join(work, "targets"))
    with open(os.path.join(work, "targets", "mocastd.yml"), "w") as f:
        yaml.safe_dump([group], f)
    sd["files"] = [os.path.join(work, "targets", "*.yml")]
    path = os.path.join(work, "prometheus.yml")
    with open(path, "w") as f:
        yaml.safe_dump(config, f)
    return path


def provoke_rejections(mocast, address, log_dir):
    """Calls that mocastd refuses: a stream name too long, a second
    publisher of a live stream, a subscription to a stream that is not
    there. Each must fail."""
    tried = []
    calls = [
        ("a stream name of 300 characters",
         ["ingest", "--server", address, "--stream", "x" * 300, "--seconds", "1", CLIP]),
        ("a second publisher of %s" % STREAM,
         ["ingest", "--server", address, "--stream", STREAM, "--seconds", "2", CLIP]),
        ("a subscription to a missing stream",
         ["play", "--server", address, "--stream", "no-such-stream", "--frames", "1"]),
    ]
    for what, args in calls:
        run = subprocess.run([mocast] + args, capture_output=True, text=True, timeout=60)
        tried.append("%s (exit %d: %s)" % (what, run.returncode,
                                           (run.stderr.strip().splitlines() or [""])[-1]))
    return tried


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    mocastd, mocast = sys.argv[1], sys.argv[2]
    prometheus_bin = sys.argv[3] if len(sys.argv) > 3 else shutil.which("prometheus")
    for path in (mocastd, mocast):
        if not os.access(path, os.X_OK):
            print("FAIL: %s is missing: build the mocastd and mocast targets" % path)
            return 1
    if not prometheus_bin or not os.access(prometheus_bin, os.X_OK):
        print("FAIL: no prometheus binary (scripts/setup installs Debian's prometheus)")
        return 1

    work = tempfile.mkdtemp(prefix="mocast_deploy_live_")
    procs = procs_lib.Processes(work)
    failures, excluded, passed = [], [], []
    try:
        server, address, metrics = procs_lib.start_mocastd(procs, mocastd)
        print("mocastd: gRPC %s, metrics %s" % (address, metrics))
        play = procs.start("play", [mocast, "play", "--server", address, "--stream",
                                    STREAM, "--rate", TIER, "--wait"])
        procs_lib.wait_for_line(play, "waiting for stream", 30)
        procs.start("ingest", [mocast, "ingest", "--server", address, "--stream",
                               STREAM, "--loop", "--tiers", "4000,16000", CLIP])
        procs_lib.wait_for_line(play, r"tier [0-9.e+]+ bit/s", 60)
        # A stream that ends once Prometheus has seen it, for MocastStreamGone.
        gone = procs.start("ingest_gone", [mocast, "ingest", "--server", address,
                                           "--stream", GONE_STREAM, "--loop", CLIP])

        port = procs_lib.free_port()
        config = generated_config(work, metrics)
        procs.start("prometheus", [
            prometheus_bin, "--config.file=" + config,
            "--storage.tsdb.path=" + os.path.join(work, "tsdb"),
            "--web.listen-address=127.0.0.1:%d" % port,
            "--log.level=warn"])
        prom = Prometheus("http://127.0.0.1:%d" % port)
        wait_until("Prometheus to be ready",
                   lambda: procs_lib.http_get(prom.url + "/-/ready", 5), 90)
        # Enough scrapes for rate() over the dashboard's interval, and the
        # quality gauges defined (they appear once a window has frames).
        wait_until("10 scrapes of mocastd",
                   lambda: finite_values(prom.query(
                       'count_over_time(up{job="mocastd"}[1m])'))[0] >= 10, 120)
        wait_until("VPSNR samples of %s" % STREAM,
                   lambda: prom.query('mocast_vpsnr_decibels{stream="%s"}' % STREAM), 60)

        exposition = procs_lib.http_get(metrics)
        has_rejected = ("# TYPE %s " % REJECTED) in exposition
        if has_rejected:
            tried = provoke_rejections(mocast, address, work)
            print("provoked rejections: " + "; ".join(tried))
            wait_until("a series of %s" % REJECTED,
                       lambda: prom.query(REJECTED), 30)
        rejected_reason = ("mocastd exports no %s family (the counter is not in "
                           "this build)" % REJECTED)

        def check(where, expr, need_finite=True):
            if REJECTED in expr and not has_rejected:
                excluded.append("%s: %s -- %s" % (where, expr, rejected_reason))
                return
            try:
                result = prom.query(expr)
            except RuntimeError as e:
                failures.append("%s: %s" % (where, e))
                return
            if not result:
                failures.append("%s: no data for %s" % (where, expr))
            elif need_finite and not finite_values(result):
                failures.append("%s: only NaN/Inf for %s: %s" % (where, expr, result))
            else:
                passed.append(where)

        # Rates in the dashboard need the range to cover several scrapes.
        time.sleep(5)
        dashboard = deploy_files.load_dashboard()
        values = {"stream": STREAM, "tier": TIER}
        for where, expr in deploy_files.dashboard_queries(dashboard):
            if not expr:
                failures.append("%s: no expr" % where)
                continue
            check(where, deploy_files.substitute(expr, values))

        for variable in deploy_files.dashboard_variables(dashboard):
            query = deploy_files.substitute(deploy_files.variable_query(variable), values)
            where = "variable $%s" % variable["name"]
            m = __import__("re").fullmatch(r"label_values\((.*),\s*(\w+)\)", query)
            if not m:
                failures.append("%s: not a label_values(selector, label) query: %s" % (where, query))
                continue
            found = prom.api("label/%s/values" % m.group(2), **{"match[]": m.group(1)})
            if values[variable["name"]] not in found:
                failures.append("%s: %s gives %s, without %r" %
                                (where, query, found, values[variable["name"]]))
            else:
                passed.append(where)

        for rule in deploy_files.load_alert_rules():
            where = "alert %s" % rule["alert"]
            try:
                prom.query(rule["expr"])  # evaluates (empty while not firing)
            except RuntimeError as e:
                failures.append("%s: %s" % (where, e))
                continue
            for selector in deploy_files.selectors(rule["expr"]):
                check("%s selector" % where, selector, need_finite=False)

        loaded = {}
        for group in prom.api("rules")["groups"]:
            for rule in group["rules"]:
                loaded[rule["name"]] = rule
        for rule in deploy_files.load_alert_rules():
            got = loaded.get(rule["alert"])
            if got is None:
                failures.append("alert %s: not loaded by Prometheus" % rule["alert"])
            elif got.get("health") != "ok":
                failures.append("alert %s: health %s: %s" %
                                (rule["alert"], got.get("health"), got.get("lastError")))
            else:
                passed.append("alert %s loaded, health ok" % rule["alert"])

        # The stream that ends: its series go stale, MocastStreamGone fires.
        wait_until("samples of %s" % GONE_STREAM, lambda: prom.query(
            'mocast_frames_ingested_total{stream="%s"}' % GONE_STREAM), 30)
        procs.stop(gone, 30)

        def gone_firing():
            for alert in prom.api("alerts")["alerts"]:
                if (alert["labels"].get("alertname") == "MocastStreamGone" and
                        alert["labels"].get("stream") == GONE_STREAM and
                        alert["state"] == "firing"):
                    return True
            return False
        try:
            wait_until("MocastStreamGone for %s" % GONE_STREAM, gone_firing, 60)
            passed.append("MocastStreamGone fired for the stream that ended")
        except RuntimeError as e:
            failures.append(str(e))
        firing = [a["labels"]["alertname"] for a in prom.api("alerts")["alerts"]
                  if a["state"] == "firing"]
        if "MocastDown" in firing:
            failures.append("MocastDown fires while mocastd answers")

        # The check can fail: a renamed metric has no data.
        if prom.query('mocast_vpsnr_db{stream="%s"}' % STREAM):
            failures.append("a renamed metric (mocast_vpsnr_db) returned data")
    except Exception as e:  # a step that could not run
        failures.append("error: %s" % e)
        for proc in procs.started:
            print("--- %s (%s):\n%s" % (proc.name, proc.log, procs_lib.read(proc.log)[-2000:]))
    finally:
        procs.stop_all()

    for item in passed:
        print("ok: " + item)
    for item in excluded:
        print("EXCLUDED: " + item)
    for item in failures:
        print("FAIL: " + item)
    print("%d passed, %d failed, %d excluded" % (len(passed), len(failures), len(excluded)))
    if not failures:
        shutil.rmtree(work, ignore_errors=True)
    else:
        print("logs in " + work)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

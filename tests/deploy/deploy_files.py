"""Reads the files of deploy/ for the deployment tests: the queries of the
Grafana dashboard and of the alert rules, the metric selectors inside a
PromQL expression, and Grafana's variables substituted for a query."""

import json
import os
import re

import yaml

SOURCE_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEPLOY = os.path.join(SOURCE_ROOT, "deploy")
DASHBOARD = os.path.join(DEPLOY, "grafana", "dashboards", "mocast-quality.json")
ALERTS = os.path.join(DEPLOY, "alerts.yml")
PROMETHEUS_CONFIG = os.path.join(DEPLOY, "prometheus.yml")

# Grafana's own variables, with a value for a Prometheus scraped every second.
GRAFANA_BUILTINS = {
    "__rate_interval": "15s",
    "__interval": "5s",
    "__range": "1m",
}

# A metric name at the start of a vector selector: a word that is not a
# function call (followed by "(") nor a label name inside "{...}" / "by (...)".
_PROMQL_WORDS = {
    "by", "without", "on", "ignoring", "group_left", "group_right", "bool",
    "and", "or", "unless", "offset",
}
_AGGREGATIONS = {
    "sum", "min", "max", "avg", "group", "stddev", "stdvar", "count",
    "count_values", "bottomk", "topk", "quantile",
}


def load_dashboard(path=DASHBOARD):
    with open(path) as f:
        return json.load(f)


def dashboard_panels(dashboard):
    """Every panel, those inside rows included."""
    for panel in dashboard.get("panels", []):
        yield panel
        for inner in panel.get("panels", []):
            yield inner


def dashboard_queries(dashboard):
    """(where, expr) for each target of each panel."""
    for panel in dashboard_panels(dashboard):
        for target in panel.get("targets", []):
            where = "panel %r target %s" % (panel.get("title"), target.get("refId"))
            yield where, target.get("expr")


def dashboard_variables(dashboard):
    return dashboard.get("templating", {}).get("list", [])


def variable_query(variable):
    query = variable.get("query")
    if isinstance(query, dict):
        query = query.get("query")
    return query


def load_alert_rules(path=ALERTS):
    with open(path) as f:
        rules = yaml.safe_load(f)
    for group in rules["groups"]:
        for rule in group["rules"]:
            yield rule


def substitute(expr, values):
    """Replaces $name, ${name} and [[name]] by values[name] (Grafana's
    builtins included); raises KeyError naming an unknown variable."""
    table = dict(GRAFANA_BUILTINS)
    table.update(values)

    def repl(match):
        name = match.group(1) or match.group(2) or match.group(3)
        if name not in table:
            raise KeyError("unknown variable $%s in %r" % (name, expr))
        return table[name]

    return re.sub(r"\$\{(\w+)(?::\w+)?\}|\$(\w+)|\[\[(\w+)\]\]", repl, expr)


def variable_names(expr):
    return set(n for groups in re.findall(r"\$\{(\w+)[^}]*\}|\$(\w+)|\[\[(\w+)\]\]", expr)
               for n in groups if n)


def selectors(expr):
    """The vector selectors of a PromQL expression (metric name and its
    {label matchers}, range and offset left out), in order, without
    duplicates. Good enough for the expressions of deploy/: names are words
    not followed by "(", outside label braces and grouping lists."""
    found = []
    i = 0
    n = len(expr)
    while i < n:
        c = expr[i]
        if c == '"':  # a string literal: skip it
            j = i + 1
            while j < n and expr[j] != '"':
                j += 2 if expr[j] == "\\" else 1
            i = j + 1
            continue
        if c == "{":  # label matchers of a selector already taken
            i = expr.index("}", i) + 1
            continue
        if c == "[":  # a range or subquery duration
            i = expr.index("]", i) + 1
            continue
        m = re.match(r"[a-zA-Z_:][a-zA-Z0-9_:]*", expr[i:])
        if m and (i == 0 or not (expr[i - 1].isalnum() or expr[i - 1] in "_.")):
            word = m.group(0)
            end = i + len(word)
            rest = expr[end:].lstrip()
            if word in _PROMQL_WORDS:
                if rest.startswith("("):  # by (a, b): a label list
                    end = expr.index(")", end) + 1
                i = end
                continue
            if rest.startswith("(") or word in _AGGREGATIONS:  # a function
                i = end
                continue
            selector = word
            if rest.startswith("{"):
                start = expr.index("{", end)
                close = expr.index("}", start)
                selector += expr[start:close + 1]
                end = close + 1
            if selector not in found:
                found.append(selector)
            i = end
            continue
        if m:
            i += len(m.group(0))
            continue
        i += 1
    return found

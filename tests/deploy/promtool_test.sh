#!/usr/bin/env bash
# promtool on deploy/: the scrape configuration (with the rule file it
# names), the alert rules, and the rules' unit tests (deploy/alerts_test.yml).
# Exit 77 (skipped) where promtool is not installed.
set -euo pipefail
cd "$(dirname "$0")/../../deploy"
if ! command -v promtool >/dev/null; then
  echo "SKIP: promtool is not installed (scripts/setup installs Debian's prometheus)"
  exit 77
fi
promtool check config prometheus.yml
promtool check rules alerts.yml
promtool test rules alerts_test.yml
echo "promtool: config, rules and rule unit tests pass"

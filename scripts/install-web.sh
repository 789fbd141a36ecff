#!/usr/bin/env bash
# Installs the dashboard's front-end packages (chart library, playwright-core for the browser
# test) from the npm registry, pinned by web/package-lock.json. Nothing is fetched at run time.
set -euo pipefail
cd "$(dirname "$0")/../web"
[[ -f package.json ]] || exit 0
if [[ -f package-lock.json ]]; then npm ci --no-audit --no-fund --loglevel=error; else npm install --no-audit --no-fund --loglevel=error; fi

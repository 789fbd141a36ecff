#!/usr/bin/env bash
# The API with curl. Start the service first:
#   FV_TOKEN=secret build/forceverify serve --store cell.db
set -euo pipefail
URL=${URL:-http://127.0.0.1:8470}
# A synthetic 1000-sample fz trace at 500 Hz (python only builds the JSON).
BODY=$(python3 -c 'import json,math; print(json.dumps({"samples": {"fz": [-5 - 10/(1+math.exp(-(i/1000-0.3)*40)) for i in range(1000)]}, "sample_rate_hz": 500}))')
curl -s "$URL/v1/health"; echo
REPLY=$(curl -s -X POST "$URL/v1/tasks/default/trials" -H 'Content-Type: application/json' -d "$BODY")
echo "$REPLY"
ID=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["trial_id"])' "$REPLY")
curl -s -X POST "$URL/v1/trials/$ID/label" -H "Authorization: Bearer ${FV_TOKEN:?set FV_TOKEN}" \
     -H 'Content-Type: application/json' -d '{"label": "positive", "source": "height_check"}'; echo
curl -s "$URL/v1/tasks/default/stats" | python3 -c 'import json,sys; s=json.load(sys.stdin); print(s["counters"], s["window"])'
curl -s "$URL/metrics" | head -5

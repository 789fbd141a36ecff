// forceverify dashboard: polls GET /v1/tasks/{task}/stats and draws it with uPlot.
// Every number shown is the API's value, formatted by Format(); each tile keeps the raw
// value in data-value so the browser test can compare it with the API exactly.
"use strict";
(function () {
  const params = new URLSearchParams(location.search);
  const intervalMs = Math.max(200, Number(params.get("interval") || 1000));
  const colours = { positive: "#1a7f37", negative: "#b35900", uncertain: "#0550ae" };
  let task = params.get("task") || "";
  let charts = {};
  let traceKey = "";

  function Format(value, kind) {
    if (value === null || value === undefined) return "n/a";
    if (kind === "share") return (100 * value).toFixed(1) + " %";
    if (kind === "seconds") return value.toFixed(1) + " s";
    if (kind === "duration") {
      const h = Math.floor(value / 3600), m = Math.floor((value % 3600) / 60), s = Math.round(value % 60);
      return h > 0 ? `${h} h ${m} min` : m > 0 ? `${m} min ${s} s` : `${s} s`;
    }
    return String(value);
  }
  function SetTile(id, value, kind) {
    const el = document.getElementById(id);
    el.textContent = Format(value, kind);
    el.dataset.value = value === null ? "null" : String(value);
  }
  function Width(id) { return Math.max(300, document.getElementById(id).clientWidth - 10); }
  function LineChart(id, series, yRange) {
    const opts = {
      width: Width(id), height: 220,
      scales: { x: { time: false }, y: yRange ? { range: yRange } : {} },
      axes: [{ label: "trial id" }, {}],
      series: [{ label: "trial" }].concat(series),
    };
    return new uPlot(opts, [[]].concat(series.map(() => [])), document.getElementById(id));
  }
  function EnsureCharts(window) {
    if (charts.precision) return;
    document.getElementById("window-length").textContent = `(last ${window} trials)`;
    charts.precision = LineChart("chart-precision", [
      { label: "precision", stroke: "#1a7f37", width: 2 },
      { label: "recall", stroke: "#8250df", width: 1, dash: [4, 4] }], [0, 1.02]);
    charts.uncertain = LineChart("chart-uncertain", [{ label: "uncertain share", stroke: "#0550ae", width: 2 }], [0, 1.02]);
    charts.cycle = LineChart("chart-cycle", [{ label: "cycle time (s)", stroke: "#444", width: 2 }]);
  }
  function DrawTraces(latest) {
    const key = latest.map((t) => t.trial_id + ":" + t.verdict + ":" + t.label).join(",");
    if (key === traceKey) return;
    traceKey = key;
    const el = document.getElementById("chart-traces");
    if (charts.traces) { charts.traces.destroy(); charts.traces = null; }
    const shown = latest.slice(0, 8).reverse();
    if (shown.length === 0) return;
    const n = Math.max(...shown.map((t) => t.features.length));
    const x = Array.from({ length: n }, (_, i) => i);
    const data = [x].concat(shown.map((t) => t.features));
    const series = [{ label: "feature" }].concat(shown.map((t) => ({
      label: `#${t.trial_id} ${t.verdict}`, stroke: colours[t.verdict] || "#999", width: 1.2 })));
    charts.traces = new uPlot({ width: Width("chart-traces"), height: 220, scales: { x: { time: false } },
      axes: [{ label: "feature index" }, { label: "N" }], series }, data, el);
  }
  function DrawTable(latest) {
    const body = document.querySelector("#latest tbody");
    body.replaceChildren(...latest.map((t) => {
      const tr = document.createElement("tr");
      tr.dataset.trialId = t.trial_id;
      const cells = [t.trial_id, t.verdict, t.k ? `${t.positive_votes}/${t.k}` : "-", t.label || "-", t.reason || ""];
      cells.forEach((c, i) => {
        const td = document.createElement("td");
        td.textContent = c;
        if (i === 1) td.className = t.verdict;
        tr.appendChild(td);
      });
      return tr;
    }));
  }
  function Render(s) {
    const c = s.counters;
    SetTile("submitted", c.submitted);
    SetTile("decided", c.decided);
    SetTile("uncertain", c.uncertain);
    SetTile("pending", c.pending_verification);
    SetTile("base-size", c.base_size);
    SetTile("skipped", s.verifications_skipped);
    SetTile("seconds-saved", s.seconds_saved, "duration");
    SetTile("window-precision", s.window.precision, "share");
    SetTile("window-uncertain", s.window.uncertain_share, "share");
    SetTile("window-cycle", s.window.mean_cycle_time_s, "seconds");
    EnsureCharts(s.window.length);
    const x = s.series.trial_id;
    charts.precision.setData([x, s.series.precision, s.series.recall]);
    charts.uncertain.setData([x, s.series.uncertain_share]);
    charts.cycle.setData([x, s.series.cycle_time_s]);
    DrawTraces(s.latest);
    DrawTable(s.latest);
    document.body.dataset.submitted = c.submitted;
  }
  async function Poll() {
    const status = document.getElementById("status");
    try {
      if (!task) {
        const health = await (await fetch("/v1/health")).json();
        const select = document.getElementById("task");
        select.replaceChildren(...health.tasks.map((t) => new Option(t, t)));
        select.onchange = () => { task = select.value; traceKey = ""; Poll(); };
        task = health.tasks[0];
      }
      const r = await fetch(`/v1/tasks/${encodeURIComponent(task)}/stats`);
      if (!r.ok) throw new Error(`HTTP ${r.status}`);
      Render(await r.json());
      status.textContent = "updated " + new Date().toLocaleTimeString();
      status.className = "status";
    } catch (e) {
      status.textContent = "error: " + e.message;
      status.className = "status error";
    }
  }
  Poll();
  setInterval(Poll, intervalMs);
})();

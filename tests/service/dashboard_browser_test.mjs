// Browser test of the dashboard: starts `forceverify serve` on an ephemeral loopback port with
// a fresh store, feeds it synthetic trials over the API, and drives Debian's headless Chromium
// with playwright-core (from web/node_modules): the page loads, updates after new trials
// arrive, and shows the numbers GET /v1/tasks/{task}/stats returns. Saves a screenshot.
//   node dashboard_browser_test.mjs <forceverify binary> <web dir> <screenshot.png>
// Exit 77 (ctest: skipped) when Chromium or playwright-core is not installed.
import { spawn } from "node:child_process";
import { createRequire } from "node:module";
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import path from "node:path";

const [binary, webDir, screenshot] = process.argv.slice(2);
const chromiumPath = "/usr/bin/chromium";
const token = "browser-test-token-1234";
if (!existsSync(chromiumPath) || !existsSync(path.join(webDir, "node_modules/playwright-core"))) {
  console.log("SKIP: needs /usr/bin/chromium and web/node_modules (scripts/install-web.sh)");
  process.exit(77);
}
const require = createRequire(path.resolve(webDir, "package.json"));
const { chromium } = require("playwright-core");

function Fail(message) { throw new Error(message); }

// A seeded generator (mulberry32) so the trials are the same every run.
function Rng(seed) {
  return () => {
    seed |= 0; seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}
const rng = Rng(20261213);
function SyntheticFz(positive, n = 1000) {
  const shift = (rng() - 0.5) * 0.06;
  return Array.from({ length: n }, (_, i) => {
    const t = i / n + shift;
    let f = -5 - 10 / (1 + Math.exp(-(t - 0.3) * 40));
    if (positive) f += -25 * Math.exp(-(((t - 0.6) / 0.03) ** 2)) + 8 / (1 + Math.exp(-(t - 0.65) * 60));
    else f -= 30 * Math.max(0, t - 0.5);
    return f + (rng() - 0.5) * 0.6;
  });
}

const dir = mkdtempSync(path.join(tmpdir(), "fv-browser-"));
const server = spawn(binary, ["serve", "--store", path.join(dir, "cell.db"), "--port", "0", "--token", token],
                     { stdio: ["ignore", "pipe", "inherit"] });
let browser;
try {
  const base = await new Promise((resolve, reject) => {
    let out = "";
    server.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/listening on (http:\/\/127\.0\.0\.1:\d+)\//);
      if (m) resolve(m[1]);
    });
    server.on("exit", (code) => reject(new Error(`forceverify serve exited with ${code}: ${out}`)));
    setTimeout(() => reject(new Error("forceverify serve did not start in 60 s")), 60000);
  });
  async function Api(method, url, body, auth) {
    const headers = { "Content-Type": "application/json" };
    if (auth) headers.Authorization = `Bearer ${token}`;
    const r = await fetch(base + url, { method, headers, body: body && JSON.stringify(body) });
    const j = await r.json();
    if (!r.ok) Fail(`${method} ${url}: ${r.status} ${JSON.stringify(j)}`);
    return j;
  }
  let lastId = 0;
  async function Feed(n) {
    for (let i = 0; i < n; ++i) {
      const positive = i % 2 === 0;
      const t = await Api("POST", "/v1/tasks/default/trials", { samples: { fz: SyntheticFz(positive) }, sample_rate_hz: 500 });
      lastId = t.trial_id;
      if (t.verify_required) {
        await Api("POST", `/v1/trials/${t.trial_id}/label`, { label: positive ? "positive" : "negative" }, true);
      } else if (i % 3 === 0) {  // audit some decided trials, so the window precision is defined
        await Api("POST", `/v1/trials/${t.trial_id}/label`, { label: positive ? "positive" : "negative", source: "operator" }, true);
      }
    }
  }
  await Feed(40);

  const profile = mkdtempSync(path.join(tmpdir(), "fv-chromium-"));
  browser = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath, headless: true, viewport: { width: 1400, height: 1000 },
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  const page = browser.pages()[0] || await browser.newPage();
  const offsite = [];
  page.on("request", (req) => { if (!req.url().startsWith(base)) offsite.push(req.url()); });
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(String(e)));
  await page.goto(`${base}/?interval=300`);

  async function ExpectTilesMatchApi(submitted) {
    await page.waitForFunction((n) => document.getElementById("submitted").dataset.value === String(n),
                               submitted, { timeout: 20000 });
    const s = await Api("GET", "/v1/tasks/default/stats");
    if (s.counters.submitted !== submitted) Fail(`API submitted ${s.counters.submitted} != ${submitted}`);
    const tiles = await page.evaluate(() => Object.fromEntries(
      [...document.querySelectorAll(".tile .value")].map((e) => [e.id, e.dataset.value])));
    const want = {
      "submitted": s.counters.submitted, "decided": s.counters.decided, "uncertain": s.counters.uncertain,
      "pending": s.counters.pending_verification, "base-size": s.counters.base_size,
      "skipped": s.verifications_skipped, "seconds-saved": s.seconds_saved,
      "window-precision": s.window.precision, "window-uncertain": s.window.uncertain_share,
      "window-cycle": s.window.mean_cycle_time_s,
    };
    for (const [id, v] of Object.entries(want)) {
      if (tiles[id] !== String(v)) Fail(`tile ${id}: page shows ${tiles[id]}, API says ${v}`);
    }
    const firstRow = await page.$eval("#latest tbody tr", (tr) => tr.dataset.trialId);
    if (firstRow !== String(lastId)) Fail(`latest table starts with trial ${firstRow}, not ${lastId}`);
    const charts = await page.$$eval(".uplot canvas", (c) => c.length);
    if (charts < 4) Fail(`${charts} chart canvases, expected 4`);
    const precisionText = await page.$eval("#window-precision", (e) => e.textContent);
    console.log(`ok: ${submitted} trials; decided ${s.counters.decided}, window precision ${precisionText}, ` +
                `uncertain share ${(100 * s.window.uncertain_share).toFixed(1)} %`);
  }
  await ExpectTilesMatchApi(40);
  await Feed(20);  // the page must update by itself
  await ExpectTilesMatchApi(60);
  if (offsite.length) Fail(`the page fetched from outside the service: ${offsite.join(", ")}`);
  if (pageErrors.length) Fail(`page errors: ${pageErrors.join("; ")}`);
  await page.screenshot({ path: screenshot, fullPage: true });
  console.log(`screenshot: ${screenshot}`);
  await browser.close();
  rmSync(profile, { recursive: true, force: true });
} catch (e) {
  console.error("FAIL:", e.message);
  process.exitCode = 1;
  if (browser) await browser.close().catch(() => {});
} finally {
  server.kill("SIGTERM");
  rmSync(dir, { recursive: true, force: true });
}

// The browser viewer (clients/web) in a real Chromium, driven by playwright-core.
// Usage: node viewer_test.mjs BASE_URL   (env: CHROMIUM, VIEWER_SCREENSHOT)
// Prints one line of JSON with what it saw; exits 1 on the first failed check.
import { chromium } from "playwright-core";

const BASE = process.argv[2];
const TOKEN = process.env.VIEWER_TOKEN || ""; // the server's, handed to the page in its address
const SCREENSHOT = process.env.VIEWER_SCREENSHOT || "viewer.png";
const N = 6;
const seen = { checks: [] };

function check(ok, what, detail) {
  if (!ok) throw new Error(`${what}${detail === undefined ? "" : `: ${JSON.stringify(detail)}`}`);
  seen.checks.push(what);
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// The frames as they came over the wire, checked here without the page:
// ‖z − desired‖ of a frame is its error, to 1e-9 relative.
const TOL = 1e-9;
const distance = (z, d) => Math.sqrt(z.reduce((acc, [x, y], i) => acc + (x - d[i][0]) ** 2 + (y - d[i][1]) ** 2, 0));
const relative = (a, b) => (a === b ? 0 : Math.abs(a - b) / Math.abs(b));
const same = (a, b) => JSON.stringify(a) === JSON.stringify(b); // the same doubles, parsed from the same text
const centroid = (ps) => ps.reduce((c, [x, y]) => [c[0] + x / ps.length, c[1] + y / ps.length], [0, 0]);
const minPairDistance = (ps) => Math.min(...ps.flatMap(([x, y], i) => ps.slice(i + 1).map(([u, v]) => Math.hypot(x - u, y - v))));
function worstFrameError(frames) {
  let worst = 0;
  for (const f of frames) {
    if (!Array.isArray(f.desired) || f.desired.length !== f.z.length) return Infinity;
    worst = Math.max(worst, relative(distance(f.z, f.desired), f.error));
  }
  return worst;
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"],
});
let failure = null;
try {
  const page = await browser.newPage({ viewport: { width: 1500, height: 1050 } });
  const consoleErrors = [];
  page.on("console", (m) => { if (m.type() === "error") consoleErrors.push(m.text()); });
  page.on("pageerror", (e) => consoleErrors.push(`pageerror: ${e.message}`));
  const failed = [];
  page.on("requestfailed", (r) => failed.push(`${r.url()} ${r.failure()?.errorText}`));
  // every WebSocket the page opens: the messages it sent and the frames it got
  const sockets = [];
  page.on("websocket", (ws) => {
    const rec = { url: ws.url(), sent: [], frames: [], bySeq: new Map() };
    sockets.push(rec);
    ws.on("framesent", ({ payload }) => rec.sent.push(JSON.parse(String(payload))));
    ws.on("framereceived", ({ payload }) => {
      const m = JSON.parse(String(payload));
      if (m.type !== "frame") return;
      rec.frames.push(m);
      rec.bySeq.set(m.seq, m);
    });
  });
  const state = () => page.evaluate(() => ({ ...window.viewerState, problems: undefined, transform: undefined,
    goals: undefined, drawn: undefined }));
  // What the page's scene took from each frame and what each draw showed,
  // against the frames on the wire: the same desired positions, the same segment,
  // and ‖z − goal drawn‖ the frame's error.
  async function drawnAgainstWire(rec) {
    let logs;
    for (let tries = 0; ; tries++) { // the wire's events may trail the page by a little
      logs = await page.evaluate(() => ({ goals: window.viewerState.goals, drawn: window.viewerState.drawn }));
      if (logs.goals.every((g) => rec.bySeq.has(g.seq)) || tries > 40) break;
      await sleep(50);
    }
    const bad = [];
    let worst = 0;
    for (const [what, log] of [["goals", logs.goals], ["drawn", logs.drawn]]) {
      for (const e of log) {
        const f = rec.bySeq.get(e.seq);
        if (!f || !same(e.goal, f.desired) || e.segment !== f.segment) {
          bad.push({ what, seq: e.seq, segment: e.segment, frame: f ? f.segment : "missing" });
          continue;
        }
        worst = Math.max(worst, relative(distance(f.z, e.goal), f.error));
      }
    }
    return { ...logs, bad: bad.slice(0, 5), badCount: bad.length, worst };
  }
  const waitState = (predicate, arg, timeout = 20000) =>
    page.waitForFunction(predicate, arg, { timeout, polling: 50 });
  const fill = (id, value) => page.fill(`#${id}`, String(value));

  // 1. The page loads, its modules run, nothing is logged as an error.
  const response = await page.goto(`${BASE}/${TOKEN ? `#token=${encodeURIComponent(TOKEN)}` : ""}`,
    { waitUntil: "load" });
  check(response.status() === 200, "GET / is 200", response.status());
  await page.waitForSelector("body[data-ready=true]", { timeout: 10000 });
  check(await page.title() === "Formation viewer — formation-server", "title", await page.title());
  check(consoleErrors.length === 0 && failed.length === 0, "no console errors or failed requests on load",
    { consoleErrors, failed });

  // 2. Jacobi n = 6: the analysis, D and the eigenvalues of DΦ⁻¹ on the plane.
  await page.selectOption("#transform-kind", "jacobi");
  await fill("transform-n", N);
  await page.click("#analyse");
  await page.waitForSelector("[data-testid=d-table] tbody tr", { timeout: 15000 });
  const analysis = await page.evaluate(() => ({
    minors: document.querySelectorAll("[data-testid=leading-minors] tbody tr").length,
    phiEig: document.querySelectorAll("[data-testid=phi-eigenvalues] tbody tr").length,
    condition: document.querySelector("[data-testid=condition-number]")?.textContent,
    d: [...document.querySelectorAll("[data-testid=d-table] tbody tr")].map((r) => r.cells[1].textContent),
    tableEig: [...document.querySelectorAll("[data-testid=dphi-eigenvalues] tbody tr")].map((r) => Number(r.dataset.re)),
    plotted: [...document.querySelectorAll("[data-testid=complex-plane] [data-series=dphi] circle")]
      .map((c) => [Number(c.dataset.re), Number(c.dataset.im), Number(c.getAttribute("cx"))]),
    plottedPhi: document.querySelectorAll("[data-testid=complex-plane] [data-series=phi] circle").length,
    axis: (() => { const a = document.querySelector("[data-testid=imaginary-axis]");
      return a ? Number(a.getAttribute("x1")) : null; })(),
    stable: document.querySelector("[data-testid=stable]")?.textContent,
    minRe: Number(document.querySelector("[data-testid=min-real-part]")?.textContent.replace("−", "-")),
  }));
  seen.analysis = analysis;
  check(analysis.minors === N && analysis.phiEig === N, "6 leading minors and 6 eigenvalues of Φ⁻¹ shown", analysis);
  check(Math.abs(Number(analysis.condition) - Math.sqrt(6)) < 1e-3, "condition number of Jacobi n = 6 is √6", analysis.condition);
  check(analysis.d.length === N && analysis.d.every((t) => t !== ""), "D has 6 entries", analysis.d);
  check(analysis.plotted.length === N && analysis.plottedPhi === N, "6 + 6 eigenvalues plotted", analysis.plotted);
  check(analysis.plotted.every(([re]) => re > 0) && analysis.tableEig.every((re) => re > 0),
    "every displayed eigenvalue of DΦ⁻¹ has Re > 0", analysis);
  check(analysis.axis !== null && analysis.plotted.every(([, , cx]) => cx > analysis.axis),
    "every DΦ⁻¹ marker is right of the imaginary axis", analysis);
  check(/^Stable/.test(analysis.stable) && analysis.minRe > 0, "the stabilizer is reported stable", analysis.stable);
  const viewerStab = await page.evaluate(() => window.viewerState.stabilizer);
  check(viewerStab.eigenvalues.length === N && viewerStab.eigenvalues.every(([re]) => re > 0),
    "viewerState holds the server's eigenvalues", viewerStab);

  // 3. The paper's transform: its vanishing leading minors are flagged.
  await page.selectOption("#transform-kind", "paper_hexagon");
  await page.click("#analyse");
  await page.waitForFunction(() => document.querySelector("[data-testid=transform-n-value]")?.textContent === "6"
    && document.querySelectorAll("[data-testid=leading-minors] td").length
    && [...document.querySelectorAll("[data-testid=leading-minors] td")].some((c) => c.textContent.includes("vanishes"))
    && document.querySelector("[data-testid=stabilizer-facts]")?.textContent.includes("paper") === false,
  null, { timeout: 15000 }).catch(() => {});
  const paper = await page.evaluate(() => ({
    vanishing: [...document.querySelectorAll("[data-testid=leading-minors] tbody tr")]
      .filter((r) => r.cells[1].textContent.includes("vanishes")).length,
    plotted: [...document.querySelectorAll("[data-testid=complex-plane] [data-series=dphi] circle")].map((c) => Number(c.dataset.re)),
    stabilizer: window.viewerState.stabilizer,
  }));
  check(paper.vanishing === 3, "the paper's transform has 3 vanishing leading minors (k = 2, 3, 4)", paper);
  check(paper.plotted.length === N && paper.plotted.every((re) => re > 0), "paper: DΦ⁻¹ eigenvalues plotted, Re > 0", paper);
  await page.selectOption("#transform-kind", "jacobi");

  // 4. A stream: regular hexagon, avoidance R = 1, r = 0.4, at 1× so that it outlasts the checks.
  await page.selectOption("#shape-kind", "regular_polygon");
  await fill("shape-side", 2);
  await fill("avoid-R", 1);
  await fill("avoid-r", 0.4);
  await fill("duration", 40);
  await fill("sample-interval", 0.05);
  await page.selectOption("#speed", "1");
  await page.click("#start");
  await waitState(() => window.viewerState.framesDrawn >= 10);
  let s = await state();
  check(s.phase === "running", "the stream is running", s.phase);
  check(s.agentsDrawn === N && s.desiredDrawn === N, "6 agents and 6 desired positions drawn", s);
  check(await page.getAttribute("#scene", "data-agents") === String(N), "canvas data-agents = 6");
  const pixels = await page.evaluate(() => {
    const c = document.getElementById("scene");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let ink = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] < 235 || d[i + 1] < 235 || d[i + 2] < 235) ink++;
      if (d[i + 3] === 255 && Math.max(d[i], d[i + 1], d[i + 2]) - Math.min(d[i], d[i + 1], d[i + 2]) > 80) {
        colours.add(`${d[i] >> 4},${d[i + 1] >> 4},${d[i + 2] >> 4}`);
      }
    }
    return { ink, total: c.width * c.height, colours: colours.size };
  });
  seen.pixels = pixels;
  check(pixels.ink > 2000, "the scene canvas is not blank", pixels);
  check(pixels.colours >= 4, "agents are drawn in several colours", pixels);
  const p0 = s.errorPoints;
  await sleep(1000);
  s = await state();
  check(s.errorPoints > p0 && s.distancePoints > 0, "the error plot grows", { before: p0, after: s.errorPoints });
  const live = sockets.at(-1);
  const streamPath = TOKEN ? `/api/v1/stream?token=${encodeURIComponent(TOKEN)}` : "/api/v1/stream";
  check(sockets.length === 1 && live.url.endsWith(streamPath), "one WebSocket, to /api/v1/stream (with the token)",
    sockets.map((r) => r.url));
  check(live.sent[0]?.type === "start" && live.sent[0].desired === true, "the start message asks for \"desired\": true",
    live.sent[0]);
  check(live.frames.length > 10 && live.frames.every((f) => f.segment === 0 && f.desired?.length === N),
    "every frame carries segment 0 and 6 desired positions", live.frames.slice(0, 2));
  check(worstFrameError(live.frames) <= TOL, "‖z − desired‖ of every frame is its error (1e-9 relative)",
    worstFrameError(live.frames));
  check(live.frames.every((f) => Math.abs(minPairDistance(f.desired) - 2) < 1e-9 && Math.hypot(...centroid(f.desired)) < 1e-9),
    "the frames' desired positions are the hexagon of side 2 about the origin", live.frames[0].desired);
  let drawn = await drawnAgainstWire(live);
  check(drawn.badCount === 0 && drawn.drawn.length > 5, "the drawn desired positions are the frames' desired",
    { bad: drawn.bad, drawn: drawn.drawn.length });
  check(drawn.worst <= TOL, "the desired positions drawn give the server's error", drawn.worst);
  await sleep(1500);
  const errorLine = await page.evaluate(() => {
    const e = document.getElementById("error-chart");
    const d = e.getContext("2d").getImageData(0, 0, e.width, e.height).data;
    let blue = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i + 2] > 200 && d[i] < 80) blue++;
    return blue;
  });
  check(errorLine > 40, "the error chart has its line", errorLine);

  // 5. Pause stops the frames; resume restarts them.
  await page.click("#pause");
  await waitState(() => window.viewerState.phase === "paused");
  await sleep(600); // frames already on their way
  const paused = await state();
  await sleep(1500);
  const stillPaused = await state();
  check(stillPaused.framesReceived === paused.framesReceived && stillPaused.lastT === paused.lastT,
    "no frames while paused", { paused: paused.lastT, later: stillPaused.lastT });
  check(await page.textContent("#pause") === "Resume", "the pause button offers Resume");
  await page.click("#pause");
  await waitState((t) => window.viewerState.lastT > t + 0.2, paused.lastT, 5000);
  s = await state();
  check(s.phase === "running", "resumed", s.phase);
  check(s.lastT - paused.lastT < 1.5, "resume continues where the pause was (no jump)", { from: paused.lastT, at: s.lastT });

  // 6. Retarget: a larger, rotated hexagon; the viewer switches its goal when the server does.
  await fill("shape-side", 3);
  await page.selectOption("#tf-rotation-kind", "constant");
  await fill("tf-rotation-value", 0.5);
  await page.click("#retarget");
  await waitState(() => window.viewerState.retargetsApplied === 1, null, 10000);
  await sleep(500);
  s = await state();
  const segments = live.frames.map((f) => f.segment);
  const k = segments.indexOf(1); // the first frame tracking the new formation
  check(k > 0 && segments.slice(0, k).every((g) => g === 0) && segments.slice(k).every((g) => g === 1),
    "after the retarget the segment goes 0 → 1, once", { k, segments: [...new Set(segments)] });
  const [before, first] = [live.frames[k - 1], live.frames[k]];
  check(first.seq === before.seq + 1 || first.dropped > 0, "no frame is lost at the switch", { before: before.seq, first: first.seq });
  check(!same(before.desired, first.desired) && Math.abs(minPairDistance(first.desired) - 3) < 1e-9
      && live.frames.slice(k).every((f) => same(f.desired, first.desired)),
  "segment 1's desired positions are the hexagon of side 3", { before: before.desired, first: first.desired });
  check(worstFrameError(live.frames) <= TOL, "‖z − desired‖ is every frame's error across the retarget (1e-9 relative)",
    worstFrameError(live.frames));
  check(s.segment === 1 && s.segmentStarts.length === 2 && s.segmentStarts[1].seq === first.seq
      && s.segmentStarts[1].t === first.t, "the page saw segment 1 begin at that frame", { starts: s.segmentStarts, k: first.seq });
  drawn = await drawnAgainstWire(live);
  const took = (seq) => drawn.goals.find((g) => g.seq === seq);
  check(took(before.seq) && same(took(before.seq).goal, before.desired) && same(took(first.seq).goal, first.desired),
    "the scene's goal switches exactly at the first frame of segment 1", { before: took(before.seq), first: took(first.seq) });
  const lastOld = drawn.drawn.filter((d) => d.seq < first.seq).at(-1);
  const firstNew = drawn.drawn.find((d) => d.seq >= first.seq);
  check(lastOld && firstNew && lastOld.segment === 0 && same(lastOld.goal, before.desired) && firstNew.segment === 1
      && same(firstNew.goal, first.desired), "the drawn goal switches at the first drawn frame of segment 1",
  { lastOld: lastOld?.seq, firstNew: firstNew?.seq, switchFrame: first.seq });
  seen.retarget = { seq: first.seq, t: first.t, firstNewDrawn: firstNew.seq };
  check(drawn.badCount === 0, "after the retarget the drawn desired positions are still the frames' desired", drawn.bad);
  check(drawn.worst <= TOL, "after the retarget the drawn goal still gives the server's error", drawn.worst);
  const markers = await page.evaluate(() => ["error-chart", "distance-chart"].map((id) => document.getElementById(id).dataset.markers));
  check(markers.every((m) => m === String(first.t)), "both plots mark the switch at the first frame of segment 1",
    { markers, t: first.t });

  // 7. Speed, then stop: summary, close 1000.
  await page.selectOption("#speed", "4");
  const tBefore = s.lastT;
  await sleep(1500);
  s = await state();
  check(s.lastT - tBefore > 3, "speed 4 advances faster than 1×", { from: tBefore, to: s.lastT });
  // mid-stream, after the retarget: the screenshot (docs/images/viewer.png)
  await page.screenshot({ path: SCREENSHOT, fullPage: true });
  seen.screenshot = SCREENSHOT;
  await page.click("#stop");
  await waitState(() => window.viewerState.phase === "ended", null, 10000);
  s = await state();
  check(s.closeCode === 1000 && s.summary && s.summary.stop === "cancelled", "stop: summary (cancelled), close 1000",
    { code: s.closeCode, summary: s.summary && s.summary.stop });
  check(/^si_/.test(s.simulationId) && (await page.textContent("#summary")).includes(s.simulationId),
    "the summary names the stored run", s.simulationId);
  seen.frames = { received: s.framesReceived, drawn: s.framesDrawn, lastT: s.lastT, dropped: s.dropped };
  check(s.framesReceived === live.frames.length && worstFrameError(live.frames) <= TOL,
    "the whole run: as many frames as on the wire, each error ‖z − desired‖", { page: s.framesReceived, wire: live.frames.length });
  drawn = await drawnAgainstWire(live);
  check(drawn.badCount === 0 && drawn.worst <= TOL, "the whole run: every goal drawn is its frame's desired", drawn.bad);
  check(consoleErrors.length === 0, "no console errors while streaming", consoleErrors);

  // 7b. The paper's scenario at full speed, its centroid a sum of time functions:
  // the run completes and every drawn goal gives the server's error.
  await page.selectOption("#transform-kind", "paper_hexagon");
  await page.selectOption("#shape-kind", "paper_hexagon");
  await fill("shape-side", 2);
  await page.selectOption("#tf-rotation-kind", "default");
  await page.selectOption("#tf-cx-kind", "sum");
  for (const [k, v] of [["offset", 0.5], ["rate", 0.5], ["amplitude", 1], ["omega", 2], ["phase", 0.3]]) {
    await fill(`tf-cx-${k}`, v);
  }
  await page.selectOption("#initial-kind", "line");
  await fill("duration", 4);
  await page.selectOption("#speed", "max");
  await page.click("#start");
  await waitState(() => window.viewerState.phase === "ended", null, 20000);
  s = await state();
  check(s.closeCode === 1000 && s.summary.stop === "completed" && s.lastT === 4, "the paper's run completes",
    { code: s.closeCode, stop: s.summary && s.summary.stop, t: s.lastT });
  check(s.framesReceived === 81 && s.dropped === 0, "at speed max every sample is a frame", s.framesReceived);
  const paperRun = sockets.at(-1);
  check(sockets.length === 2 && paperRun.sent[0].desired === true && paperRun.frames.length === 81,
    "paper run: its own WebSocket asking for desired, 81 frames", { sockets: sockets.length, frames: paperRun.frames.length });
  check(worstFrameError(paperRun.frames) <= TOL && paperRun.frames.every((f) => f.segment === 0),
    "paper run: ‖z − desired‖ is every frame's error, segment 0 throughout", worstFrameError(paperRun.frames));
  // c(t) = (0.5 + 0.5t + sin(2t + 0.3), sin t): the desired positions are those of the frame's own t
  const offCentre = Math.max(...paperRun.frames.map((f) => {
    const [x, y] = centroid(f.desired);
    return Math.hypot(x - (0.5 + 0.5 * f.t + Math.sin(2 * f.t + 0.3)), y - Math.sin(f.t));
  }));
  check(offCentre < 1e-9, "paper run: the desired centroid is c(t) at each frame's t", offCentre);
  drawn = await drawnAgainstWire(paperRun);
  check(drawn.badCount === 0 && drawn.worst <= TOL && s.agentsDrawn === N && drawn.drawn.length > 0,
    "paper run: drawn goals give the server's error", { bad: drawn.bad, worst: drawn.worst });
  check(s.retargetsApplied === 0 && s.segmentStarts.length === 1, "paper run: no retarget marked", s.segmentStarts);
  await page.selectOption("#tf-cx-kind", "default");
  await page.selectOption("#initial-kind", "random");
  await page.selectOption("#transform-kind", "jacobi");
  await page.selectOption("#shape-kind", "regular_polygon");

  // 7b'. A matched pairing and the lq objective: the pairing and the quality report shown.
  await page.selectOption("#pairing", "matched");
  await page.selectOption("#objective", "lq");
  await page.click("#analyse");
  await page.waitForFunction(() => /lq/.test(document.querySelector("[data-testid=stabilizer-facts]")?.textContent || ""),
    null, { timeout: 15000 });
  const designed = await page.evaluate(() => ({
    pairing: document.querySelector("[data-testid=pairing-shown]")?.textContent,
    peak: document.querySelector("[data-testid=transient-peak]")?.textContent,
    lq: document.querySelector("[data-testid=lq-ratio]")?.textContent,
  }));
  check(/^\d+( \d+)+$/.test(designed.pairing || "") && /…/.test(designed.peak || "") && /=/.test(designed.lq || ""),
    "matched lq stabilizer: pairing and quality report shown", designed);
  // The analysis shows the matched pairing the stabilizer started from.
  const matchedShown = await page.textContent("[data-testid=matched-pairing]");
  check(/^\d+( \d+)+$/.test(matchedShown) && matchedShown.split(" ").length === 6,
    "the analysis shows the matched pairing of the 6 agents", matchedShown);
  // The transient chart: the curve of the stabilizer shown, whose grid peak
  // lies under the stored report's guaranteed peak and near its attained one.
  await page.waitForFunction(() => document.querySelector("[data-testid=transient-chart]")?.dataset.stabilizer,
    null, { timeout: 15000 });
  const transient = await page.evaluate(async () => {
    const canvas = document.querySelector("[data-testid=transient-chart]");
    const token = sessionStorage.getItem("formation-token");
    const stored = await (await fetch(`/api/v1/stabilizers/${canvas.dataset.stabilizer}`,
      { headers: token ? { Authorization: `Bearer ${token}` } : {} })).json();
    return { points: canvas.dataset.points, peak: Number(canvas.dataset.peak),
      objective: stored.objective, report: stored.quality.transient_peak,
      note: document.querySelector("[data-testid=transient-note]").textContent };
  });
  check(transient.points === "201" && transient.objective === "lq" &&
    transient.peak <= transient.report.upper && transient.peak >= 0.9 * transient.report.lower &&
    /^peak /.test(transient.note),
    "transient chart: 201 points of the lq stabilizer, its peak within the report's", transient);
  await page.selectOption("#pairing", "matched");
  await page.selectOption("#objective", "margin");

  // 7c. Double integrator: γ, γ_min and D₂ shown.
  await page.selectOption("#dynamics", "double");
  await fill("gamma", 3);
  await page.click("#analyse");
  await page.waitForSelector("[data-testid=d-table] th:nth-child(3)", { timeout: 15000 });
  const facts = await page.textContent("[data-testid=stabilizer-facts]");
  check(/γ_min/.test(facts) && /double/.test(facts), "double integrator: γ_min shown", facts);
  await page.selectOption("#dynamics", "single");

  // 7c. A sweep of the same set-up over three avoidance radii: it completes, the
  // aggregate and both charts show its three runs, and every run (read from the
  // server) is the radius asked for, without a collision.
  await page.selectOption("#sweep-vary", "/avoidance/avoidance_radius");
  await fill("sweep-values", "0.3, 0.35, 0.4");
  await page.click("#sweep-start");
  await waitState(() => window.viewerState.sweep && window.viewerState.sweep.status === "completed", null, 60000);
  const swept = await page.evaluate(async () => {
    const { id, aggregate } = window.viewerState.sweep;
    const runs = await (await fetch(`/api/v1/sweeps/${id}/runs`, {
      headers: window.sessionStorage.getItem("formation-token")
        ? { Authorization: `Bearer ${window.sessionStorage.getItem("formation-token")}` } : {},
    })).json();
    return {
      id, aggregate, runs: runs.items,
      status: document.getElementById("sweep-status").textContent,
      table: document.getElementById("sweep-aggregate").textContent,
      bars: document.getElementById("sweep-histogram").dataset.runs,
      dots: document.getElementById("sweep-scatter").dataset.points,
    };
  });
  seen.sweep = { id: swept.id, status: swept.status, bars: swept.bars, dots: swept.dots };
  check(/completed/.test(swept.status) && swept.aggregate.runs === 3, "the sweep completes its three runs", swept.status);
  check(swept.bars === "3" && Number(swept.dots) === 3 - swept.aggregate.unsettled,
    "the histogram counts three runs, the scatter one dot per settled run", { bars: swept.bars, dots: swept.dots });
  check(/converged/.test(swept.table) && /minimum distance/.test(swept.table), "the aggregate is shown", swept.table);
  check(same(swept.runs.map((r) => r.parameters["/avoidance/avoidance_radius"]), [0.3, 0.35, 0.4]) &&
    swept.runs.every((r) => r.collisions === 0 && r.min_distance > r.parameters["/avoidance/avoidance_radius"]),
  "each run is its radius, and keeps its agents farther apart than it", swept.runs);
  check(consoleErrors.length === 0, "no console errors during the sweep", consoleErrors);

  // 8. A server error in the stream's start (r > R): next to the field the pointer names.
  await fill("avoid-r", 2);
  await page.click("#start");
  await waitState(() => window.viewerState.phase === "failed", null, 10000);
  const rError = await page.evaluate(() => ({
    R: document.getElementById("avoid-R-error").textContent,
    invalid: document.getElementById("avoid-R").getAttribute("aria-invalid"),
    general: document.getElementById("general-error").textContent,
    code: window.viewerState.closeCode,
    problem: window.viewerState.problems.at(-1),
  }));
  seen.rError = rError;
  check(/detection radius R must exceed the avoidance radius r/.test(rError.R) && rError.invalid === "true",
    "r > R: the message is next to R", rError);
  check(rError.code === 1008 && rError.general === "", "r > R: close 1008, nothing in the general area", rError);
  check(await page.isVisible("#avoid-R-error"), "the R message is visible");
  check(consoleErrors.length === 0, "no console errors for a refused stream", consoleErrors);

  // 9. A REST error (n = -3): the transform's "/n" is the form's n.
  await fill("avoid-r", 0.4);
  await fill("transform-n", -3);
  await page.click("#analyse");
  await page.waitForFunction(() => document.getElementById("transform-n-error").textContent !== "", null, { timeout: 10000 });
  const nError = await page.evaluate(() => ({
    n: document.getElementById("transform-n-error").textContent,
    R: document.getElementById("avoid-R-error").textContent,
    invalid: document.getElementById("transform-n").getAttribute("aria-invalid"),
  }));
  seen.nError = nError;
  check(/n >= 2/.test(nError.n) && nError.invalid === "true", "n = -3: the message is next to n", nError);
  check(nError.R === "", "the earlier R message is cleared", nError);

  // 10. A problem without a pointer (no stabilizer exists) goes to the general area:
  // with coordinate k driven by agent k, Φ = [[0, 1], [1, 0]] has none.
  await page.selectOption("#pairing", "given");
  await page.selectOption("#transform-kind", "matrix");
  await fill("transform-matrix", "0 1\n1 0");
  await page.click("#analyse");
  await page.waitForFunction(() => document.getElementById("general-error").textContent !== "", null, { timeout: 10000 });
  const general = await page.textContent("#general-error");
  check(/No stabilizer exists/.test(general), "a problem without a pointer: the general message area", general);
  // and a parse error of the pasted matrix never reaches the server
  await fill("transform-matrix", "1 2\n3 x");
  await page.click("#analyse");
  await page.waitForFunction(() => document.getElementById("transform-matrix-error").textContent !== "", null, { timeout: 5000 });
  check((await page.textContent("#transform-matrix-error")).includes("row 2"), "a bad matrix entry is named by row");

  const unexpected = consoleErrors.filter((e) => !/Failed to load resource: the server responded with a status of 422/.test(e));
  check(unexpected.length === 0, "no console errors other than the 422s asked for", consoleErrors);
  seen.consoleErrors = consoleErrors;
} catch (e) {
  failure = e;
} finally {
  await browser.close();
}
if (failure) {
  console.log(JSON.stringify({ ...seen, failure: failure.message }));
  process.exit(1);
}
console.log(JSON.stringify(seen));

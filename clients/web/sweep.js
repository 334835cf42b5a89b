// The sweep panel: runs the set-up many times (POST /api/v1/sweeps), over a
// list of avoidance or detection radii or over seeded random initial
// positions, follows its progress and draws what the runs add up to.
// window.viewerState.sweep mirrors what the panel shows.
import { ApiError, cancelSweep, startSweep, sweep, sweepRuns } from "./api.js";
import { formatReal } from "./complex.js";
import { drawHistogram, drawScatter } from "./sweep_charts.js";

const $ = (id) => document.getElementById(id);
const POLL_MS = 300;

// The sweep request for a simulation body, from the panel's inputs; throws
// an Error naming the input for one that cannot be read.
function request(simulation) {
  const vary = $("sweep-vary").value;
  const body = { simulation: structuredClone(simulation) };
  if (vary === "random") {
    const count = Number($("sweep-count").value);
    const seed = Number($("sweep-seed").value);
    if (!Number.isInteger(count) || count < 1) throw new Error("runs: a whole number of at least 1");
    if (!Number.isInteger(seed) || seed < 0) throw new Error("seed: a whole number of at least 0");
    const given = body.simulation.initial?.random?.radius;
    body.simulation.initial = { random: given === undefined ? {} : { radius: given } };
    return { ...body, count, seed };
  }
  const values = $("sweep-values").value.split(",").map((v) => v.trim()).filter((v) => v !== "").map(Number);
  if (!values.length || values.some((v) => !Number.isFinite(v))) {
    throw new Error("values: numbers separated by commas");
  }
  return { ...body, grid: { [vary]: values } };
}

function showAggregate(doc) {
  const a = doc.aggregate;
  const line = (label, value) => `<dt>${label}</dt><dd>${value}</dd>`;
  const spread = (d) => (d ? `${formatReal(d.min, 4)} … ${formatReal(d.p50, 4)} (median) … ${formatReal(d.max, 4)}` : "–");
  const fraction = a.converged_fraction === null ? "–" : `${formatReal(100 * a.converged_fraction, 3)} %`;
  $("sweep-aggregate").innerHTML = `<dl class="facts">${[
    line("runs recorded", `${a.runs} of ${doc.runs}`),
    line("converged", `${a.converged} (${fraction})`),
    line("failed", String(a.failed)),
    line("runs with collisions", `${a.runs_with_collisions} (${a.collisions} collisions)`),
    line("minimum distance", spread(a.min_distance)),
    line("settling time", `${spread(a.settling_time)}; ${a.unsettled} unsettled`),
    line("final error", spread(a.final_error)),
  ].join("")}</dl>`;
}

async function allRuns(id) {
  const runs = [];
  for (let after = -1; ;) {
    const page = await sweepRuns(id, after);
    runs.push(...page.items);
    if (!page.next) return runs;
    after = page.items.at(-1).index;
  }
}

export function setUpSweeps({ simulation, report }) {
  const state = { id: null, status: "none", progress: 0, runs: 0, aggregate: null };
  window.viewerState.sweep = state;
  const status = (text) => { $("sweep-status").textContent = text; };
  const syncInputs = () => {
    const random = $("sweep-vary").value === "random";
    $("sweep-values-label").hidden = random;
    $("sweep-count-label").hidden = !random;
    $("sweep-seed-label").hidden = !random;
  };
  $("sweep-vary").addEventListener("change", syncInputs);
  syncInputs();

  // The state changes only once the panel shows the document: a sweep is
  // "completed" in viewerState when its scatter of runs is drawn too.
  async function follow(id, r) {
    for (;;) {
      const doc = await sweep(id);
      if (state.id !== id) return; // a newer sweep took over
      const finished = doc.status !== "running";
      const runs = finished ? await allRuns(id) : null;
      if (state.id !== id) return;
      status(`Sweep ${id}: ${doc.status}, ${formatReal(100 * doc.progress, 3)} % of ${doc.runs} runs`);
      showAggregate(doc);
      drawHistogram($("sweep-histogram"), doc.aggregate.min_distance_histogram, r);
      if (finished) {
        drawScatter($("sweep-scatter"), runs, doc.request.convergence_threshold);
        $("sweep-cancel").disabled = true;
        $("sweep-start").disabled = false;
      }
      Object.assign(state, { status: doc.status, progress: doc.progress, runs: doc.runs, aggregate: doc.aggregate });
      if (finished) return;
      await new Promise((done) => setTimeout(done, POLL_MS));
    }
  }

  $("sweep-start").addEventListener("click", async () => {
    $("sweep-start").disabled = true;
    try {
      const body = await simulation();
      if (!body) return;
      const started = await startSweep(request(body));
      Object.assign(state, { id: started.id, status: "running", progress: 0, runs: started.runs });
      $("sweep-cancel").disabled = false;
      status(`Sweep ${started.id}: queued, ${started.runs} runs`);
      await follow(started.id, body.avoidance ? body.avoidance.avoidance_radius : null);
    } catch (e) {
      status(`No sweep: ${e.message}`);
      // the problem's pointers are into the sweep's simulation: the form's fields
      if (e instanceof ApiError && e.problem.errors) {
        e.problem = { ...e.problem, errors: e.problem.errors.map((x) => ({ ...x, pointer: x.pointer.replace(/^\/simulation/, "") })) };
      }
      if (e instanceof ApiError) report(e, { context: "Sweep: " });
    } finally {
      if (state.status !== "running") $("sweep-start").disabled = false;
    }
  });
  $("sweep-cancel").addEventListener("click", async () => {
    if (!state.id) return;
    try {
      await cancelSweep(state.id);
    } catch (e) {
      report(e, { context: "Sweep: " });
    }
  });
}

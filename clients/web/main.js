// The viewer: wires the form, the REST calls, the eigenvalue plot and the
// live stream together. window.viewerState mirrors what the page has drawn.
// The stream is asked for "desired": every frame carries z_d at its t and its
// segment (0 until the first retarget, then 1, 2, …), so the page draws the
// server's goal as it is and marks a retarget where the segment changes.
import { ApiError, createFormation, createStabilizer, createTransform, rebase, transientCurve } from "./api.js";
import { showStabilizer, showTransform } from "./analysis.js";
import { TimeChart } from "./charts.js";
import { drawComplexPlane } from "./complex_plot.js";
import { formatReal } from "./complex.js";
import { Scene } from "./animation.js";
import {
  FormErrors, buildTimeFunctionEditors, clearErrors, readForm, showFormErrors, showGeneralError, showProblem,
  syncVisibility,
} from "./form.js";
import { Stream, describeClose } from "./stream.js";
import { setUpSweeps } from "./sweep.js";

const $ = (id) => document.getElementById(id);

const state = {
  phase: "idle", // idle | analysing | connecting | running | paused | ended | closed | failed
  framesReceived: 0,
  framesDrawn: 0,
  lastSeq: null,
  lastT: null,
  agentsDrawn: 0,
  desiredDrawn: 0,
  errorPoints: 0,
  distancePoints: 0,
  dropped: 0,
  segment: null, // of the last frame
  segmentStarts: [], // [{segment, seq, t}]: the first frame of each segment
  goals: [], // [{seq, segment, goal}]: the goal the scene took from each frame (the last LOG)
  drawn: [], // [{seq, segment, goal}]: what each draw of the canvas showed (the last LOG)
  retargets: 0, // sent
  retargetsApplied: 0, // segments begun after the first
  closeCode: null,
  closeReason: null,
  simulationId: null,
  summary: null,
  problems: [],
  transform: null,
  stabilizer: null,
  n: null,
};
window.viewerState = state;

const cache = { transforms: new Map(), stabilizers: new Map() };
let stream = null;
const LOG = 5000; // entries kept in viewerState.goals and .drawn
let fields = new Map();
const scene = new Scene($("scene"));
const errorChart = new TimeChart($("error-chart"), { log: true, color: "#2563eb" });
const distanceChart = new TimeChart($("distance-chart"), { color: "#16a34a" });
const transientChart = new TimeChart($("transient-chart"), {
  log: true, color: "#b45309", references: [{ value: 1, label: "1", color: "#9ca3af" }],
});

function setStatus(text) {
  $("stream-status").textContent = text;
  $("stream-status").dataset.phase = state.phase;
  document.body.dataset.phase = state.phase;
}

function setPhase(phase, text) {
  state.phase = phase;
  const live = phase === "running" || phase === "paused" || phase === "connecting";
  $("start").disabled = live || phase === "analysing";
  $("analyse").disabled = live || phase === "analysing";
  $("pause").disabled = !(phase === "running" || phase === "paused");
  $("pause").textContent = phase === "paused" ? "Resume" : "Pause";
  $("pause").setAttribute("aria-pressed", phase === "paused" ? "true" : "false");
  $("retarget").disabled = !(phase === "running" || phase === "paused");
  $("stop").disabled = !live;
  if (text !== undefined) setStatus(text);
  else setStatus($("stream-status").textContent);
}

function report(err, { prefix = "", context = "" } = {}) {
  if (err instanceof FormErrors) {
    showFormErrors(err);
  } else if (err instanceof ApiError) {
    const problem = prefix ? rebase(err.problem, prefix) : err.problem;
    state.problems.push(problem);
    showProblem(problem, fields, { context });
  } else {
    showGeneralError("Error", err.message);
    console.warn(err);
  }
}

// POST /api/v1/transforms and /api/v1/stabilizers, once per distinct request.
async function analyse(form) {
  const tKey = JSON.stringify(form.transform);
  let transform = cache.transforms.get(tKey);
  if (!transform) {
    try {
      transform = await createTransform(form.transform);
    } catch (e) {
      if (e instanceof ApiError) throw Object.assign(e, { prefix: "/transform" });
      throw e;
    }
    cache.transforms.set(tKey, transform);
  }
  state.transform = transform;
  state.n = transform.n;
  showTransform($("analysis"), transform);
  const request = { transform_id: transform.id, ...form.stabilizer };
  const sKey = JSON.stringify(request);
  let stabilizer = cache.stabilizers.get(sKey);
  if (!stabilizer) {
    plotEigenvalues(transform, null);
    $("stabilizer").innerHTML = '<p class="placeholder">Searching for D…</p>';
    try {
      stabilizer = await createStabilizer(request);
    } catch (e) {
      $("stabilizer").innerHTML = '<p class="placeholder">No stabilizer.</p>';
      throw e;
    }
    cache.stabilizers.set(sKey, stabilizer);
  }
  state.stabilizer = { id: stabilizer.id, eigenvalues: stabilizer.eigenvalues, stable: stabilizer.stable };
  showStabilizer($("stabilizer"), stabilizer);
  plotEigenvalues(transform, stabilizer);
  await plotTransient(stabilizer);
  return { transform, stabilizer };
}

// ‖e^{Ft}‖₂ of the stabilizer shown: how far an initial error grows before
// it decays. A failure leaves the chart empty with the reason beside it.
async function plotTransient(stabilizer) {
  const canvas = $("transient-chart");
  const note = $("transient-note");
  canvas.dataset.stabilizer = "";
  note.textContent = "";
  transientChart.reset(1);
  try {
    const curve = await transientCurve(stabilizer.id);
    if (state.stabilizer?.id !== stabilizer.id) return; // a newer analysis took over
    transientChart.reset(curve.horizon);
    curve.times.forEach((t, k) => transientChart.add(t, curve.norms[k]));
    canvas.dataset.peak = String(curve.grid_peak.value);
    canvas.dataset.stabilizer = stabilizer.id;
    note.textContent = `peak ${formatReal(curve.grid_peak.value, 4)} at t = ${formatReal(curve.grid_peak.time, 3)}`;
  } catch (e) {
    note.textContent = `no curve: ${e.detail || e.message}`;
  }
  transientChart.draw();
}

function plotEigenvalues(transform, stabilizer) {
  const series = [{ name: "phi", label: "eigenvalue of Φ⁻¹", points: transform.eigenvalues || [], filled: false }];
  if (stabilizer) {
    series.push({ name: "dphi", label: "eigenvalue of DPΦ⁻¹", points: stabilizer.eigenvalues || [], filled: true });
  }
  drawComplexPlane($("eigen-plot"), series);
}

async function onAnalyse() {
  clearErrors();
  setPhase("analysing", "Analysing…");
  try {
    const form = readForm();
    fields = form.fields;
    await analyse(form);
    setPhase("idle", "Stabilizer found; start a stream to simulate.");
  } catch (e) {
    report(e, { prefix: e.prefix });
    setPhase("idle", "Analysis failed: see the messages in the form.");
  }
}

// The form read, analysed (transform and stabilizer stored) and its
// formation checked: the form with the simulation body to run, or null
// when something was refused (said next to the fields).
async function prepare() {
  clearErrors();
  setPhase("analysing", "Analysing…");
  try {
    const form = readForm();
    fields = form.fields;
    const { transform, stabilizer } = await analyse(form);
    try {
      await createFormation(form.formation); // its problems point into the form
    } catch (e) {
      if (e instanceof ApiError) throw Object.assign(e, { prefix: "/formation" });
      throw e;
    }
    form.simulation = {
      transform_id: transform.id,
      stabilizer_id: stabilizer.id,
      formation: form.formation,
      ...form.simulation,
    };
    return form;
  } catch (e) {
    report(e, { prefix: e.prefix });
    setPhase("idle", "Not started: see the messages in the form.");
    return null;
  }
}

async function onStart() {
  const form = await prepare();
  if (form) begin(form);
}

function begin(form) {
  const av = form.simulation.avoidance;
  scene.reset({ R: av ? av.detection_radius : null, r: av ? av.avoidance_radius : null });
  errorChart.reset(form.simulation.duration);
  distanceChart.reset(form.simulation.duration, av ? [
    { value: av.avoidance_radius, label: "r", color: "#dc2626" },
    { value: av.detection_radius, label: "R", color: "#2563eb" },
  ] : []);
  Object.assign(state, {
    framesReceived: 0, framesDrawn: 0, lastSeq: null, lastT: null, agentsDrawn: 0, desiredDrawn: 0,
    errorPoints: 0, distancePoints: 0, dropped: 0, segment: null, segmentStarts: [], goals: [], drawn: [],
    retargets: 0, retargetsApplied: 0,
    closeCode: null, closeReason: null, simulationId: null, summary: null,
  });
  $("summary").textContent = "";
  setPhase("connecting", "Connecting…");
  stream = new Stream({ simulation: form.simulation, ...form.stream, desired: true }, {
    open: () => setStatus("Starting the run…"),
    frame: onFrame,
    summary: onSummary,
    error: (problem) => {
      state.problems.push(problem);
      showProblem(problem, fields, { context: "Stream: " });
    },
    close: onClose,
  });
}

const remember = (log, entry) => {
  log.push(entry);
  if (log.length > LOG) log.splice(0, log.length - LOG);
};

function onFrame(m) {
  if (state.phase === "connecting") setPhase("running");
  state.framesReceived++;
  state.lastSeq = m.seq;
  state.lastT = m.t;
  if (m.dropped) state.dropped += m.dropped;
  const segment = m.segment ?? 0;
  if (segment !== state.segment) {
    // the first frame of a segment is the first one tracking its formation
    state.segmentStarts.push({ segment, seq: m.seq, t: m.t });
    if (state.segment !== null) {
      state.retargetsApplied++;
      errorChart.mark(m.t, String(segment));
      distanceChart.mark(m.t, String(segment));
    }
    state.segment = segment;
  }
  const goal = m.desired || [];
  remember(state.goals, { seq: m.seq, segment, goal });
  scene.update({ seq: m.seq, segment, t: m.t, z: m.z, desired: goal });
  errorChart.add(m.t, m.error);
  distanceChart.add(m.t, m.min_distance);
  state.errorPoints = errorChart.points.length;
  state.distancePoints = distanceChart.points.length;
  if (state.phase === "running") {
    setStatus(`Running: t = ${m.t.toFixed(2)} s, error ${formatReal(m.error)}, min distance ${formatReal(m.min_distance)}` +
      (segment ? `, segment ${segment} (since the retarget at t = ${state.segmentStarts.at(-1).t.toFixed(2)} s)` : "") +
      (state.dropped ? `, ${state.dropped} frames dropped` : ""));
  }
}

function onSummary(m) {
  state.simulationId = m.simulation_id;
  state.summary = m.summary;
  const s = m.summary || {};
  const rows = [
    ["simulation", m.simulation_id],
    ["stopped", s.stop],
    ["final error", formatReal(s.final_error)],
    ["settling time", s.settling_time === null || s.settling_time === undefined ? "not settled" : `${formatReal(s.settling_time)} s`],
    ["min distance", `${formatReal(s.min_distance)} at t = ${formatReal(s.min_distance_time)} s`],
    ["collisions", String(s.collisions)],
    ["avoidance events", String(s.avoidance_events)],
    ["agents off their goal", String((s.off_goal || []).length)],
  ];
  const box = $("summary");
  box.textContent = "";
  const h = document.createElement("h3");
  h.textContent = "Summary";
  const dl = document.createElement("dl");
  dl.className = "facts";
  for (const [k, v] of rows) {
    const dt = document.createElement("dt");
    dt.textContent = k;
    const dd = document.createElement("dd");
    dd.textContent = v;
    dl.append(dt, dd);
  }
  box.append(h, dl);
  for (const w of s.warnings || []) {
    const p = document.createElement("p");
    p.className = "warning";
    p.textContent = w;
    box.appendChild(p);
  }
}

function onClose(code, reason) {
  state.closeCode = code;
  state.closeReason = reason;
  stream = null;
  const text = describeClose(code, reason);
  if (code === 1000) {
    setPhase("ended", `Ended: ${text}${state.summary ? `, stop ${state.summary.stop}` : ""}.`);
  } else {
    setPhase(code === 1008 ? "failed" : "closed", `Stream closed: ${text}.`);
    if (!$("general-error").textContent && !document.querySelector(".field-error:not(:empty)")) {
      showGeneralError("Stream closed", text);
    }
  }
}

function onPause() {
  if (!stream) return;
  if (state.phase === "paused") {
    stream.resume();
    setPhase("running", "Resumed.");
  } else {
    stream.pause();
    setPhase("paused", `Paused at t = ${(state.lastT ?? 0).toFixed(2)} s.`);
  }
}

async function onRetarget() {
  if (!stream) return;
  clearErrors();
  try {
    const form = readForm();
    fields = form.fields;
    if (form.n !== state.n) {
      showGeneralError("Retarget", `the stream has ${state.n} agents; keep the transform's n`);
      return;
    }
    try {
      await createFormation(form.formation); // its problems point into the form
    } catch (e) {
      if (e instanceof ApiError) throw Object.assign(e, { prefix: "/formation" });
      throw e;
    }
    if (!stream) return;
    // the goal switches with the frames: at the first one of the next segment
    state.retargets++;
    stream.retarget(form.formation);
  } catch (e) {
    report(e, { prefix: e.prefix });
  }
}

function onSpeed() {
  if (!stream) return;
  const v = $("speed").value;
  stream.speed(v === "max" ? "max" : Number(v));
}

function loop() {
  if (scene.draw()) {
    state.framesDrawn++;
    state.agentsDrawn = scene.drawn.agents;
    state.desiredDrawn = scene.drawn.desired;
    const { seq, segment, goal } = scene.drawn;
    if (seq !== null) remember(state.drawn, { seq, segment, goal }); // not the empty scene of a reset
    $("scene").dataset.agents = String(scene.drawn.agents);
    $("scene").dataset.frames = String(state.framesDrawn);
  }
  errorChart.draw();
  distanceChart.draw();
  requestAnimationFrame(loop);
}

function init() {
  buildTimeFunctionEditors($("time-functions"));
  for (const id of ["transform-kind", "dynamics", "shape-kind", "avoidance-on", "initial-kind"]) {
    $(id).addEventListener("change", syncVisibility);
  }
  syncVisibility();
  $("analyse").addEventListener("click", onAnalyse);
  $("start").addEventListener("click", onStart);
  $("pause").addEventListener("click", onPause);
  $("retarget").addEventListener("click", onRetarget);
  $("stop").addEventListener("click", () => stream && stream.stop());
  $("speed").addEventListener("change", onSpeed);
  setUpSweeps({
    simulation: async () => {
      const form = await prepare();
      if (form) setPhase("idle", "Not streaming.");
      return form ? form.simulation : null;
    },
    report,
  });
  $("setup").addEventListener("submit", (e) => e.preventDefault());
  setPhase("idle", "Not streaming.");
  document.body.dataset.ready = "true";
  requestAnimationFrame(loop);
}

init();

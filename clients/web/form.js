// The set-up form: builds the API requests from the inputs, remembers which
// input each JSON Pointer of a request names, and shows errors next to them.
import { parseComplex, splitEntries } from "./complex.js";

const $ = (id) => document.getElementById(id);

// Errors found before anything is sent.
export class FormErrors extends Error {
  constructor(list) {
    super(list.map((e) => e.message).join("; "));
    this.list = list; // [{id, message}]
  }
}

// The time functions of a formation, each with its own little editor.
export const TIME_FUNCTIONS = [
  { key: "scale", label: "Scale s(t)", pointer: "/formation/scale" },
  { key: "rotation", label: "Rotation θ(t) (rad)", pointer: "/formation/rotation" },
  { key: "cx", label: "Centroid x(t)", pointer: "/formation/centroid/x" },
  { key: "cy", label: "Centroid y(t)", pointer: "/formation/centroid/y" },
];
const PARAMETERS = {
  default: [],
  constant: ["value"],
  linear: ["offset", "rate"],
  sine: ["offset", "amplitude", "omega", "phase"],
  sum: ["offset", "rate", "amplitude", "omega", "phase"],
};
const KIND_LABELS = {
  default: "the shape's default",
  constant: "constant",
  linear: "linear: offset + rate·t",
  sine: "sine: offset + amplitude·sin(ωt + φ)",
  sum: "sum: offset + rate·t + amplitude·sin(ωt + φ)",
};
const PARAMETER_LABELS = { value: "value", offset: "offset", rate: "rate", amplitude: "amplitude", omega: "ω", phase: "φ" };

export function buildTimeFunctionEditors(container) {
  for (const f of TIME_FUNCTIONS) {
    const group = document.createElement("div");
    group.className = "timefn";
    group.dataset.testid = `tf-${f.key}`;
    const options = Object.keys(PARAMETERS)
      .map((k) => `<option value="${k}">${KIND_LABELS[k]}</option>`).join("");
    const inputs = PARAMETERS.sum.concat(["value"]).map((p) => `
      <div class="field small" data-param="${p}" hidden>
        <label for="tf-${f.key}-${p}">${PARAMETER_LABELS[p]}</label>
        <input id="tf-${f.key}-${p}" type="number" step="any" value="${p === "value" ? 1 : 0}"
               data-testid="tf-${f.key}-${p}" aria-describedby="tf-${f.key}-${p}-error">
        <p class="field-error" id="tf-${f.key}-${p}-error" role="alert"></p>
      </div>`).join("");
    group.innerHTML = `
      <div class="field">
        <label for="tf-${f.key}-kind">${f.label}</label>
        <select id="tf-${f.key}-kind" data-testid="tf-${f.key}-kind">${options}</select>
        <p class="field-error" id="tf-${f.key}-kind-error" role="alert"></p>
      </div>
      <div class="params">${inputs}</div>`;
    container.appendChild(group);
    const kind = group.querySelector("select");
    const sync = () => {
      for (const el of group.querySelectorAll("[data-param]")) {
        el.hidden = !PARAMETERS[kind.value].includes(el.dataset.param);
      }
    };
    kind.addEventListener("change", sync);
    sync();
  }
}

// Shows the inputs that apply to the current choices (data-when-* attributes).
export function syncVisibility() {
  const choices = {
    transform: $("transform-kind").value,
    dynamics: $("dynamics").value,
    shape: $("shape-kind").value,
    avoidance: $("avoidance-on").checked ? "on" : "off",
    initial: $("initial-kind").value,
  };
  for (const [what, value] of Object.entries(choices)) {
    for (const el of document.querySelectorAll(`[data-when-${what}]`)) {
      el.hidden = !el.getAttribute(`data-when-${what}`).split(" ").includes(value);
    }
  }
}

// Reads the form. Returns the requests and `fields`: JSON Pointer → input id,
// pointers into the simulation body (POST /api/v1/simulations) and the
// stabilizer request, so that any problem the server answers finds its input.
export function readForm() {
  const errors = [];
  const fields = new Map();
  const note = (pointer, id) => fields.set(pointer, id);
  const fail = (id, message) => { errors.push({ id, message }); return undefined; };
  const number = (id, { pointer, required = false, integer = false } = {}) => {
    if (pointer) note(pointer, id);
    const text = $(id).value.trim();
    if (text === "") return required ? fail(id, "required") : undefined;
    const x = Number(text);
    if (!Number.isFinite(x)) return fail(id, `"${text}" is not a number`);
    if (integer && !Number.isInteger(x)) return fail(id, `${x} is not an integer`);
    return x;
  };

  // transform
  const kind = $("transform-kind").value;
  note("/transform", "transform-kind");
  note("/transform_id", "transform-kind");
  note("/transform/kind", "transform-kind");
  const transform = { kind };
  let n;
  if (kind === "jacobi") {
    n = number("transform-n", { pointer: "/transform/n", required: true, integer: true });
    transform.n = n;
    note("/transform/masses", "transform-masses");
    const masses = $("transform-masses").value.trim();
    if (masses !== "") {
      const list = masses.split(/[\s,;]+/).filter((m) => m !== "").map(Number);
      if (list.some((m) => !Number.isFinite(m))) fail("transform-masses", "masses are numbers separated by commas");
      else transform.masses = list;
    }
  } else if (kind === "paper_hexagon") {
    n = 6;
  } else {
    note("/transform/matrix", "transform-matrix");
    const rows = $("transform-matrix").value.split(/\n|;/).map((r) => r.trim()).filter((r) => r !== "");
    try {
      transform.matrix = rows.map((row, i) => splitEntries(row).map((e) => {
        try {
          return parseComplex(e);
        } catch (err) {
          throw new Error(`row ${i + 1}: ${err.message}`);
        }
      }));
      n = transform.matrix.length;
      if (n === 0) fail("transform-matrix", "paste the rows of a square matrix");
    } catch (err) {
      fail("transform-matrix", err.message);
    }
  }

  // stabilizer
  const dynamics = $("dynamics").value;
  note("/dynamics", "dynamics");
  note("/stabilizer_id", "dynamics");
  const stabilizer = { dynamics };
  const objective = $("objective").value;
  note("/objective", "objective");
  if (objective !== "margin") stabilizer.objective = objective;
  else stabilizer.polish = $("polish").checked;
  note("/polish", "polish");
  const pairing = $("pairing").value;
  note("/pairing", "pairing");
  stabilizer.pairing = pairing;
  if (dynamics === "double") {
    const gamma = number("gamma", { pointer: "/gamma" });
    if (gamma !== undefined) stabilizer.gamma = gamma;
  }
  const field = $("field").value;
  note("/field", "field");
  if (field) stabilizer.field = field;
  const rate = number("rate", { pointer: "/rate" });
  if (rate !== undefined) stabilizer.rate = rate;

  // formation
  const formation = readFormation(n, { number, note, fail });

  // the run
  const simulation = { dynamics };
  if ($("avoidance-on").checked) {
    note("/avoidance", "avoid-R");
    simulation.avoidance = {
      detection_radius: number("avoid-R", { pointer: "/avoidance/detection_radius", required: true }),
      avoidance_radius: number("avoid-r", { pointer: "/avoidance/avoidance_radius", required: true }),
    };
  }
  note("/initial", "initial-kind");
  if ($("initial-kind").value === "random") {
    simulation.initial = {
      random: {
        seed: number("initial-seed", { pointer: "/initial/random/seed", required: true, integer: true }),
        radius: number("initial-radius", { pointer: "/initial/random/radius", required: true }),
      },
    };
  } else {
    const spacing = number("initial-spacing", { pointer: "/initial/positions", required: true });
    if (n > 0 && spacing !== undefined) {
      simulation.initial = {
        positions: Array.from({ length: n }, (_, i) => [spacing * (i - (n - 1) / 2), -4]),
      };
    }
  }
  simulation.duration = number("duration", { pointer: "/duration", required: true });
  simulation.sample_interval = number("sample-interval", { pointer: "/sample_interval", required: true });

  const speedText = $("speed").value;
  note("/speed", "speed");
  const stream = { speed: speedText === "max" ? "max" : Number(speedText) };
  const fps = number("fps", { pointer: "/fps" });
  if (fps !== undefined) stream.fps = fps;

  if (errors.length) throw new FormErrors(errors);
  return { n, transform, stabilizer, formation, simulation, stream, fields };
}

function readFormation(n, { number, note, fail }) {
  const shape = $("shape-kind").value;
  const spec = {};
  note("/formation", "shape-kind");
  note("/formation/shape", "shape-kind");
  note("/formation/shape/kind", "shape-kind");
  if (shape === "points") {
    note("/formation/points", "shape-points");
    const lines = $("shape-points").value.split("\n").map((l) => l.trim()).filter((l) => l !== "");
    try {
      spec.points = lines.map((line, i) => {
        const parts = line.replace(/^\[|\]$/g, "").split(/[\s,]+/).filter((p) => p !== "");
        if (parts.length === 2 && parts.every((p) => Number.isFinite(Number(p)))) return parts.map(Number);
        try {
          return parseComplex(line);
        } catch (err) {
          throw new Error(`line ${i + 1}: ${err.message}`);
        }
      });
    } catch (err) {
      fail("shape-points", err.message);
    }
  } else {
    const side = number("shape-side", { pointer: "/formation/shape/side" });
    spec.shape = { kind: shape };
    if (shape === "regular_polygon") {
      spec.shape.n = n;
      note("/formation/shape/n", "shape-kind");
    }
    if (side !== undefined) spec.shape.side = side;
  }
  for (const f of TIME_FUNCTIONS) {
    const value = readTimeFunction(f, { number, note });
    if (value === undefined) continue;
    if (f.key === "cx" || f.key === "cy") {
      spec.centroid = spec.centroid || {};
      spec.centroid[f.key === "cx" ? "x" : "y"] = value;
    } else {
      spec[f.key] = value;
    }
  }
  return spec;
}

function readTimeFunction(f, { number, note }) {
  const kind = $(`tf-${f.key}-kind`).value;
  note(f.pointer, `tf-${f.key}-kind`);
  note(`${f.pointer}/kind`, `tf-${f.key}-kind`);
  const p = (name, pointer) => number(`tf-${f.key}-${name}`, { pointer: `${f.pointer}${pointer}` }) ?? 0;
  switch (kind) {
    case "default": return undefined;
    case "constant": return { kind, value: p("value", "/value") };
    case "linear": return { kind, offset: p("offset", "/offset"), rate: p("rate", "/rate") };
    case "sine":
      return { kind, offset: p("offset", "/offset"), amplitude: p("amplitude", "/amplitude"),
        omega: p("omega", "/omega"), phase: p("phase", "/phase") };
    case "sum":
      note(`${f.pointer}/terms`, `tf-${f.key}-kind`);
      return { kind, terms: [
        { kind: "linear", offset: p("offset", "/terms/0/offset"), rate: p("rate", "/terms/0/rate") },
        { kind: "sine", offset: 0, amplitude: p("amplitude", "/terms/1/amplitude"),
          omega: p("omega", "/terms/1/omega"), phase: p("phase", "/terms/1/phase") },
      ] };
    default: return undefined;
  }
}

// Field errors: clears them all, then shows each next to its input.
export function clearErrors() {
  for (const el of document.querySelectorAll(".field-error")) el.textContent = "";
  for (const el of document.querySelectorAll("[aria-invalid]")) el.removeAttribute("aria-invalid");
  const general = $("general-error");
  general.textContent = "";
  general.hidden = true;
}

export function showFieldError(id, message) {
  const input = $(id);
  const slot = $(`${id}-error`);
  if (!input || !slot) return false;
  slot.textContent = slot.textContent ? `${slot.textContent}; ${message}` : message;
  input.setAttribute("aria-invalid", "true");
  // an error in a hidden input (e.g. a collapsed option) still shows
  let hidden = input.closest("[hidden]");
  while (hidden) {
    hidden.hidden = false;
    hidden = hidden.parentElement && hidden.parentElement.closest("[hidden]");
  }
  return true;
}

export function showGeneralError(title, detail) {
  const general = $("general-error");
  general.hidden = false;
  const line = document.createElement("p");
  line.innerHTML = "<strong></strong> <span></span>";
  line.querySelector("strong").textContent = title;
  line.querySelector("span").textContent = detail || "";
  general.appendChild(line);
}

// Problems whose type names a field though they carry no pointer.
const TYPE_FIELDS = { "gamma-too-small": "gamma" };

// Puts a problem's errors next to the inputs their pointers name (the longest
// known prefix of each pointer); what names no input goes to the general area.
export function showProblem(problem, fields, { context = "" } = {}) {
  let placed = 0;
  for (const e of problem.errors || []) {
    const id = inputFor(e.pointer || "", fields);
    if (id && showFieldError(id, e.detail || problem.detail)) placed++;
    else showGeneralError(problem.title || "Error", `${e.pointer ? `${e.pointer}: ` : ""}${e.detail}`);
  }
  if (!(problem.errors || []).length) {
    const slug = (problem.type || "").split(":").pop();
    const id = TYPE_FIELDS[slug];
    if (id && document.getElementById(id) && !document.getElementById(id).closest("[hidden]")
        && showFieldError(id, problem.detail)) placed++;
    else showGeneralError(`${context}${problem.title || "Error"}${problem.status ? ` (${problem.status})` : ""}`,
      problem.detail);
  }
  return placed;
}

export function inputFor(pointer, fields) {
  let p = pointer;
  for (;;) {
    if (fields.has(p)) return fields.get(p);
    const cut = p.lastIndexOf("/");
    if (cut <= 0) return undefined;
    p = p.slice(0, cut);
  }
}

export function showFormErrors(err) {
  for (const e of err.list) showFieldError(e.id, e.message);
}

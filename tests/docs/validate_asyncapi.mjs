// api/asyncapi.json, the description of the WebSocket streams, parsed and
// validated by @asyncapi/parser (its AsyncAPI 3 rules and the specification's
// JSON Schema), then held to what the server is:
//
// * no diagnostic of severity error or warning (information and hints, such
//   as "a newer AsyncAPI version exists", are printed only);
// * the channel addresses are exactly the server's stream routes, and each
//   {name} in one is a parameter of its channel (the parser checks this only
//   when the channel has parameters at all);
// * every message of a channel is sent or received by an operation on it;
// * info.title is formation-server, and info.version and info.license are
//   those of api/openapi.json (when its path is given).
//
//   node validate_asyncapi.mjs ASYNCAPI.json [OPENAPI.json]
//   node validate_asyncapi.mjs --self-test ASYNCAPI.json
//
// --self-test breaks copies of the document in memory, one way each, and
// expects every copy to be refused and the document itself to pass.
// Run through tests/integration/npm_tools.py, which runs it beside the
// node_modules that hold @asyncapi/parser (tests/CMakeLists.txt).
import { Parser, DiagnosticSeverity } from "@asyncapi/parser";
import { readFileSync } from "node:fs";

// The WebSocket upgrade routes of the server (docs/streaming.md).
const ROUTES = ["/api/v1/stream", "/api/v1/simulations/{id}/stream", "/foxglove"];
const FAILING = new Set([DiagnosticSeverity.Error, DiagnosticSeverity.Warning]);

const parser = new Parser();

function where(d) {
  const path = d.path.length ? d.path.join("/") : "(document)";
  const line = d.range ? `:${d.range.start.line + 1}` : "";
  return `${path}${line}`;
}

// The problems of one document (text) as lines; none when it passes.
// Diagnostics that do not fail it are printed, unless quiet.
async function problems(text, source, openapi, quiet = false) {
  const found = [];
  const { document, diagnostics } = await parser.parse(text, { source });
  for (const d of diagnostics) {
    const line = `${DiagnosticSeverity[d.severity].toLowerCase()} ${d.code} at ${where(d)}: ${d.message}`;
    if (FAILING.has(d.severity)) {
      found.push(line);
    } else if (!quiet) {
      console.log(`  (${line})`);
    }
  }
  if (!document) {
    if (found.length === 0) found.push("the parser returned no document");
    return found;
  }
  const json = document.json();
  const channels = Object.entries(json.channels ?? {});
  const addresses = channels.map(([, c]) => c.address).sort();
  if (JSON.stringify(addresses) !== JSON.stringify([...ROUTES].sort())) {
    found.push(`channel addresses ${JSON.stringify(addresses)} are not the server's stream routes ` +
               `${JSON.stringify(ROUTES)}`);
  }
  for (const [id, c] of channels) {
    const variables = [...(c.address ?? "").matchAll(/{([^}]+)}/g)].map((v) => v[1]).sort();
    const parameters = Object.keys(c.parameters ?? {}).sort();
    if (JSON.stringify(variables) !== JSON.stringify(parameters)) {
      found.push(`channel ${id}: the address has ${JSON.stringify(variables)}, the parameters are ` +
                 `${JSON.stringify(parameters)}`);
    }
  }
  const used = new Set();  // "channel id/message id" of every operation's messages
  for (const op of document.operations()) {
    for (const c of op.channels()) for (const m of op.messages()) used.add(`${c.id()}/${m.id()}`);
  }
  for (const c of document.channels()) {
    for (const m of c.messages()) {
      if (!used.has(`${c.id()}/${m.id()}`)) {
        found.push(`message ${m.id()} of channel ${c.id()} is in no operation on that channel`);
      }
    }
  }
  if (json.info?.title !== "formation-server") {
    found.push(`info.title is ${JSON.stringify(json.info?.title)}, not "formation-server"`);
  }
  if (openapi) {
    if (json.info?.version !== openapi.info?.version) {
      found.push(`info.version ${JSON.stringify(json.info?.version)} differs from api/openapi.json's ` +
                 `${JSON.stringify(openapi.info?.version)}`);
    }
    // AsyncAPI's license has a name and a url (no SPDX identifier).
    const license = (l) => (l ? JSON.stringify({ name: l.name, url: l.url }) : "none");
    if (license(json.info?.license) !== license(openapi.info?.license)) {
      found.push(`info.license ${license(json.info?.license)} differs from api/openapi.json's ` +
                 `${license(openapi.info?.license)}`);
    }
  }
  return found;
}

// Each a copy of the document broken one way, by a function of the parsed JSON.
const BROKEN = {
  "info.version missing": (d) => { delete d.info.version; },
  "a channel without its address's parameter": (d) => {
    for (const c of Object.values(d.channels)) delete c.parameters;
  },
  "a parameter the address does not name": (d) => {
    const c = Object.values(d.channels).find((x) => x.parameters);
    c.parameters = { simulation: Object.values(c.parameters)[0] };
  },
  "a query in a channel address": (d) => { Object.values(d.channels)[0].address += "?speed=2"; },
  "an operation's message not on its channel": (d) => {
    const op = Object.values(d.operations)[0];
    op.messages = [{ $ref: `${op.channel.$ref}/messages/noSuchMessage` }];
  },
  "an operation with an unknown action": (d) => { Object.values(d.operations)[0].action = "publish"; },
  "a server without its protocol": (d) => { for (const s of Object.values(d.servers)) delete s.protocol; },
  "a replay address that is not the route": (d) => {
    const c = Object.values(d.channels).find((x) => x.address.includes("{id}"));
    c.address = c.address.replace("{id}", "{simulation}");
    c.parameters = { simulation: c.parameters.id };
  },
  "a message no operation sends or receives": (d) => {
    const c = Object.values(d.channels)[0];
    c.messages.unused = Object.values(c.messages)[0];
  },
  "info.version not the OpenAPI document's": (d) => { d.info.version = "0.0.0-not-it"; },
};

async function selfTest(path) {
  const text = readFileSync(path, "utf8");
  const openapi = { info: JSON.parse(text).info };  // this document's own: it agrees with itself
  let failures = 0;
  const itself = await problems(text, path, openapi, true);
  if (itself.length) {
    failures++;
    console.log(`the document itself is refused:\n  ${itself.join("\n  ")}`);
  }
  for (const [name, breakIt] of Object.entries(BROKEN)) {
    const copy = JSON.parse(text);
    breakIt(copy);
    const found = await problems(JSON.stringify(copy), path, openapi, true);
    if (found.length === 0) {
      failures++;
      console.log(`NOT refused: ${name}`);
    } else {
      console.log(`refused as expected: ${name}\n    ${found[0]}`);
    }
  }
  console.log(failures ? `self-test failed: ${failures}` : "self-test: every broken copy was refused");
  return failures ? 1 : 0;
}

async function main(args) {
  if (args[0] === "--self-test" && args.length === 2) return selfTest(args[1]);
  if (args.length < 1 || args.length > 2 || args[0].startsWith("--")) {
    console.error("usage: validate_asyncapi.mjs ASYNCAPI.json [OPENAPI.json] | --self-test ASYNCAPI.json");
    return 2;
  }
  const [path, openapiPath] = args;
  const openapi = openapiPath ? JSON.parse(readFileSync(openapiPath, "utf8")) : null;
  const found = await problems(readFileSync(path, "utf8"), path, openapi);
  for (const line of found) console.log(line);
  const n = found.length;
  console.log(n ? `${path}: ${n} problem${n === 1 ? "" : "s"}` : `${path}: valid, nothing to report`);
  return found.length ? 1 : 0;
}

process.exitCode = await main(process.argv.slice(2));

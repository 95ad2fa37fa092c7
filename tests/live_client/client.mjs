// A Foxglove client of the DPS live view, built only on Foxglove's own libraries from the npm
// registry (@foxglove/ws-protocol, @foxglove/rosmsg, @foxglove/rosmsg2-serialization).
//
//   node client.mjs check URL OUT.json [KAPPA SETPOINT_X SETPOINT_Y SETPOINT_PSI_DEG]
//   node client.mjs count URL OUT.json SECONDS      (SIGTERM ends it earlier)
//
// check: the steps of tests/test_live.py, each bounded by STEP_TIMEOUT_MS: a client offering
// only foxglove.websocket.v1 is refused; with foxglove.sdk.v1 it lists the channels,
// subscribes /state, /controller/status, /reference and /scene/transforms and decodes them with
// the advertised ros2msg schemas; reads /rafc_node.kappa, sets KAPPA and then -1 (refused:
// an error status), watching delta_rc / s, and wn = [0.2, 0, 0.1] (refused); advertises /setpoint (cdr, geometry_msgs/msg/
// PoseStamped, written with the schema the server advertised for /path) and publishes one,
// then watches /reference until its target is the setpoint. Everything it saw goes to OUT.json.
// count: subscribes every channel as it appears for SECONDS and writes, per topic, the
// messages received and their first and last log times.
import { writeFileSync } from "node:fs";

import { parse } from "@foxglove/rosmsg";
import { MessageReader, MessageWriter } from "@foxglove/rosmsg2-serialization";
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const STEP_TIMEOUT_MS = Number(process.env.DPS_LIVE_STEP_TIMEOUT_MS ?? 180000);
const [mode, url, outPath, ...rest] = process.argv.slice(2);
const report = { mode, url, steps: [] };

function save() {
  writeFileSync(outPath, JSON.stringify(report, (k, v) => (typeof v === "bigint" ? Number(v) : v)));
}

function fail(text) {
  report.error = text;
  save();
  console.error(`client: ${text}`);
  process.exit(1);
}

function until(what, predicate) {
  // resolve once predicate() is true (polled), reject after STEP_TIMEOUT_MS
  return new Promise((resolve, reject) => {
    const t0 = Date.now();
    const poll = () => {
      const value = predicate();
      if (value) {
        resolve(value);
      } else if (Date.now() - t0 > STEP_TIMEOUT_MS) {
        reject(new Error(`timed out waiting for ${what}`));
      } else {
        setTimeout(poll, 20);
      }
    };
    poll();
  });
}

function connect(protocols) {
  const ws = new WebSocket(url, protocols);
  const client = new FoxgloveClient({ ws });
  const state = { client, ws, channels: new Map(), byTopic: new Map(), readers: new Map(),
    subs: new Map(), messages: new Map(), statuses: [], params: [], info: null, error: null,
    closed: false };
  client.on("serverInfo", (info) => { state.info = info; });
  client.on("error", (e) => { state.error = String(e); });
  client.on("close", () => { state.closed = true; });
  client.on("status", (s) => state.statuses.push(s));
  client.on("parameterValues", (p) => state.params.push(p));
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      state.channels.set(ch.id, ch);
      state.byTopic.set(ch.topic, ch);
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const topic = state.subs.get(subscriptionId);
    const reader = state.readers.get(topic);
    const list = state.messages.get(topic);
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    const msg = reader ? reader.readMessage(bytes) : null;
    if (msg && typeof msg.step === "bigint") {
      msg.step = Number(msg.step);   // uint64 steps of a run fit a double exactly
    }
    list.push(msg ? { timestamp, msg } : { timestamp });
  });
  return state;
}

function subscribe(state, topic, decode = true) {
  const ch = state.byTopic.get(topic);
  if (decode) {
    state.readers.set(topic, new MessageReader(parse(ch.schema, { ros2: true })));
  }
  state.messages.set(topic, []);
  state.subs.set(state.client.subscribe(ch.id), topic);
}

function ratio(status) {
  // delta_rc / s per DOF (k_RC), where s is not zero
  return Array.from(status.delta_rc).map((d, i) => (status.s[i] !== 0 ? d / status.s[i] : null));
}

async function refusedOldProtocol() {
  const old = connect(["foxglove.websocket.v1"]);
  await until("the old protocol's answer", () => old.error || old.closed || old.info);
  report.old_protocol = { error: old.error, accepted: old.info !== null };
  old.ws.terminate();
}

async function check() {
  const [kappa, sx, sy, spsiDeg] = rest.map(Number);
  await refusedOldProtocol();
  const c = connect(["foxglove.sdk.v1"]);
  await until("serverInfo", () => c.info);
  report.server = { name: c.info.name, capabilities: c.info.capabilities,
    encodings: c.info.supportedEncodings, protocol: c.ws.protocol };
  const wanted = ["/state", "/controller/status", "/reference", "/scene/transforms", "/path"];
  await until(`channels ${wanted}`, () => wanted.every((t) => c.byTopic.has(t)));
  for (const t of ["/state", "/controller/status", "/reference", "/scene/transforms"]) {
    subscribe(c, t);
  }
  const states = c.messages.get("/state");
  await until("20 states", () => states.length >= 20);
  report.steps.push("decoded");

  // parameters: read kappa, set it, see delta_rc / s follow; then a refused value
  c.client.getParameters(["/rafc_node.kappa"], "get-kappa");
  const got = await until("kappa", () => c.params.find((p) => p.id === "get-kappa"));
  report.kappa_read = got.parameters;
  const status = c.messages.get("/controller/status");
  await until("a status with s != 0", () => status.length && ratio(status.at(-1).msg)[0]);
  report.status_before = { step: status.at(-1).msg.step, ratio: ratio(status.at(-1).msg) };
  c.client.setParameters([{ name: "/rafc_node.kappa", value: kappa }], "set-kappa");
  report.kappa_set = (await until("the set's answer",
    () => c.params.find((p) => p.id === "set-kappa"))).parameters;
  const before = report.status_before.ratio[0];
  const changed = await until("delta_rc / s to change", () => status.find(
    (m) => m.msg.step > report.status_before.step && ratio(m.msg)[0] !== null
      && Math.abs(ratio(m.msg)[0] - before) > 1e-9 * Math.abs(before)));
  report.status_after = { step: changed.msg.step, ratio: ratio(changed.msg) };
  c.client.setParameters([{ name: "/rafc_node.kappa", value: -1 }], "set-bad");
  report.kappa_bad = (await until("the refused set's answer",
    () => c.params.find((p) => p.id === "set-bad"))).parameters;
  c.client.setParameters([{ name: "/rafc_node.wn", value: [0.2, 0.0, 0.1] }], "set-bad-wn");
  report.wn_bad = (await until("the refused vector's answer",
    () => c.params.find((p) => p.id === "set-bad-wn"))).parameters;
  await until("two error statuses", () => c.statuses.filter((s) => s.level === 2).length >= 2);
  report.statuses = c.statuses;
  report.steps.push("parameters");

  // the operator setpoint, written with the PoseStamped definition inside /path's schema
  const defs = parse(c.byTopic.get("/path").schema, { ros2: true });
  const pose = defs.find((d) => d.name === "geometry_msgs/msg/PoseStamped"
    || d.name === "geometry_msgs/PoseStamped");
  const writer = new MessageWriter([pose, ...defs.filter((d) => d !== pose)]);
  const id = c.client.advertise({ topic: "/setpoint", encoding: "cdr",
    schemaName: "geometry_msgs/msg/PoseStamped" });
  const half = (spsiDeg * Math.PI) / 360;
  const refs = c.messages.get("/reference");
  const sentAfter = refs.length ? refs.at(-1).msg.step : 0;
  const setpoint = { header: { stamp: { sec: 0, nanosec: 0 }, frame_id: "odom_ned" },
    pose: { position: { x: sx, y: sy, z: 0 },
      orientation: { x: 0, y: 0, z: Math.sin(half), w: Math.cos(half) } } };
  await new Promise((r) => setTimeout(r, 500));   // the server has created the publisher
  c.client.sendMessage(id, writer.writeMessage(setpoint));
  const reached = await until("the reference to take the setpoint", () => refs.find(
    (m) => m.msg.step > sentAfter && m.msg.eta_target[0] === sx && m.msg.eta_target[1] === sy));
  const first = reached.msg.step;
  await until("50 more references", () => refs.length && refs.at(-1).msg.step >= first + 50);
  const at = (k) => refs.find((m) => m.msg.step === k);
  report.setpoint = { sent_after_step: sentAfter, first_step: first,
    target: Array.from(reached.msg.eta_target), eta_d_first: Array.from(at(first).msg.eta_d),
    eta_d_later: Array.from(at(first + 50).msg.eta_d) };
  // a setpoint in a frame the waypoint node refuses, then one in the ENU view frame `odom`
  // (what the 3D panel's pose tool sends): east 10 m, north 60 m, facing east
  for (const frame of ["map", "odom"]) {
    const msg = { header: { stamp: { sec: 0, nanosec: 0 }, frame_id: frame },
      pose: { position: { x: 10, y: 60, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } } };
    c.client.sendMessage(id, writer.writeMessage(msg));
  }
  const enu = await until("the reference to take the ENU setpoint", () => refs.find(
    (m) => m.msg.step > first && m.msg.eta_target[0] === 60 && m.msg.eta_target[1] === 10));
  report.setpoint_enu = { first_step: enu.msg.step, target: Array.from(enu.msg.eta_target) };
  report.steps.push("setpoint");

  report.channels = [...c.channels.values()].map((ch) => ({ topic: ch.topic,
    encoding: ch.encoding, schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding,
    schema: ch.schema }));
  report.states = states.map(({ timestamp, msg }) => ({ timestamp, step: msg.step,
    stamp: msg.header.stamp, eta: Array.from(msg.eta), nu: Array.from(msg.nu),
    tau: Array.from(msg.tau) }));
  report.transforms = c.messages.get("/scene/transforms").slice(0, 200).map(({ msg }) =>
    msg.transforms.map((t) => ({ stamp: t.timestamp, parent: t.parent_frame_id,
      child: t.child_frame_id, x: t.translation.x, y: t.translation.y,
      q: [t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w] })));
  save();
  c.ws.close();
}

async function count() {
  const seconds = Number(rest[0]);
  const c = connect(["foxglove.sdk.v1"]);
  await until("serverInfo", () => c.info);
  const subscribed = new Set();
  let stop = false;
  process.on("SIGTERM", () => { stop = true; });
  const t0 = Date.now();
  while (!stop && Date.now() - t0 < seconds * 1000) {
    for (const ch of c.channels.values()) {
      if (!subscribed.has(ch.topic)) {
        subscribed.add(ch.topic);
        subscribe(c, ch.topic, false);
        console.log(`count: subscribed ${ch.topic}`);
      }
    }
    await new Promise((r) => setTimeout(r, 20));
  }
  // per topic: messages, first and last log time (ns; the suite stamps step k with k dt)
  report.counts = Object.fromEntries([...c.messages].map(([t, l]) => [t, { n: l.length,
    first_ns: l.length ? l[0].timestamp : null, last_ns: l.length ? l.at(-1).timestamp : null }]));
  save();
  c.ws.close();
}

(mode === "check" ? check() : mode === "count" ? count() : Promise.reject(
  new Error(`unknown mode ${mode}`))).catch((e) => fail(e.message));

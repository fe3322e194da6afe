// sextant view: a Foxglove WebSocket protocol client (foxglove.websocket.v1, JSON encoding) of
// the server that serves this page, drawing with three.js (Debian's libjs-three, r111).
"use strict";

const SUBPROTOCOL = "foxglove.websocket.v1";
const MAX_TRAJECTORY = 20000;  // points per camera's line; older ones scroll out
const FRUSTUM_SCALE = 0.12;    // a camera's drawn size, of the map's radius

// What tests and curious users can read (window.sextantView in the console).
const view = {
  connected: false,
  posesReceived: 0,
  statusesReceived: 0,
  mapPoints: 0,
  cameras: [],
  lastPose: null,
  webgl: false,
};
window.sextantView = view;

const $ = (id) => document.getElementById(id);

// ---- The 3D scene ----------------------------------------------------------------------------

const scene3d = (() => {
  const container = $("scene");
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true });
  } catch (error) {
    $("scene-message").textContent = `No WebGL here (${error.message}): the 3D view is off.`;
    return null;
  }
  view.webgl = true;
  renderer.setPixelRatio(window.devicePixelRatio);
  renderer.setClearColor(0x111418);
  container.appendChild(renderer.domElement);

  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(60, 1, 0.01, 1000);
  camera.position.set(2, -2, -2);
  scene.add(new THREE.AxesHelper(0.3));
  // OrbitControls takes the camera's "up" when it is made: made again when that changes.
  function makeControls() {
    const controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.enableDamping = true;
    return controls;
  }

  function resize() {
    const width = container.clientWidth, height = container.clientHeight;
    renderer.setSize(width, height);
    camera.aspect = width / Math.max(1, height);
    camera.updateProjectionMatrix();
  }
  window.addEventListener("resize", resize);
  resize();

  const state = { scene, camera, controls: makeControls(), makeControls };
  function animate() {
    requestAnimationFrame(animate);
    state.controls.update();
    renderer.render(scene, camera);
  }
  animate();
  return state;
})();

let mapObject = null;
let mapBounds = null;  // THREE.Sphere of the map
let framed = false;

function showMapPoints(xyz) {
  view.mapPoints = xyz.length / 3;
  $("map-points").textContent = String(view.mapPoints);
  if (!scene3d) return;
  if (mapObject) {
    scene3d.scene.remove(mapObject);
    mapObject.geometry.dispose();
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(xyz, 3));
  geometry.computeBoundingSphere();
  mapBounds = geometry.boundingSphere;
  const material = new THREE.PointsMaterial({ color: 0x9fb4c8, size: 3, sizeAttenuation: false });
  mapObject = new THREE.Points(geometry, material);
  scene3d.scene.add(mapObject);
  frameView();
}

// Looks at the map from behind and above the camera (its "up" is -y in the OpenCV camera
// frame), once, when both are known; the map alone is seen from a fixed side.
function frameView(pose) {
  if (!scene3d || framed || !mapBounds) return;
  const { camera } = scene3d;
  const centre = mapBounds.center.clone();
  const radius = Math.max(mapBounds.radius, 0.1);
  if (pose) {
    const q = quaternion(pose.pose.orientation);
    const up = new THREE.Vector3(0, -1, 0).applyQuaternion(q);
    const forward = new THREE.Vector3(0, 0, 1).applyQuaternion(q);
    camera.up.copy(up);
    scene3d.controls.dispose();
    scene3d.controls = scene3d.makeControls();
    camera.position.copy(position(pose.pose.position))
      .addScaledVector(forward, -radius * 1.2)
      .addScaledVector(up, radius * 0.8);
    framed = true;
  } else {
    camera.position.copy(centre).add(new THREE.Vector3(1, -1, -1.5).multiplyScalar(radius));
  }
  scene3d.controls.target.copy(centre);
  camera.near = radius / 100;
  camera.far = radius * 100;
  camera.updateProjectionMatrix();
  scene3d.controls.update();
  for (const c of cameraStates.values()) c.frustum.scale.setScalar(radius * FRUSTUM_SCALE);
}

const position = (p) => new THREE.Vector3(p.x, p.y, p.z);
const quaternion = (q) => new THREE.Quaternion(q.x, q.y, q.z, q.w);

// A camera drawn as a pyramid in its own frame (OpenCV: x right, y down, z forward).
function makeFrustum(color) {
  const w = 0.6, h = 0.45, d = 1;
  const corners = [[-w, -h, d], [w, -h, d], [w, h, d], [-w, h, d]];
  const lines = [];
  for (let i = 0; i < 4; ++i) {
    lines.push(0, 0, 0, ...corners[i], ...corners[i], ...corners[(i + 1) % 4]);
  }
  lines.push(-w * 0.4, -h, d, 0, -h * 1.6, d, 0, -h * 1.6, d, w * 0.4, -h, d);  // "up" mark
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(lines, 3));
  const frustum = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color }));
  frustum.visible = false;
  return frustum;
}

// ---- Per camera -------------------------------------------------------------------------------

const COLORS = [0xff8a3d, 0x4fc3f7, 0xb388ff, 0x81c784];
const cameraStates = new Map();  // name -> {line, positions, count, frustum}

function cameraState(name) {
  let c = cameraStates.get(name);
  if (c) return c;
  const color = COLORS[cameraStates.size % COLORS.length];
  const positions = new Float32Array(MAX_TRAJECTORY * 3);
  c = { positions, count: 0, line: null, frustum: null };
  if (scene3d) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    geometry.setDrawRange(0, 0);
    c.line = new THREE.Line(geometry, new THREE.LineBasicMaterial({ color }));
    c.line.frustumCulled = false;
    c.frustum = makeFrustum(color);
    c.frustum.scale.setScalar(mapBounds ? mapBounds.radius * FRUSTUM_SCALE : 0.1);
    scene3d.scene.add(c.line, c.frustum);
  }
  cameraStates.set(name, c);
  view.cameras.push(name);
  const option = document.createElement("option");
  option.value = option.textContent = name;
  $("camera").appendChild(option);
  return c;
}

function setTrajectory(c, points) {
  const start = Math.max(0, points.length - MAX_TRAJECTORY);
  c.count = 0;
  for (let i = start; i < points.length; ++i) appendPoint(c, points[i], false);
  if (c.line) c.line.geometry.attributes.position.needsUpdate = true;
}

function appendPoint(c, p, update = true) {
  if (c.count === MAX_TRAJECTORY) {
    c.positions.copyWithin(0, 3);
    c.count -= 1;
  }
  c.positions.set([p.x, p.y, p.z], c.count * 3);
  c.count += 1;
  if (c.line) {
    c.line.geometry.setDrawRange(0, c.count);
    if (update) c.line.geometry.attributes.position.needsUpdate = true;
  }
}

const selectedCamera = () => $("camera").value;
const fixed = (v, digits) => (Number.isFinite(v) ? v.toFixed(digits) : "-");

// ---- Charts -------------------------------------------------------------------------------

const latencyChart = new LineChart($("latency-chart"), {
  title: "latency",
  unit: "ms",
  series: [
    { name: "capture→publish", color: "#ff8a3d" },
    { name: "capture→view", color: "#4fc3f7" },
  ],
});
const fpsChart = new LineChart($("fps-chart"), {
  title: "frame rate",
  unit: "fps",
  series: [{ name: "daemon", color: "#81c784" }],
  capacity: 150,
});
(function drawCharts() {
  latencyChart.draw();
  fpsChart.draw();
  requestAnimationFrame(drawCharts);
})();

// ---- Messages by schema ---------------------------------------------------------------------

function onCameraPose(message) {
  view.posesReceived += 1;
  view.lastPose = message;
  $("poses-received").textContent = String(view.posesReceived);
  const c = cameraState(message.camera);
  if (message.state !== "lost") appendPoint(c, message.pose.position);
  if (c.frustum) {
    c.frustum.visible = true;
    c.frustum.position.copy(position(message.pose.position));
    c.frustum.quaternion.copy(quaternion(message.pose.orientation));
  }
  frameView(message);
  if (message.camera !== selectedCamera()) return;
  const p = message.pose.position, q = message.pose.orientation;
  $("state").textContent = message.state;
  $("state").className = `badge ${message.state}`;
  $("mode").textContent = message.mode;
  $("position").textContent = `${fixed(p.x, 3)} ${fixed(p.y, 3)} ${fixed(p.z, 3)}`;
  $("orientation").textContent = `${fixed(q.w, 3)} ${fixed(q.x, 3)} ${fixed(q.y, 3)} ${fixed(q.z, 3)}`;
  $("inliers").textContent =
    `${message.inliers} of ${message.matches} matches (${message.keypoints} keypoints), ` +
    `rms ${fixed(message.rms_px, 2)} px`;
  $("frame").textContent = `${message.frame} (t ${fixed(message.source_time_s, 2)} s)`;
  latencyChart.push(0, message.latency_ms.total);
  latencyChart.push(1, message.latency_ms.capture_to_receive);
}

function onStatus(message) {
  view.statusesReceived += 1;
  cameraState(message.camera);
  if (message.camera !== selectedCamera()) return;
  const d = message.drops;
  $("daemon").textContent =
    `${message.state}, ${fixed(message.fps, 1)} fps, drops ${d.capture}/${d.extract}/` +
    `${d.locate}/${d.publish}${message.message ? ", " + message.message : ""}`;
  $("map").textContent = message.map_id || message.map_path || "-";
  fpsChart.push(0, message.fps);
}

function onTrajectory(message, channel) {
  const name = channel.topic.split("/")[1];
  setTrajectory(cameraState(name), message.poses.map((p) => p.position));
}

function onPointCloud(message) {
  const bytes = Uint8Array.from(atob(message.data), (ch) => ch.charCodeAt(0));
  const data = new DataView(bytes.buffer);
  const offset = Object.fromEntries(message.fields.map((f) => [f.name, f.offset]));
  const count = Math.floor(bytes.length / message.point_stride);
  const xyz = new Float32Array(count * 3);
  for (let i = 0; i < count; ++i) {
    const base = i * message.point_stride;
    xyz[3 * i] = data.getFloat32(base + offset.x, true);
    xyz[3 * i + 1] = data.getFloat32(base + offset.y, true);
    xyz[3 * i + 2] = data.getFloat32(base + offset.z, true);
  }
  showMapPoints(xyz);
}

// The page takes the trajectory once (the history before it opened), then follows the poses.
const HANDLERS = {
  "sextant.CameraPose": { handle: onCameraPose },
  "sextant.Status": { handle: onStatus },
  "foxglove.PosesInFrame": { handle: onTrajectory, once: true },
  "foxglove.PointCloud": { handle: onPointCloud },
};

// ---- The Foxglove WebSocket client -------------------------------------------------------------

let socket = null;
let nextSubscriptionId = 1;
const subscriptions = new Map();  // subscription id -> channel
const decoder = new TextDecoder();

function send(message) {
  socket.send(JSON.stringify(message));
}

function onServerJson(message) {
  switch (message.op) {
    case "serverInfo":
      $("server-message").textContent = `server: ${message.name}`;
      break;
    case "advertise": {
      const wanted = [];
      for (const channel of message.channels) {
        if (channel.encoding !== "json" || !HANDLERS[channel.schemaName]) continue;
        const id = nextSubscriptionId++;
        subscriptions.set(id, channel);
        wanted.push({ id, channelId: channel.id });
      }
      if (wanted.length) send({ op: "subscribe", subscriptions: wanted });
      break;
    }
    case "unadvertise":
      for (const [id, channel] of subscriptions) {
        if (message.channelIds.includes(channel.id)) subscriptions.delete(id);
      }
      break;
    case "status":
      $("server-message").textContent = `server says: ${message.message}`;
      break;
  }
}

function onServerBinary(buffer) {
  const header = new DataView(buffer);
  if (buffer.byteLength < 13 || header.getUint8(0) !== 0x01) return;  // only Message Data
  const subscriptionId = header.getUint32(1, true);
  const channel = subscriptions.get(subscriptionId);
  if (!channel) return;
  const handler = HANDLERS[channel.schemaName];
  const message = JSON.parse(decoder.decode(new Uint8Array(buffer, 13)));
  if (handler.once) {
    subscriptions.delete(subscriptionId);
    send({ op: "unsubscribe", subscriptionIds: [subscriptionId] });
  }
  handler.handle(message, channel);
}

function setConnected(connected) {
  view.connected = connected;
  $("connection").textContent = connected ? "live" : "disconnected";
  $("connection").className = `badge ${connected ? "on" : "off"}`;
}

function connect() {
  socket = new WebSocket(`ws://${location.host}/`, [SUBPROTOCOL]);
  socket.binaryType = "arraybuffer";
  socket.onopen = () => setConnected(true);
  socket.onmessage = (event) => {
    try {
      if (typeof event.data === "string") onServerJson(JSON.parse(event.data));
      else onServerBinary(event.data);
    } catch (error) {
      console.error("sextant view: a message it cannot read", error);
    }
  };
  socket.onclose = () => {
    setConnected(false);
    subscriptions.clear();
    setTimeout(connect, 1000);  // the server restarts: come back
  };
}
connect();

// Foxglove's own client (@foxglove/ws-protocol's FoxgloveClient, with the `ws` package as the
// WebSocket) subscribes to `sextant view` while sextantd replays the desk scene: it must get
// serverInfo, the advertised channels with their schemas, the map points and live poses, and
// lose them when it unsubscribes; a client that sends nonsense gets error statuses, and the
// server goes on serving.
import path from "node:path";
import WebSocket from "ws";
import foxglove from "@foxglove/ws-protocol";
import { args, camera, check, main, sleep, startDaemon, startView, freePort, waitFor } from "./harness.mjs";

const { FoxgloveClient } = foxglove;
const decoder = new TextDecoder();

await main(async () => {
  const port = await freePort();
  // No --map: the daemon's own map comes over DDS (rt/<camera>/map_points).
  await startView(port, []);
  startDaemon();

  const client = new FoxgloveClient({
    ws: new WebSocket(`ws://127.0.0.1:${port}/`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
  });
  let serverInfo = null;
  const channels = new Map();  // topic -> channel
  const byTopic = new Map();  // topic -> [{timestamp, message}]
  const topicOfSubscription = new Map();
  client.on("serverInfo", (info) => (serverInfo = info));
  client.on("advertise", (list) => {
    for (const channel of list) {
      channels.set(channel.topic, channel);
      byTopic.set(channel.topic, []);
      topicOfSubscription.set(client.subscribe(channel.id), channel.topic);
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const topic = topicOfSubscription.get(subscriptionId);
    const message = JSON.parse(decoder.decode(data));
    byTopic.get(topic).push({ timestamp, message });
  });
  const count = (topic) => (byTopic.get(topic) ?? []).length;

  await waitFor(() => serverInfo, 10000, "serverInfo");
  check(serverInfo.name === "sextant view", `serverInfo names the server (${serverInfo.name})`);
  await waitFor(() => count(`/${camera}/camera_pose`) >= 30 && count(`/${camera}/pose`) >= 30,
                90000, "30 poses on each pose channel");

  const expected = {
    [`/${camera}/pose`]: "foxglove.PoseInFrame",
    [`/${camera}/camera_pose`]: "sextant.CameraPose",
    [`/${camera}/trajectory`]: "foxglove.PosesInFrame",
    [`/${camera}/status`]: "sextant.Status",
    [`/${camera}/map_points`]: "foxglove.PointCloud",
  };
  for (const [topic, schemaName] of Object.entries(expected)) {
    const channel = channels.get(topic);
    check(channel && channel.schemaName === schemaName && channel.encoding === "json",
          `${topic} is advertised as ${schemaName} in JSON`);
    const schema = JSON.parse(channel.schema);
    check(schema.type === "object" && schema.properties, `${topic}'s schema is a JSON Schema`);
  }

  const poses = byTopic.get(`/${camera}/pose`).map((m) => m.message);
  check(poses.every((p) => p.frame_id === "map" && Number.isFinite(p.pose.position.x) &&
                           Number.isFinite(p.pose.orientation.w) && p.timestamp.sec > 0),
        "every foxglove.PoseInFrame has a frame, a finite pose and a stamp");
  const rich = byTopic.get(`/${camera}/camera_pose`);
  check(rich.filter((m) => m.message.state === "ok").length >= 10,
        `the desk replay is tracked (${rich.filter((m) => m.message.state === "ok").length} ok of ${rich.length}; one: ${JSON.stringify(rich.at(-1).message).slice(0, 120)})`);
  check(rich.every((m) => m.message.camera === camera && m.message.latency_ms.total > 0 &&
                          Number.isInteger(m.message.inliers)),
        "every sextant.CameraPose names its camera, inliers and latency");
  check(rich.every((m, i) => i === 0 || m.timestamp >= rich[i - 1].timestamp),
        "the log times of the messages grow");
  const unit = (q) => Math.hypot(q.x, q.y, q.z, q.w);
  check(poses.every((p) => Math.abs(unit(p.pose.orientation) - 1) < 1e-6), "unit quaternions");

  const cloud = byTopic.get(`/${camera}/map_points`);
  check(cloud.length === 1, `the map points came once, on subscribing (${cloud.length})`);
  const points = cloud[0].message;
  const bytes = Buffer.from(points.data, "base64");
  check(points.point_stride === 12 && bytes.length % 12 === 0 && bytes.length / 12 > 100,
        `the point cloud holds ${bytes.length / 12} xyz float32 points`);
  check(points.fields.map((f) => `${f.name}@${f.offset}:${f.type}`).join(",") === "x@0:7,y@4:7,z@8:7",
        "its fields are x, y, z FLOAT32");
  // The tracked camera centres sit among the map's points (same frame).
  let min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < bytes.length; i += 12) {
    for (let k = 0; k < 3; ++k) {
      min[k] = Math.min(min[k], bytes.readFloatLE(i + 4 * k));
      max[k] = Math.max(max[k], bytes.readFloatLE(i + 4 * k));
    }
  }
  const size = Math.max(...max.map((m, k) => m - min[k]));
  const centre = rich.find((m) => m.message.state === "ok").message.pose.position;
  check([centre.x, centre.y, centre.z].every((c, k) => c > min[k] - size && c < max[k] + size),
        "a tracked camera is near the map");
  await waitFor(() => byTopic.get(`/${camera}/status`).some((m) => m.message.fps > 0), 10000,
                "a status with a frame rate");
  // Sent whole, once a second: the first one may hold only the first pose.
  await waitFor(() => (byTopic.get(`/${camera}/trajectory`).at(-1)?.message.poses.length ?? 0) > 10,
                10000, "a trajectory (foxglove.PosesInFrame) of more than 10 poses");

  // A client that speaks nonsense: error statuses, and the server lives on.
  const rogue = new WebSocket(`ws://127.0.0.1:${port}/`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const statuses = [];
  rogue.on("message", (data, isBinary) => {
    if (!isBinary) {
      const message = JSON.parse(data.toString());
      if (message.op === "status") statuses.push(message);
    }
  });
  await new Promise((resolve, reject) => { rogue.on("open", resolve); rogue.on("error", reject); });
  rogue.send("this is not JSON {");
  rogue.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: "one", channelId: 1 }] }));
  rogue.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 999999 }] }));
  rogue.send(Buffer.from([0x01, 0xff, 0xff]));
  await waitFor(() => statuses.length >= 4, 5000, "four error statuses");
  check(statuses.every((s) => s.level === 2), `nonsense is answered with errors: ${statuses.map((s) => s.message).join(" | ")}`);
  const before = count(`/${camera}/pose`);
  // Generous waits that end as soon as they hold: a sanitizer build of sextantd is ~50x slower.
  await waitFor(() => count(`/${camera}/pose`) > before + 5, 90000, "poses after the nonsense");
  check(rogue.readyState === WebSocket.OPEN, "the server still serves (and kept the rogue client)");
  rogue.close();

  // Unsubscribing stops the channel.
  const poseSubscription = [...topicOfSubscription].find(([, t]) => t === `/${camera}/pose`)[0];
  client.unsubscribe(poseSubscription);
  await sleep(500);  // messages already on their way
  const afterUnsubscribe = count(`/${camera}/pose`);
  const richBefore = count(`/${camera}/camera_pose`);
  await waitFor(() => count(`/${camera}/camera_pose`) > richBefore + 3, 90000,
                "rich poses after the unsubscribe");
  check(count(`/${camera}/pose`) === afterUnsubscribe,
        "after unsubscribe, that channel stops and the others go on");
  client.close();
});

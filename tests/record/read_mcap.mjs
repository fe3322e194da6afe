// Reads the recordings of `sextant echo --mcap` (tests/record/echo_mcap_test.cc wrote them, with
// the values it published) with independent readers: @mcap/core's McapIndexedReader and
// McapStreamReader, and @foxglove/rosmsg + @foxglove/rosmsg2-serialization for the CDR. Also
// parses every ros2msg definition the recorder can write.
//
//   node read_mcap.mjs RECORDINGS_DIR
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { crc32 } from "@foxglove/crc";
import { parse } from "@foxglove/rosmsg";
import { MessageReader, MessageWriter } from "@foxglove/rosmsg2-serialization";
import { readFileSync } from "node:fs";
import { join } from "node:path";

const dir = process.argv[2];
let failures = 0;
function check(ok, what) {
  if (!ok) {
    failures++;
    console.error(`FAIL: ${what}`);
  }
}
// JSON with sorted keys and BigInts spelled out, so that equal values compare equal.
function canonical(value) {
  return JSON.stringify(value, (_, v) => {
    if (typeof v === "bigint") return `${v}n`;
    if (v && typeof v === "object" && !Array.isArray(v)) {
      return Object.fromEntries(Object.keys(v).sort().map((k) => [k, v[k]]));
    }
    return v;
  });
}
function same(actual, expected, what) {
  const a = canonical(actual);
  const e = canonical(expected);
  check(a === e, `${what}: got ${a}, expected ${e}`);
}

// What each recording must hold: topic -> [ROS type, least message count, exact count or null].
// RosPoseCovUntilTimeout has chunks of 4 KiB, so several.
const recordings = {
  CameraUntilCount: {
    "/rec_cam/camera_pose": ["sextant/msg/CameraPose", 20, 20],
    "/rec_cam/status": ["sextant/msg/Status", 1, null],
    // The ROS context: map -> camera with each tracked pose, and the latched map.
    "/tf": ["tf2_msgs/msg/TFMessage", 1, null],
    "/rec_cam/map_points": ["sensor_msgs/msg/PointCloud2", 1, 1],
  },
  RosPoseUntilSigint: { "/rec_cam/pose": ["geometry_msgs/msg/PoseStamped", 10, null] },
  RosPoseUntilSigterm: { "/rec_cam/pose": ["geometry_msgs/msg/PoseStamped", 10, null] },
  RosPoseCovUntilTimeout: {
    "/rec_cam/pose_cov": ["geometry_msgs/msg/PoseWithCovarianceStamped", 1, null],
  },
};

function readableOf(bytes) {
  return {
    size: async () => BigInt(bytes.byteLength),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
}

function checkPose(pose, sent, what) {
  same([pose.position.x, pose.position.y, pose.position.z], sent.position, `${what} position`);
  same(
    [pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w],
    sent.orientation_xyzw,
    `${what} orientation`,
  );
}

// Compares one decoded message with what the publisher sent; returns its frame.
function checkMessage(topic, message, expected, byStamp, what) {
  if (topic.endsWith("/status")) {
    const s = expected.status;
    same(
      {
        camera: message.camera, state: message.state, map_path: message.map_path,
        map_id: message.map_id, source: message.source, message: message.message,
        fps: message.fps, uptime_s: message.uptime_s,
        frames_captured: Number(message.frames_captured),
        poses_published: Number(message.poses_published),
        skipped_frames: Number(message.skipped_frames),
        drops: Array.from(message.drops, Number), map_loading: message.map_loading,
        stalled_stage: message.stalled_stage, pending_map_id: message.pending_map_id,
      },
      s,
      `${what} status`,
    );
    return undefined;
  }
  if (topic.endsWith("/camera_pose")) {
    const sent = expected.frames[String(message.frame)];
    check(sent !== undefined, `${what}: frame ${message.frame} was never published`);
    if (!sent) return undefined;
    same(message.camera, expected.camera, `${what} camera`);
    same(message.frame_id, expected.frame_id, `${what} frame_id`);
    same([message.stamp.sec, message.stamp.nanosec], [sent.stamp_sec, sent.stamp_nanosec],
         `${what} stamp`);
    same(message.source_time_s, sent.source_time_s, `${what} source_time_s`);
    checkPose(message.pose, sent, what);
    same(Array.from(message.covariance), sent.covariance, `${what} covariance`);
    same([message.inliers, message.matches, message.keypoints, message.rms_px],
         [sent.inliers, sent.matches, sent.keypoints, sent.rms_px], `${what} counts`);
    same([message.state, message.mode], [sent.state, sent.mode], `${what} state, mode`);
    const l = message.latency;
    same([l.queue_ms, l.extract_ms, l.match_ms, l.pose_ms, l.total_ms], sent.latency,
         `${what} latency`);
    return sent.frame;
  }
  if (topic.endsWith("/map_points")) {
    same([message.header.frame_id, message.width, message.height, message.point_step,
          message.is_bigendian, message.is_dense],
         [expected.frame_id, expected.map_points.length, 1, 12, false, true], `${what} layout`);
    same(message.fields.map((f) => [f.name, f.offset, f.datatype, f.count]),
         [["x", 0, 7, 1], ["y", 4, 7, 1], ["z", 8, 7, 1]], `${what} fields`);
    const data = new DataView(message.data.buffer, message.data.byteOffset, message.data.byteLength);
    const points = [];
    for (let i = 0; i < message.width; i++) {
      points.push([0, 4, 8].map((o) => data.getFloat32(12 * i + o, true)));
    }
    same(points, expected.map_points, `${what} points`);
    return undefined;
  }
  if (topic === "/tf") {
    for (const t of message.transforms) {
      same([t.header.frame_id, t.child_frame_id], [expected.frame_id, `${expected.camera}_optical_frame`],
           `${what} frames`);
      const sent = byStamp.get(`${t.header.stamp.sec}.${t.header.stamp.nanosec}`);
      check(sent !== undefined, `${what}: a transform at a stamp never published`);
      if (!sent) continue;
      check(sent.state !== 2, `${what}: a transform of a lost frame`);
      same([t.transform.translation.x, t.transform.translation.y, t.transform.translation.z],
           sent.position, `${what} translation`);
      same([t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
            t.transform.rotation.w], sent.orientation_xyzw, `${what} rotation`);
    }
    return undefined;
  }
  // The plain ROS types: found by their stamp.
  const stamp = `${message.header.stamp.sec}.${message.header.stamp.nanosec}`;
  const sent = byStamp.get(stamp);
  check(sent !== undefined, `${what}: stamp ${stamp} was never published`);
  if (!sent) return undefined;
  same(message.header.frame_id, expected.frame_id, `${what} frame_id`);
  if (topic.endsWith("/pose_cov")) {
    checkPose(message.pose.pose, sent, what);
    same(Array.from(message.pose.covariance), sent.covariance, `${what} covariance`);
  } else {
    checkPose(message.pose, sent, what);
  }
  check(sent.state !== 2, `${what}: a lost frame on a ROS topic`);
  return sent.frame;
}

async function readRecording(name, topics) {
  const path = join(dir, `${name}.mcap`);
  const bytes = new Uint8Array(readFileSync(path));
  const expected = JSON.parse(readFileSync(join(dir, `${name}.expected.json`), "utf8"));
  const byStamp = new Map();
  for (const sent of Object.values(expected.frames)) {
    byStamp.set(`${sent.stamp_sec}.${sent.stamp_nanosec}`, sent);
  }

  // Indexed: footer, summary, chunk indexes, message indexes.
  const indexed = await McapIndexedReader.Initialize({ readable: readableOf(bytes) });
  same(indexed.header.profile, "ros2", `${name}: header profile`);
  check(indexed.header.library.startsWith("sextant "), `${name}: library ${indexed.header.library}`);
  const readers = new Map();  // schema id -> MessageReader
  for (const schema of indexed.schemasById.values()) {
    same(schema.encoding, "ros2msg", `${name}: schema ${schema.name} encoding`);
    const text = new TextDecoder().decode(schema.data);
    readers.set(schema.id, new MessageReader(parse(text, { ros2: true })));
  }
  const channelTopics = new Map();
  for (const channel of indexed.channelsById.values()) {
    same(channel.messageEncoding, "cdr", `${name}: ${channel.topic} message encoding`);
    check(channel.metadata.has("offered_qos_profiles"), `${name}: ${channel.topic} metadata`);
    const want = topics[channel.topic];
    check(want !== undefined, `${name}: unexpected topic ${channel.topic}`);
    if (want) same(indexed.schemasById.get(channel.schemaId)?.name, want[0], `${channel.topic} schema`);
    channelTopics.set(channel.id, channel.topic);
  }
  same([...channelTopics.values()].sort(), Object.keys(topics).sort(), `${name}: topics`);

  const counts = {};
  const indexedData = [];
  const frames = {};
  let previousLogTime = 0n;
  for await (const m of indexed.readMessages()) {
    const topic = channelTopics.get(m.channelId);
    counts[topic] = (counts[topic] ?? 0) + 1;
    check(m.logTime >= previousLogTime, `${name}: indexed messages out of log-time order`);
    previousLogTime = m.logTime;
    check(m.publishTime > 0n, `${name}: publish time 0`);
    const schemaId = indexed.channelsById.get(m.channelId).schemaId;
    const what = `${name} ${topic} #${m.sequence}`;
    const frame = checkMessage(topic, readers.get(schemaId).readMessage(m.data), expected, byStamp,
                               what);
    if (frame !== undefined) (frames[topic] ??= []).push(frame);
    indexedData.push(`${m.channelId}/${m.sequence}/${Buffer.from(m.data).toString("hex")}`);
  }
  for (const [topic, [, least, exact]] of Object.entries(topics)) {
    check((counts[topic] ?? 0) >= least, `${name}: ${counts[topic] ?? 0} on ${topic}, < ${least}`);
    if (exact !== null) same(counts[topic], exact, `${name}: messages on ${topic}`);
  }
  for (const [topic, list] of Object.entries(frames)) {
    check(new Set(list).size === list.length, `${name}: a frame recorded twice on ${topic}`);
  }
  const total = Object.values(counts).reduce((a, b) => a + b, 0);
  if (name === "RosPoseCovUntilTimeout") {
    check(indexed.chunkIndexes.length >= 3, `${name}: ${indexed.chunkIndexes.length} chunk(s)`);
  }
  same(indexed.statistics?.messageCount, BigInt(total), `${name}: statistics message count`);

  // Streamed: every record in order, CRCs of chunks checked by the reader.
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(bytes);
  const streamedData = [];
  const sequences = new Map();
  let dataEnd, footer, header;
  for (let record; (record = stream.nextRecord()); ) {
    if (record.type === "Header") header = record;
    if (record.type === "DataEnd") dataEnd = record;
    if (record.type === "Footer") footer = record;
    if (record.type !== "Message") continue;
    const expectedSequence = sequences.get(record.channelId) ?? 0;
    same(record.sequence, expectedSequence, `${name}: sequence on channel ${record.channelId}`);
    sequences.set(record.channelId, expectedSequence + 1);
    streamedData.push(`${record.channelId}/${record.sequence}/${Buffer.from(record.data).toString("hex")}`);
  }
  check(stream.done(), `${name}: the stream reader did not reach the end`);
  same(header?.profile, "ros2", `${name}: streamed header profile`);
  same(streamedData.slice().sort(), indexedData.slice().sort(), `${name}: streamed vs indexed messages`);
  // The data section CRC, which neither reader checks: from the first byte up to Data End.
  check(dataEnd && footer, `${name}: no Data End or Footer`);
  if (dataEnd && footer) {
    const dataEndOffset = Number(footer.summaryStart) - 13;
    same(dataEnd.dataSectionCrc, crc32(bytes.subarray(0, dataEndOffset)), `${name}: data section CRC`);
  }
  console.log(`${name}.mcap: ${bytes.byteLength} bytes, ${total} messages ` +
              JSON.stringify(counts) + `, ${indexed.chunkIndexes.length} chunk(s)`);
}

for (const [name, topics] of Object.entries(recordings)) {
  try {
    await readRecording(name, topics);
  } catch (error) {
    check(false, `${name}: ${error.stack ?? error}`);
  }
}

// Every definition the recorder can write parses, and the standard types round-trip a message.
const definitions = JSON.parse(readFileSync(join(dir, "ros2_schemas.json"), "utf8"));
const topFields = {
  "geometry_msgs/msg/PoseStamped": ["header", "pose"],
  "geometry_msgs/msg/PoseWithCovarianceStamped": ["header", "pose"],
  "sextant/msg/CameraPose": ["camera", "frame_id", "frame", "stamp", "source_time_s", "pose",
    "covariance", "inliers", "matches", "keypoints", "rms_px", "state", "mode", "latency"],
  "sextant/msg/Status": ["camera", "state", "stalled_stage", "map_path", "map_id", "source", "fps",
    "frames_captured", "poses_published", "drops", "skipped_frames", "uptime_s", "message",
    "pending_map_id", "map_loading"],
  "tf2_msgs/msg/TFMessage": ["transforms"],
  "diagnostic_msgs/msg/DiagnosticArray": ["header", "status"],
  "sensor_msgs/msg/PointCloud2": ["header", "height", "width", "fields", "is_bigendian",
    "point_step", "row_step", "data", "is_dense"],
};
same(Object.keys(definitions).sort(), Object.keys(topFields).sort(), "ros2_schemas.json types");
const header = { stamp: { sec: 7, nanosec: 9 }, frame_id: "map" };
const samples = {
  "tf2_msgs/msg/TFMessage": { transforms: [{ header, child_frame_id: "cam",
    transform: { translation: { x: 1, y: 2, z: 3 }, rotation: { x: 0, y: 0, z: 0, w: 1 } } }] },
  "diagnostic_msgs/msg/DiagnosticArray": { header, status: [{ level: 1, name: "sextant",
    message: "ok", hardware_id: "cam", values: [{ key: "fps", value: "30" }] }] },
  "sensor_msgs/msg/PointCloud2": { header, height: 1, width: 1, fields: [{ name: "x", offset: 0,
    datatype: 7, count: 1 }], is_bigendian: false, point_step: 4, row_step: 4,
    data: new Uint8Array([1, 2, 3, 4]), is_dense: true },
};
for (const [type, text] of Object.entries(definitions)) {
  try {
    const parsed = parse(text, { ros2: true });
    const fields = parsed[0].definitions.filter((d) => !d.isConstant).map((d) => d.name);
    same(fields, topFields[type], `${type} fields`);
    new MessageReader(parsed);
    if (samples[type]) {
      const cdr = new MessageWriter(parsed).writeMessage(samples[type]);
      const back = new MessageReader(parsed).readMessage(cdr);
      same((back.header ?? back.transforms[0].header).frame_id, "map", `${type} round trip`);
      const again = new MessageWriter(parsed).writeMessage(back);
      same(Buffer.from(again).toString("hex"), Buffer.from(cdr).toString("hex"), `${type} bytes`);
    }
  } catch (error) {
    check(false, `${type}: ${error.stack ?? error}`);
  }
}
console.log(`${Object.keys(definitions).length} ros2msg definitions parsed`);

if (failures > 0) {
  console.error(`${failures} check(s) failed`);
  process.exit(1);
}
console.log("all recordings read back as published");
